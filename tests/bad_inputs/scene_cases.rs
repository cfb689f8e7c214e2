//! The corpus cases: broken scene files, meshes, images and flags of `render-view`, each with
//! what its error must say.

/// One bad input: what to run and what stderr must contain.
pub(super) struct Case {
    /// Short name shown on failure.
    pub(super) name: &'static str,
    /// Arguments after `parallax`; `{corpus}` and `{out}` / `{tmp}` are substituted.
    pub(super) args: &'static [&'static str],
    /// Substrings stderr must contain: the file (with line:column for JSON) and the fault.
    pub(super) expect: &'static [&'static str],
    /// Exit code: 1 for errors found by parallax, 2 for flag errors found by clap.
    pub(super) code: i32,
}

/// `render-view --scene FILE` at 32×24, MSAA 1, into a fresh output folder.
macro_rules! scene_case {
    ($name:literal, $file:literal, [$($expect:literal),+ $(,)?]) => {
        Case {
            name: $name,
            args: &["render-view", "--scene", concat!("{corpus}/", $file), "--out", "{out}",
                    "--width", "32", "--height", "24", "--msaa", "1"],
            expect: &[$file, $($expect),+],
            code: 1,
        }
    };
}

pub(super) const CASES: &[Case] = &[
    // Scene JSON: syntax and type errors carry file:line:column.
    scene_case!(
        "json syntax",
        "scene-syntax.json",
        ["scene-syntax.json:4:2:", "trailing comma"]
    ),
    scene_case!(
        "unknown key",
        "scene-unknown-key.json",
        ["scene-unknown-key.json:2:9:", "unknown field `objcts`"]
    ),
    scene_case!(
        "wrong type",
        "scene-wrong-type.json",
        [
            "scene-wrong-type.json:2:21:",
            "invalid type: string \"blue\""
        ]
    ),
    scene_case!(
        "NaN as a string",
        "scene-nan-string.json",
        [
            "scene-nan-string.json:2:21:",
            "invalid type: string \"NaN\""
        ]
    ),
    scene_case!(
        "NaN literal",
        "scene-nan-literal.json",
        ["scene-nan-literal.json:2:17:", "expected value"]
    ),
    scene_case!(
        "1e999",
        "scene-huge-literal.json",
        ["scene-huge-literal.json:2:21:", "number out of range"]
    ),
    scene_case!(
        "negative width",
        "scene-negative-width.json",
        [
            "scene-negative-width.json:2:23:",
            "invalid value: integer `-5`"
        ]
    ),
    scene_case!(
        "missing name",
        "scene-missing-name.json",
        ["scene-missing-name.json:5:3:", "missing field `name`"]
    ),
    // Scene content errors name the file and the field.
    scene_case!(
        "negative scale",
        "scene-negative-scale.json",
        ["object \"v\": scale = -1 must be a finite number in (0, 10000]"]
    ),
    scene_case!(
        "huge position",
        "scene-huge-position.json",
        ["position[0] = 1000000000 must be a finite number in [-100000, 100000]"]
    ),
    scene_case!(
        "huge camera width",
        "scene-huge-width.json",
        ["camera.width = 100000 must be in 1..=16384"]
    ),
    scene_case!(
        "empty name",
        "scene-empty-name.json",
        ["object name \" \": must not be empty"]
    ),
    scene_case!(
        "duplicate name",
        "scene-duplicate-name.json",
        ["duplicate name \"twin\""]
    ),
    scene_case!(
        "unknown built-in",
        "scene-unknown-builtin.json",
        ["unknown built-in mesh \"teapot\" (known: monkey-head, vase"]
    ),
    scene_case!(
        "mesh missing",
        "scene-mesh-missing.json",
        ["no-such-mesh.glb cannot be read: No such file or directory"]
    ),
    scene_case!(
        "mesh is a directory",
        "scene-mesh-directory.json",
        ["a-folder.glb is a directory, not a file"]
    ),
    scene_case!(
        "mesh under a file",
        "scene-mesh-not-dir-parent.json",
        ["obj-no-faces.obj/x.obj cannot be read: Not a directory"]
    ),
    scene_case!(
        "broken mesh in a scene",
        "scene-mesh-bad-gltf.json",
        [
            "object \"m\"",
            "gltf-wrong-magic.glb",
            "neither binary glTF"
        ]
    ),
    scene_case!(
        "texture missing",
        "scene-texture-missing.json",
        [
            "r/floor: material.texture",
            "no-such-texture.png: No such file"
        ]
    ),
    scene_case!(
        "texture corrupt",
        "scene-texture-corrupt.json",
        ["corrupt.png", "Format error decoding Png"]
    ),
    scene_case!(
        "texture format",
        "scene-texture-unsupported.json",
        ["image.bmp", "The image format Bmp is not supported"]
    ),
    scene_case!(
        "texture declares 60000²",
        "scene-texture-huge-declared.json",
        ["huge-declared.png", "Memory limit exceeded"]
    ),
    scene_case!(
        "texture too wide",
        "scene-texture-too-wide.json",
        [
            "too-wide.png",
            "image is 20000×1 pixels; each side must be 1..=16384"
        ]
    ),
    // Minimised fuzz crasher: an image with neither `uri` nor `bufferView` panicked in the gltf crate.
    scene_case!(
        "glTF image without a source",
        "../fuzz/regressions/gltf/image-without-source.gltf",
        ["images[0] has neither `uri` nor `bufferView`"]
    ),
    scene_case!(
        "unsupported extension",
        "mesh.stl",
        ["unsupported file type \".stl\""]
    ),
    scene_case!(
        "scene is a directory",
        "a-folder.glb",
        ["is a directory, not a file"]
    ),
    // glTF.
    scene_case!(
        "glb truncated",
        "gltf-truncated.glb",
        ["truncated GLB: the header declares"]
    ),
    scene_case!(
        "glb wrong magic",
        "gltf-wrong-magic.glb",
        ["neither binary glTF"]
    ),
    scene_case!(
        "glb bad JSON chunk",
        "gltf-bad-json-chunk.glb",
        ["not a valid glTF 2.0 file", "line 1 column 43"]
    ),
    scene_case!(
        "accessor out of bounds",
        "gltf-accessor-oob.gltf",
        ["100 elements of 12 bytes (stride 12) do not fit in buffer view 0 (36 bytes)"]
    ),
    scene_case!(
        "index out of range",
        "gltf-index-oob.gltf",
        ["mesh 0 primitive 0: index 7 is out of range for 3 vertices"]
    ),
    scene_case!(
        "NaN positions",
        "gltf-nan-positions.gltf",
        ["mesh 0 primitive 0: a vertex position is not finite"]
    ),
    scene_case!(
        "partial triangle",
        "gltf-partial-triangle.gltf",
        ["index count 2 is not a multiple of 3"]
    ),
    scene_case!(
        "zero triangles",
        "gltf-zero-triangles.gltf",
        ["no node of the scene has a mesh"]
    ),
    scene_case!(
        "10^9 vertices",
        "gltf-absurd-count.gltf",
        ["accessor count 1000000000 is outside 1..=16777216"]
    ),
    scene_case!(
        "12 GB buffer",
        "gltf-absurd-buffer.gltf",
        ["cannot load buffer data: No such file"]
    ),
    // OBJ. A missing MTL or texture is an error (not a warning): a silently grey object would
    // label a dataset with the wrong look.
    scene_case!(
        "OBJ bad number",
        "obj-bad-number.obj",
        ["line 2: cannot parse OBJ: position parse error"]
    ),
    scene_case!(
        "OBJ index out of range",
        "obj-index-oob.obj",
        ["face vertex index out of bounds"]
    ),
    scene_case!(
        "OBJ NaN",
        "obj-nan.obj",
        ["a vertex position is not finite"]
    ),
    scene_case!("OBJ no faces", "obj-no-faces.obj", ["contains no faces"]),
    scene_case!(
        "OBJ not UTF-8",
        "obj-not-utf8.obj",
        ["stream did not contain valid UTF-8"]
    ),
    scene_case!(
        "MTL missing",
        "obj-missing-mtl.obj",
        [
            "cannot load material library",
            "no-such-library.mtl: No such file or directory"
        ]
    ),
    scene_case!(
        "MTL texture missing",
        "obj-missing-texture.obj",
        [
            "no-such-texture.png",
            "map_Kd of material \"red\": No such file"
        ]
    ),
    scene_case!(
        "MTL texture corrupt",
        "obj-corrupt-texture.obj",
        [
            "corrupt.png",
            "map_Kd of material \"red\": Format error decoding Png"
        ]
    ),
    // Flags.
    Case {
        name: "width beyond the limit",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--width",
            "100000",
            "--height",
            "24",
            "--msaa",
            "1",
        ],
        expect: &["--width", "100000 is not in 1..=16384"],
        code: 2,
    },
    Case {
        name: "camera file beyond the adapter limit",
        args: &[
            "render-view",
            "--camera",
            "{corpus}/camera-huge.json",
            "--out",
            "{out}",
            "--msaa",
            "1",
        ],
        expect: &[
            "image size 100000×24 is beyond this adapter's limit",
            "--width/--height",
        ],
        code: 1,
    },
    Case {
        name: "readback buffer beyond the adapter",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--width",
            "16384",
            "--height",
            "16384",
            "--msaa",
            "1",
        ],
        expect: &[
            "image size 16384×16384 needs a 2147483648-byte readback buffer",
            "--width/--height",
        ],
        code: 1,
    },
    Case {
        name: "msaa 3",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--width",
            "32",
            "--height",
            "24",
            "--msaa",
            "3",
        ],
        expect: &["--msaa", "MSAA must be 1 or 4, got `3`"],
        code: 2,
    },
    Case {
        name: "eye without look-at",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--width",
            "32",
            "--height",
            "24",
            "--eye",
            "1,2,3",
        ],
        expect: &["required arguments were not provided", "--look-at"],
        code: 2,
    },
    Case {
        name: "eye with two numbers",
        args: &[
            "render-view",
            "--out",
            "{out}",
            "--eye",
            "1,2",
            "--look-at",
            "0,0,0",
        ],
        expect: &[
            "--eye",
            "expected X,Y,Z (three comma-separated numbers), got `1,2`",
        ],
        code: 2,
    },
    Case {
        name: "out is a file",
        args: &[
            "render-view",
            "--out",
            "{tmp}/a-file.txt",
            "--width",
            "32",
            "--height",
            "24",
            "--msaa",
            "1",
        ],
        expect: &["a-file.txt exists and is not a folder"],
        code: 1,
    },
    Case {
        name: "out below a file",
        args: &[
            "render-view",
            "--out",
            "{tmp}/a-file.txt/sub",
            "--width",
            "32",
            "--height",
            "24",
            "--msaa",
            "1",
        ],
        expect: &[
            "cannot create output folder",
            "a-file.txt/sub",
            "Not a directory",
        ],
        code: 1,
    },
    Case {
        name: "camera not a rotation",
        args: &[
            "render-view",
            "--camera",
            "{corpus}/camera-not-rotation.json",
            "--out",
            "{out}",
            "--msaa",
            "1",
        ],
        expect: &[
            "camera-not-rotation.json: invalid camera",
            "must be a rotation matrix",
        ],
        code: 1,
    },
    Case {
        name: "camera file garbage",
        args: &[
            "render-view",
            "--camera",
            "{corpus}/camera-garbage.json",
            "--out",
            "{out}",
            "--msaa",
            "1",
        ],
        expect: &["camera-garbage.json: not a camera file", "line 1 column 16"],
        code: 1,
    },
    Case {
        name: "assets export into a file",
        args: &["assets", "export", "{tmp}/a-file.txt"],
        expect: &["cannot create output folder", "a-file.txt"],
        code: 1,
    },
];
