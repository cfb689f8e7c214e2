//! A `recipe.randomize.materials` texture rule's `random_offset` and `rotation_deg`: drawn
//! after the repeat size, so every earlier draw stays as it was; labelled per mesh; absent
//! from labels (and drawing nothing) when the rule does not ask for them.

use dataset::PairMaker;
use dataset::manifest::{AdapterInfo, RenderSettings, RunParams};
use scenes::camera::ImageSize;
use serde_json::Value;

/// The labelled materials of the default scene's first pair with one texture rule on every
/// room mesh.
fn materials(extra: &str) -> Vec<Value> {
    let mut doc = scenes::default_scene().unwrap();
    doc.recipe.randomize.materials = serde_json::from_str(&format!(
        r#"[{{"kind": "room", "texture": {{"probability": 1, "kinds": ["checker", "stripes"]{extra}}}}}]"#
    ))
    .unwrap();
    let renderer = renderer::Renderer::new(renderer::Backend::Auto).unwrap();
    let run = RunParams::png(
        &doc,
        3,
        1,
        ImageSize {
            width: 64,
            height: 48,
        },
        RenderSettings::new(1, true),
        AdapterInfo::from(renderer.adapter()),
    );
    let mut maker = PairMaker::new(renderer, doc.scene.clone(), &run).unwrap();
    let label = serde_json::to_value(maker.make(0).unwrap().label).unwrap();
    label["randomization"]["materials"]
        .as_array()
        .unwrap()
        .clone()
}

#[test]
fn texture_offset_and_turn_are_drawn_last_and_labelled() {
    let plain = materials("");
    let turned = materials(r#", "random_offset": true, "rotation_deg": {"uniform": [-30, 30]}"#);
    assert!(plain.len() > 6, "{} room meshes", plain.len());
    assert_eq!(plain.len(), turned.len());
    let (a, b) = (&plain[0]["texture"], &turned[0]["texture"]);
    // The first mesh's earlier draws (kind, pool texture, repeat) are the same with the keys.
    for key in ["kind", "index", "tile_m", "uv_scale"] {
        assert!(!a[key].is_null(), "{key}: {a}");
        assert_eq!(a[key], b[key], "{key}: {a} / {b}");
    }
    assert_eq!(plain[0]["texture_draw"], turned[0]["texture_draw"]);
    let mut angles = Vec::new();
    for (p, t) in plain.iter().zip(&turned) {
        let (p, t) = (&p["texture"], &t["texture"]);
        assert!(
            p.get("uv_offset").is_none() && p.get("rotation_deg").is_none(),
            "{p}"
        );
        let offset: Vec<f64> = t["uv_offset"]
            .as_array()
            .map(|o| o.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default();
        assert!(
            offset.len() == 2 && offset.iter().all(|o| (0.0..1.0).contains(o)),
            "{t}"
        );
        let r = t["rotation_deg"].as_f64().unwrap_or(f64::NAN);
        assert!((-30.0..=30.0).contains(&r), "{t}");
        angles.push(r);
    }
    let spread = angles.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - angles.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(spread > 15.0, "{angles:?}");
}

#[test]
fn a_turn_outside_a_full_circle_is_refused() {
    let mut doc = scenes::default_scene().unwrap();
    doc.recipe.randomize.materials = serde_json::from_str(
        r#"[{"kind": "room", "texture": {"rotation_deg": {"uniform": [0, 400]}}}]"#,
    )
    .unwrap();
    let err = doc.recipe.randomize.validate().unwrap_err();
    assert!(err.contains("rotation_deg"), "{err}");
}
