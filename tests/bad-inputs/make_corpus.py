#!/usr/bin/env python3
"""Writes the bad-input corpus used by tests/bad_inputs/ (run from anywhere; rewrites this folder).

Every file here is ours and small. Each is broken in exactly one way, described in
tests/bad_inputs/scene_cases.rs next to the message the binary must print for it.
"""
import base64
import json
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def write(name, data):
    path = os.path.join(HERE, name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(path, mode) as f:
        f.write(data)


def scene(obj):
    return json.dumps(obj, indent=1) + "\n"


# --- scene JSON -------------------------------------------------------------------------------
# A trailing comma on line 3 (column 41 is the `]` right after it).
write("scene-syntax.json", '{\n "objects": [\n  {"name": "a", "mesh": "builtin:vase"},\n ]\n}\n')
write("scene-unknown-key.json", '{\n "objcts": []\n}\n')
write("scene-wrong-type.json", '{\n "background": "blue"\n}\n')
write("scene-nan-string.json", '{\n "background": ["NaN", 0, 0]\n}\n')
write("scene-nan-literal.json", '{\n "background": [NaN, 0, 0]\n}\n')
write("scene-huge-literal.json", '{\n "background": [1e999, 0, 0]\n}\n')
write("scene-negative-width.json", '{\n "camera": {"width": -5}\n}\n')
write("scene-negative-scale.json", scene({"objects": [{"name": "v", "mesh": "builtin:vase", "scale": -1}]}))
write("scene-huge-position.json", scene({"objects": [{"name": "v", "mesh": "builtin:vase", "position": [1e9, 0, 0]}]}))
write("scene-huge-width.json", scene({"camera": {"width": 100000}}))
write("scene-missing-name.json", scene({"objects": [{"mesh": "builtin:vase"}]}))
write("scene-empty-name.json", scene({"objects": [{"name": " ", "mesh": "builtin:vase"}]}))
write("scene-duplicate-name.json", scene({"objects": [
    {"name": "twin", "mesh": "builtin:vase"},
    {"name": "twin", "mesh": "builtin:monkey-head", "position": [2, 0, 0]},
]}))
write("scene-unknown-builtin.json", scene({"objects": [{"name": "t", "mesh": "builtin:teapot"}]}))
write("recipe-procedural-bad-size.json", scene({"recipe": {"procedural": {
    "targets": [{"mesh": "builtin:vase", "size_m": {"uniform": [0.5, 40]}}]}}}))
write("recipe-procedural-unknown-style.json", scene({"recipe": {"procedural": {"styles": ["baroque"]}}}))
write("recipe-too-many-lights.json", scene({"recipe": {
    "procedural": {"room": {"ceiling": {"probability": 1, "lamps": {"count": 8}}}},
    "randomize": {"point_lights": {"count": 10}}}}))
write("scene-mesh-missing.json", scene({"objects": [{"name": "m", "mesh": "no-such-mesh.glb"}]}))
write("scene-mesh-directory.json", scene({"objects": [{"name": "m", "mesh": "a-folder.glb"}]}))
write("a-folder.glb/README", "This folder stands in for a mesh path that is a directory.\n")
write("scene-mesh-not-dir-parent.json", scene({"objects": [{"name": "m", "mesh": "obj-no-faces.obj/x.obj"}]}))
write("scene-mesh-bad-gltf.json", scene({"objects": [{"name": "m", "mesh": "gltf-wrong-magic.glb"}]}))
write("scene-texture-missing.json", scene({"rooms": [{"name": "r", "floor": {
    "plane": {"center": [0, 0, 0], "size": [2, 2]}, "material": {"texture": "no-such-texture.png"}}}]}))
write("scene-texture-corrupt.json", scene({"rooms": [{"name": "r", "floor": {
    "plane": {"center": [0, 0, 0], "size": [2, 2]}, "material": {"texture": "corrupt.png"}}}]}))
write("scene-texture-unsupported.json", scene({"rooms": [{"name": "r", "floor": {
    "plane": {"center": [0, 0, 0], "size": [2, 2]}, "material": {"texture": "image.bmp"}}}]}))
write("scene-texture-huge-declared.json", scene({"rooms": [{"name": "r", "floor": {
    "plane": {"center": [0, 0, 0], "size": [2, 2]}, "material": {"texture": "huge-declared.png"}}}]}))
write("scene-texture-too-wide.json", scene({"rooms": [{"name": "r", "floor": {
    "plane": {"center": [0, 0, 0], "size": [2, 2]}, "material": {"texture": "too-wide.png"}}}]}))

# --- images -----------------------------------------------------------------------------------
# A PNG signature and IHDR, then garbage where the image data should be.
ihdr = struct.pack(">IIBBBBB", 4, 4, 8, 2, 0, 0, 0)
chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
write("corrupt.png", b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", b"\x00garbage, not zlib"))
# A PNG header declaring 60000 x 60000 RGB pixels (10 GB decoded) with almost no data.
write("huge-declared.png", b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 60000, 60000, 8, 2, 0, 0, 0))
      + chunk(b"IDAT", zlib.compress(b"\x00" * 16)) + chunk(b"IEND", b""))
# A valid 20000 x 1 grey PNG: decodes fine, but is wider than any texture the GPU takes (16384).
row = b"\x00" + b"\x80" * 20000
write("too-wide.png", b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 20000, 1, 8, 0, 0, 0, 0))
      + chunk(b"IDAT", zlib.compress(row, 9)) + chunk(b"IEND", b""))
# A valid 2x2 24-bit BMP: BMP is not one of the supported texture formats (PNG, JPEG).
pixels = (b"\x00\x00\xff" * 2 + b"\x00\x00") * 2
bmp = b"BM" + struct.pack("<IHHI", 54 + len(pixels), 0, 0, 54)
bmp += struct.pack("<IiiHHIIiiII", 40, 2, 2, 1, 24, 0, len(pixels), 2835, 2835, 0, 0) + pixels
write("image.bmp", bmp)


# --- glTF -------------------------------------------------------------------------------------
def floats(values):
    return struct.pack("<%df" % len(values), *values)


def gltf_doc(positions, indices=None, count=None, index_count=None, buffer_len=None, extra_nodes=False):
    """A one-triangle-list glTF with an embedded buffer; `count` etc. override the true counts."""
    data = floats(positions)
    # glTF requires min/max on POSITION; these are the corpus triangle's bounds.
    accessors = [{"bufferView": 0, "componentType": 5126, "count": count if count is not None else len(positions) // 3,
                  "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}]
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": len(data)}]
    primitive = {"attributes": {"POSITION": 0}}
    if indices is not None:
        idx = struct.pack("<%dH" % len(indices), *indices)
        pad = b"\x00" * (-len(idx) % 4)
        views.append({"buffer": 0, "byteOffset": len(data), "byteLength": len(idx)})
        accessors.append({"bufferView": 1, "componentType": 5123,
                          "count": index_count if index_count is not None else len(indices), "type": "SCALAR"})
        primitive["indices"] = 1
        data += idx + pad
    doc = {
        "asset": {"version": "2.0", "generator": "parallax bad-input corpus"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "tri", "mesh": 0}],
        "meshes": [{"primitives": [primitive]}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": buffer_len if buffer_len is not None else len(data),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode()}],
    }
    return doc


def glb(doc_json, bin_data=b""):
    js = doc_json if isinstance(doc_json, bytes) else json.dumps(doc_json).encode()
    js += b" " * (-len(js) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js
    if bin_data:
        bin_data += b"\x00" * (-len(bin_data) % 4)
        body += struct.pack("<I4s", len(bin_data), b"BIN\x00") + bin_data
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


TRI = [0, 0, 0, 1, 0, 0, 0, 1, 0]
good = gltf_doc(TRI, indices=[0, 1, 2])
good_bin = floats(TRI) + struct.pack("<3H", 0, 1, 2)
bin_doc = json.loads(json.dumps(good))
del bin_doc["buffers"][0]["uri"]
good_glb = glb(bin_doc, good_bin)
write("gltf-truncated.glb", good_glb[: len(good_glb) // 2])
write("gltf-wrong-magic.glb", b"glTX" + good_glb[4:])
write("gltf-bad-json-chunk.glb", glb(b'{"asset": {"version": "2.0"}, "scenes": [ oops'))
write("gltf-accessor-oob.gltf", json.dumps(gltf_doc(TRI, count=100), indent=1))
write("gltf-index-oob.gltf", json.dumps(gltf_doc(TRI, indices=[0, 1, 7]), indent=1))
nan = float("nan")
write("gltf-nan-positions.gltf", json.dumps(gltf_doc([0, 0, 0, nan, 0, 0, 0, 1, 0], indices=[0, 1, 2]), indent=1))
# Two vertices, not indexed: no whole triangle.
write("gltf-partial-triangle.gltf", json.dumps(gltf_doc([0, 0, 0, 1, 0, 0]), indent=1))
# A scene whose only node has no mesh: nothing to render.
empty = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"name": "empty"}]}
write("gltf-zero-triangles.gltf", json.dumps(empty, indent=1))
# 10^9 vertices declared (12 GB of positions) over a 36-byte buffer: must be refused before allocating.
write("gltf-absurd-count.gltf", json.dumps(gltf_doc(TRI, count=10**9), indent=1))
# A buffer that claims 12 GB, its bytes in a file that does not exist.
absurd_buf = gltf_doc(TRI)
absurd_buf["buffers"][0] = {"byteLength": 12 * 10**9, "uri": "no-such-buffer.bin"}
write("gltf-absurd-buffer.gltf", json.dumps(absurd_buf, indent=1))

# --- OBJ --------------------------------------------------------------------------------------
write("obj-bad-number.obj", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n")
write("obj-index-oob.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
write("obj-nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
write("obj-no-faces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n")
write("obj-missing-mtl.obj", "mtllib no-such-library.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
write("obj-missing-texture.mtl", "newmtl red\nKd 1 0 0\nmap_Kd no-such-texture.png\n")
write("obj-missing-texture.obj", "mtllib obj-missing-texture.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
write("obj-corrupt-texture.mtl", "newmtl red\nKd 1 0 0\nmap_Kd corrupt.png\n")
write("obj-corrupt-texture.obj", "mtllib obj-corrupt-texture.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
write("obj-not-utf8.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n# \xff\xfe\nf 1 2 3\n")

# --- other files ------------------------------------------------------------------------------
write("mesh.stl", "solid nothing\nendsolid nothing\n")
write("camera-not-rotation.json", json.dumps({
    "image_size": {"width": 32, "height": 24},
    "K": [[30, 0, 15.5], [0, 30, 11.5], [0, 0, 1]],
    "R_world_to_cam": [[2, 0, 0], [0, 2, 0], [0, 0, 2]],
    "t_world_to_cam": [0, 0, 5]}, indent=1))
write("camera-garbage.json", '{"K": "identity"}\n')
write("camera-huge.json", json.dumps({
    "image_size": {"width": 100000, "height": 24},
    "K": [[30, 0, 49999.5], [0, 30, 11.5], [0, 0, 1]],
    "R_world_to_cam": [[1, 0, 0], [0, 0, -1], [0, 1, 0]],
    "t_world_to_cam": [0, 1, 5]}, indent=1))
write("a-file.txt", "A plain file, given where a folder is expected.\n")
print("corpus written to", HERE)
