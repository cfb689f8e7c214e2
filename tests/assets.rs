//! End-to-end test of `parallax assets export`: the built-in assets as `.glb` files that parallax
//! itself loads and renders.

mod common;
use common::parallax;

#[test]
fn exported_assets_load_and_render_as_one_framed_object() {
    let dir = tempfile::tempdir().unwrap();
    let assets = dir.path().join("assets");
    let result = parallax(&["assets", "export", assets.to_str().unwrap()]);
    assert!(
        result.status.success(),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    for name in ["monkey-head.glb", "vase.glb"] {
        let glb = assets.join(name);
        let bytes = std::fs::read(&glb).unwrap();
        assert_eq!(&bytes[..4], b"glTF", "{name} is a binary glTF");
        let out = dir.path().join(name);
        let result = parallax(&[
            "render-view",
            "--scene",
            glb.to_str().unwrap(),
            "--width",
            "64",
            "--height",
            "48",
            "--msaa",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
        let ids = image::open(out.join("ids.png")).unwrap().into_luma16();
        let covered = ids.pixels().filter(|p| p[0] != 0).count();
        // Automatic framing fits the bounding sphere: the asset fills a good part of the view
        // but not all of it.
        assert!(
            covered > 64 * 48 / 20 && covered < 64 * 48,
            "{name}: {covered} object pixels"
        );
        assert_eq!(ids.get_pixel(0, 0)[0], 0, "{name}: corner is background");
    }
}

#[test]
fn export_into_a_file_path_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("not-a-folder");
    std::fs::write(&file, "x").unwrap();
    let result = parallax(&["assets", "export", file.to_str().unwrap()]);
    assert!(!result.status.success());
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(
        stderr.contains("not-a-folder") && !stderr.contains("panicked"),
        "{stderr}"
    );
}
