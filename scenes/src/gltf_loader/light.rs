//! `KHR_lights_punctual` lights, converted to our world and light units.

use glam::{Mat4, Vec3};

use super::{GLTF_LIGHT_UNITS_PER_INTENSITY, ImportedLight};
use crate::model::Light;

/// A `KHR_lights_punctual` light on a node with world transform `world` (Z up): it sits at the
/// node's origin and shines along the node's −Z axis.
pub(super) fn import_light(
    light: &gltf::khr_lights_punctual::Light,
    node: &gltf::Node,
    world: Mat4,
) -> std::result::Result<ImportedLight, String> {
    use gltf::khr_lights_punctual::Kind;
    let what = format!("light {} (node {})", light.index(), node.index());
    let color = light.color();
    if !color.iter().all(|c| c.is_finite() && *c >= 0.0) {
        return Err(format!(
            "{what}: color {color:?} must be finite and non-negative"
        ));
    }
    let raw = light.intensity();
    if !(raw.is_finite() && raw >= 0.0) {
        return Err(format!(
            "{what}: intensity {raw} must be finite and non-negative"
        ));
    }
    let intensity = raw / GLTF_LIGHT_UNITS_PER_INTENSITY;
    let position = world.transform_point3(Vec3::ZERO);
    let axis = world.transform_vector3(Vec3::NEG_Z);
    let direction = axis.normalize_or_zero();
    if !position.is_finite() || direction == Vec3::ZERO {
        return Err(format!(
            "{what}: the node's transform gives no position or direction"
        ));
    }
    let kind = light.kind();
    let range = match (&kind, light.range()) {
        // glTF: a directional light has no range.
        (Kind::Directional, _) | (_, None) => None,
        (_, Some(r)) if r.is_finite() && r > 0.0 => Some(r),
        (_, Some(r)) => return Err(format!("{what}: range {r} must be a positive number")),
    };
    let light_model = match kind {
        Kind::Directional => Light::Sun {
            direction,
            color,
            intensity,
            // Our default sun softness: glTF gives a point-like sun no angular size.
            softness: 1.0,
        },
        Kind::Point => Light::Point {
            position,
            color,
            intensity,
        },
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => {
            let half_pi = std::f32::consts::FRAC_PI_2;
            let ok = inner_cone_angle >= 0.0
                && inner_cone_angle <= outer_cone_angle
                && outer_cone_angle > 0.0
                && outer_cone_angle <= half_pi;
            if !ok {
                return Err(format!(
                    "{what}: spot cone angles inner {inner_cone_angle} and outer \
                     {outer_cone_angle} rad must satisfy 0 <= inner <= outer <= π/2, outer > 0"
                ));
            }
            Light::Spot {
                position,
                direction,
                color,
                intensity,
                inner_angle: inner_cone_angle,
                outer_angle: outer_cone_angle,
            }
        }
    };
    let name = light
        .name()
        .or_else(|| node.name())
        .map(str::to_string)
        .unwrap_or_else(|| format!("light{}", light.index()));
    Ok(ImportedLight {
        name,
        light: light_model,
        range,
    })
}
