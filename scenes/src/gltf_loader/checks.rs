//! Checks on an untrusted glTF file made before anything is read or allocated from it:
//! container, required extensions, accessor counts and types, image sources and views, URIs.

use super::SUPPORTED_EXTENSIONS;

/// Refuse a required extension we do not read, naming it. The gltf crate checks
/// `extensionsRequired` against the extensions it parses itself; mesh quantization needs no
/// parsing (the attribute readers below take its types), so it is dropped from the list the
/// crate validates.
pub(super) fn check_required_extensions(
    json: &mut gltf::json::Root,
) -> std::result::Result<(), String> {
    for ext in &json.extensions_required {
        if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
            return Err(format!(
                "the file requires the glTF extension {ext:?}, which parallax does not support \
                 (supported: {})",
                SUPPORTED_EXTENSIONS.join(", ")
            ));
        }
    }
    json.extensions_required
        .retain(|e| e != "KHR_mesh_quantization");
    Ok(())
}

/// The component types and shapes glTF allows for the attributes we read; the gltf crate's
/// readers assume them (and panic on others).
pub(super) fn check_type(
    semantic: &gltf::Semantic,
    accessor: &gltf::Accessor,
) -> std::result::Result<(), String> {
    use gltf::Semantic as S;
    use gltf::accessor::{DataType as T, Dimensions as D};
    let (t, d) = (accessor.data_type(), accessor.dimensions());
    // KHR_mesh_quantization adds (normalized or not) 8/16-bit integer positions, normalized
    // signed 8/16-bit normals and signed texture coordinates to the core types.
    let normalized = accessor.normalized();
    let ok = match semantic {
        S::Positions => matches!(t, T::F32 | T::I8 | T::U8 | T::I16 | T::U16) && d == D::Vec3,
        S::Normals => (t == T::F32 || (matches!(t, T::I8 | T::I16) && normalized)) && d == D::Vec3,
        S::TexCoords(_) => matches!(t, T::F32 | T::I8 | T::U8 | T::I16 | T::U16) && d == D::Vec2,
        S::Colors(_) => matches!(t, T::F32 | T::U8 | T::U16) && matches!(d, D::Vec3 | D::Vec4),
        _ => true, // not read
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "component type {t:?} {d:?} is not allowed for this attribute"
        ))
    }
}

/// Every primitive's POSITION accessor index must exist (see [`load_gltf_slice`]).
pub(super) fn check_position_accessors(json: &gltf::json::Root) -> std::result::Result<(), String> {
    let positions = gltf::json::validation::Checked::Valid(gltf::json::mesh::Semantic::Positions);
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(index) = primitive.attributes.get(&positions)
                && index.value() >= json.accessors.len()
            {
                return Err(format!(
                    "mesh {m} primitive {p}: POSITION refers to accessor {} but the file has {}",
                    index.value(),
                    json.accessors.len()
                ));
            }
        }
    }
    Ok(())
}

/// glTF 2.0 requires each image to have exactly one of `uri` and `bufferView`, and a `mimeType`
/// with `bufferView`. The gltf crate's `Image::source()` unwraps these (found by fuzzing) and
/// its validation does not check them, so they are checked on the raw JSON first.
pub(super) fn check_image_sources(json: &gltf::json::Root) -> std::result::Result<(), String> {
    for (i, image) in json.images.iter().enumerate() {
        match (&image.uri, &image.buffer_view) {
            (None, None) => {
                return Err(format!(
                    "images[{i}] has neither `uri` nor `bufferView` (glTF requires exactly one)"
                ));
            }
            (Some(_), Some(_)) => {
                return Err(format!(
                    "images[{i}] has both `uri` and `bufferView` (glTF requires exactly one)"
                ));
            }
            (None, Some(_)) if image.mime_type.is_none() => {
                return Err(format!(
                    "images[{i}] has a `bufferView` but no `mimeType` (glTF requires one)"
                ));
            }
            _ => {}
        }
    }
    Ok(())
}

/// An image stored in a buffer view must lie inside its buffer's data: the gltf crate slices
/// `data[offset..offset + length]` unchecked when it decodes the image.
pub(super) fn check_image_views(
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<(), String> {
    for image in document.images() {
        // check_image_sources made `source()` safe: a bufferView always comes with a mimeType.
        if let gltf::image::Source::View { view, .. } = image.source() {
            let available = buffers.get(view.buffer().index()).map_or(0, |b| b.0.len());
            let end = view.offset().checked_add(view.length());
            if end.is_none_or(|end| end > available) {
                return Err(format!(
                    "images[{}]: buffer view {} (bytes {}..+{}) lies outside buffer {} ({available} bytes)",
                    image.index(),
                    view.index(),
                    view.offset(),
                    view.length(),
                    view.buffer().index()
                ));
            }
        }
    }
    Ok(())
}

/// Clearer messages than the gltf crate's for the two commonest broken containers: a file that
/// is neither GLB nor JSON (the crate reports a JSON error at 1:1) and a truncated GLB.
pub(super) fn check_container(bytes: &[u8]) -> std::result::Result<(), String> {
    const GLB_HEADER: usize = 12;
    if let Some(header) = bytes.strip_prefix(b"glTF") {
        if bytes.len() < GLB_HEADER {
            return Err(format!(
                "truncated GLB: {} bytes, shorter than the 12-byte header",
                bytes.len()
            ));
        }
        let declared = u32::from_le_bytes([header[4], header[5], header[6], header[7]]) as usize;
        if declared > bytes.len() {
            return Err(format!(
                "truncated GLB: the header declares {declared} bytes, the file has {}",
                bytes.len()
            ));
        }
        return Ok(());
    }
    let first = bytes
        .iter()
        .copied()
        .find(|b| !b.is_ascii_whitespace() && *b != 0xEF && *b != 0xBB && *b != 0xBF);
    if first != Some(b'{') {
        return Err("neither binary glTF (a .glb starts with the magic `glTF`) nor glTF JSON (starts with `{`)".into());
    }
    Ok(())
}

/// Relative URIs must percent-decode to UTF-8 (the gltf crate would panic otherwise).
pub(super) fn check_uris(document: &gltf::Document) -> std::result::Result<(), String> {
    let buffer_uris = document.buffers().filter_map(|b| match b.source() {
        gltf::buffer::Source::Uri(u) => Some(u),
        gltf::buffer::Source::Bin => None,
    });
    let image_uris = document.images().filter_map(|i| match i.source() {
        gltf::image::Source::Uri { uri, .. } => Some(uri),
        gltf::image::Source::View { .. } => None,
    });
    for uri in buffer_uris.chain(image_uris) {
        if uri.contains(':') {
            continue; // data: and file: URIs are handled without percent-decoding
        }
        let bytes = uri.as_bytes();
        let mut decoded = Vec::with_capacity(bytes.len());
        let mut i = 0;
        while i < bytes.len() {
            let hex = |b: u8| (b as char).to_digit(16);
            match (
                bytes[i],
                bytes.get(i + 1).copied().and_then(hex),
                bytes.get(i + 2).copied().and_then(hex),
            ) {
                (b'%', Some(h), Some(l)) => {
                    decoded.push((h * 16 + l) as u8);
                    i += 3;
                }
                (b, _, _) => {
                    decoded.push(b);
                    i += 1;
                }
            }
        }
        if String::from_utf8(decoded).is_err() {
            return Err(format!("URI {uri:?} does not percent-decode to UTF-8"));
        }
    }
    Ok(())
}
