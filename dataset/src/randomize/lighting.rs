//! Lighting randomisation and sweeps: the sun, the ambient light and extra point lights.
//!
//! Draw order (from the pair's randomisation RNG, only for fields that are present): sun
//! azimuth, elevation, intensity, kelvin, softness; ambient intensity, kelvin; point-light
//! count, then per light x, y, z, intensity, kelvin. A sweep value replaces its parameter after
//! drawing, so every other value is the same at every sweep value.

use glam::DVec3;
use rand_chacha::ChaCha8Rng;
use scenes::kelvin_to_linear_rgb;
use scenes::recipe::randomize::{Randomize, Region};
use scenes::recipe::{Recipe, SweepParameter};
use scenes::{Light, Lighting};
use serde::{Deserialize, Serialize};

use super::draw::{draw, draw_count, draw_opt};
use super::room::Room;
use crate::error::{Error, Result};

/// The sun of a pair as parameters (what the label records).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SunValues {
    /// Where the sun stands, degrees counter-clockwise from +X.
    pub azimuth_deg: f64,
    /// Height above the horizon, degrees.
    pub elevation_deg: f64,
    /// Intensity.
    pub intensity: f64,
    /// Colour temperature, when drawn or swept (else the scene's colour is kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kelvin: Option<f64>,
    /// Linear RGB colour used.
    pub color: [f32; 3],
    /// Shadow softness, texels.
    pub softness: f64,
}

/// The ambient light of a pair as parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AmbientValues {
    /// Intensity (the largest channel of the ambient light).
    pub intensity: f64,
    /// Colour temperature, when drawn or swept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kelvin: Option<f64>,
}

/// One added point light.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointLightValues {
    /// World position, metres.
    pub position: [f64; 3],
    /// Intensity at 1 m.
    pub intensity: f64,
    /// Colour temperature, when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kelvin: Option<f64>,
}

/// Everything drawn for a pair's lighting.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LightingDraw {
    /// The sun (present when randomised or swept).
    pub sun: Option<SunValues>,
    /// The ambient light (present when randomised or swept).
    pub ambient: Option<AmbientValues>,
    /// Added point lights (`None` without `point_lights`).
    pub point_lights: Option<Vec<PointLightValues>>,
}

/// The scene's first sun as parameters, or the default sun when the scene has none.
pub fn scene_sun(base: &Lighting) -> SunValues {
    let default = Lighting::default();
    let sun = base
        .lights
        .iter()
        .chain(default.lights.iter())
        .find(|l| matches!(l, Light::Sun { .. }));
    match sun {
        Some(Light::Sun {
            direction,
            color,
            intensity,
            softness,
        }) => {
            // The light travels along `direction`; the sun stands opposite it.
            let to_sun = -direction.as_dvec3().normalize();
            SunValues {
                azimuth_deg: libm::atan2(to_sun.y, to_sun.x).to_degrees(),
                elevation_deg: libm::asin(to_sun.z.clamp(-1.0, 1.0)).to_degrees(),
                intensity: f64::from(*intensity),
                kelvin: None,
                color: *color,
                softness: f64::from(*softness),
            }
        }
        _ => SunValues {
            azimuth_deg: 0.0,
            elevation_deg: 45.0,
            intensity: 3.0,
            kelvin: None,
            color: [1.0; 3],
            softness: 1.0,
        },
    }
}

/// Refuse, before anything is rendered or written, a recipe whose pairs can hold more lights
/// than the renderer draws in one frame ([`renderer::MAX_LIGHTS`]): the scene's own lights, a
/// sun the randomiser or a sweep adds to a scene without one, the most point lights
/// `recipe.randomize.point_lights` draws and, in a room with a ceiling (which drops the suns),
/// the most lamps of `recipe.procedural.room.ceiling`. Found only at render time, the error
/// would stop a run part-way.
pub fn check_light_budget(base: &Lighting, recipe: &Recipe) -> Result<()> {
    let most = |d: &scenes::Distribution| d.support().1.round().max(0.0) as usize;
    let own = base.light_count();
    let suns = base
        .lights
        .iter()
        .filter(|l| matches!(l, Light::Sun { .. }))
        .count();
    let sweeps_sun = recipe
        .sweep
        .as_ref()
        .is_some_and(|s| s.parameter.name().starts_with("sun."));
    let added_sun = usize::from(suns == 0 && (recipe.randomize.sun.is_some() || sweeps_sun));
    let points = recipe
        .randomize
        .point_lights
        .as_ref()
        .map_or(0, |p| most(&p.count));
    let lamps = recipe
        .procedural
        .as_ref()
        .and_then(|p| p.room.ceiling.as_ref())
        .map(|c| most(&c.lamps.count));
    let open = own + added_sun + points;
    let closed = lamps.map_or(0, |l| own - suns + points + l);
    let worst = open.max(closed);
    if worst <= renderer::MAX_LIGHTS {
        return Ok(());
    }
    let mut parts = vec![format!("{own} of the scene file")];
    if added_sun == 1 {
        parts.push("a sun the recipe adds".into());
    }
    if points > 0 {
        parts.push(format!(
            "up to {points} from recipe.randomize.point_lights.count"
        ));
    }
    if let Some(l) = lamps.filter(|_| closed >= open) {
        parts.push(format!(
            "up to {l} lamps from recipe.procedural.room.ceiling.lamps.count (a ceiling drops the scene's suns: {suns})"
        ));
    }
    Err(Error::InvalidArgument(format!(
        "a pair can hold up to {worst} lights ({}), but the renderer draws at most {} per \
         frame: lower those counts",
        parts.join(", "),
        renderer::MAX_LIGHTS
    )))
}

/// The linear RGB colour of a colour temperature, as a dataset error.
pub(crate) fn kelvin_rgb(kelvin: f64) -> Result<[f32; 3]> {
    kelvin_to_linear_rgb(kelvin)
        .map_err(|e| Error::InvalidArgument(format!("colour temperature {kelvin} K: {e}")))
}

/// Draw a pair's lighting (see the module docs for the order).
pub fn draw_lighting(
    r: &Randomize,
    base: &Lighting,
    room: Option<&Room>,
    rng: &mut ChaCha8Rng,
) -> Result<LightingDraw> {
    let mut out = LightingDraw::default();
    if let Some(s) = &r.sun {
        let mut sun = scene_sun(base);
        if let Some(v) = draw_opt(&s.azimuth_deg, rng) {
            sun.azimuth_deg = v;
        }
        if let Some(v) = draw_opt(&s.elevation_deg, rng) {
            sun.elevation_deg = v;
        }
        if let Some(v) = draw_opt(&s.intensity, rng) {
            sun.intensity = v;
        }
        if let Some(k) = draw_opt(&s.kelvin, rng) {
            sun.kelvin = Some(k);
            sun.color = kelvin_rgb(k)?;
        }
        if let Some(v) = draw_opt(&s.softness, rng) {
            sun.softness = v;
        }
        out.sun = Some(sun);
    }
    if let Some(a) = &r.ambient {
        let mut ambient = scene_ambient(base);
        if let Some(v) = draw_opt(&a.intensity, rng) {
            ambient.intensity = v;
        }
        ambient.kelvin = draw_opt(&a.kelvin, rng);
        out.ambient = Some(ambient);
    }
    if let Some(p) = &r.point_lights {
        let n = draw_count(&p.count, rng);
        let region = match (&p.region, room) {
            (Some(region), _) => region.clone(),
            (None, Some(room)) => room_light_region(room),
            (None, None) => {
                return Err(Error::InvalidArgument(
                    "recipe.randomize.point_lights: the target stands on no room floor; give point_lights.region".into(),
                ));
            }
        };
        let mut lights = Vec::with_capacity(n);
        for _ in 0..n {
            let position: [f64; 3] = std::array::from_fn(|k| {
                draw(
                    &scenes::Distribution::Uniform {
                        min: region.min[k],
                        max: region.max[k],
                    },
                    rng,
                )
            });
            let intensity = draw(&p.intensity, rng);
            let kelvin = draw_opt(&p.kelvin, rng);
            lights.push(PointLightValues {
                position,
                intensity,
                kelvin,
            });
        }
        out.point_lights = Some(lights);
    }
    Ok(out)
}

/// The default point-light region of a room: its floor, inset 0.2 m, from 0.5 m above the
/// floor to 0.1 m below the top of its walls.
pub fn room_light_region(room: &Room) -> Region {
    let b = room.floor_bounds;
    let inset = |lo: f64, hi: f64| {
        if hi - lo > 0.4 {
            (lo + 0.2, hi - 0.2)
        } else {
            ((lo + hi) / 2.0, (lo + hi) / 2.0)
        }
    };
    let (x0, x1) = inset(b.min.x, b.max.x);
    let (y0, y1) = inset(b.min.y, b.max.y);
    let z0 = b.max.z + 0.5;
    let z1 = (room.top_z - 0.1).max(z0);
    Region {
        min: [x0, y0, z0],
        max: [x1, y1, z1],
    }
}

/// The scene's ambient light as an intensity (its largest channel).
pub fn scene_ambient(base: &Lighting) -> AmbientValues {
    let max = base.ambient.iter().copied().fold(0.0f32, f32::max);
    AmbientValues {
        intensity: f64::from(max),
        kelvin: None,
    }
}

/// Replace the swept parameter in a pair's draw (creating the sun or ambient entry from the
/// scene when it was not randomised).
pub fn apply_sweep(
    draw: &mut LightingDraw,
    base: &Lighting,
    parameter: SweepParameter,
    value: f64,
) -> Result<()> {
    use SweepParameter as P;
    match parameter {
        P::SunAzimuthDeg | P::SunElevationDeg | P::SunIntensity | P::SunKelvin | P::SunSoftness => {
            let sun = draw.sun.get_or_insert_with(|| scene_sun(base));
            match parameter {
                P::SunAzimuthDeg => sun.azimuth_deg = value,
                P::SunElevationDeg => sun.elevation_deg = value,
                P::SunIntensity => sun.intensity = value,
                P::SunKelvin => {
                    sun.kelvin = Some(value);
                    sun.color = kelvin_rgb(value)?;
                }
                _ => sun.softness = value,
            }
        }
        P::AmbientIntensity | P::AmbientKelvin => {
            let ambient = draw.ambient.get_or_insert_with(|| scene_ambient(base));
            if parameter == P::AmbientIntensity {
                ambient.intensity = value;
            } else {
                ambient.kelvin = Some(value);
            }
        }
    }
    Ok(())
}

/// The lights a pair is rendered with: the scene's, with the first sun and the ambient light
/// replaced when drawn, and the point lights appended.
pub fn build_lighting(draw: &LightingDraw, base: &Lighting) -> Result<Lighting> {
    let mut lighting = base.clone();
    if let Some(s) = &draw.sun {
        let (az, el) = (s.azimuth_deg.to_radians(), s.elevation_deg.to_radians());
        let to_sun = DVec3::new(
            libm::cos(el) * libm::cos(az),
            libm::cos(el) * libm::sin(az),
            libm::sin(el),
        );
        let sun = Light::Sun {
            direction: (-to_sun).as_vec3(),
            color: s.color,
            intensity: s.intensity as f32,
            softness: s.softness as f32,
        };
        match lighting
            .lights
            .iter_mut()
            .find(|l| matches!(l, Light::Sun { .. }))
        {
            Some(slot) => *slot = sun,
            None => lighting.lights.insert(0, sun),
        }
    }
    if let Some(a) = &draw.ambient {
        let color = match a.kelvin {
            Some(k) => kelvin_rgb(k)?,
            None => {
                let max = base.ambient.iter().copied().fold(0.0f32, f32::max);
                if max > 0.0 {
                    base.ambient.map(|c| c / max)
                } else {
                    [1.0; 3]
                }
            }
        };
        lighting.ambient = color.map(|c| (f64::from(c) * a.intensity) as f32);
    }
    for p in draw.point_lights.iter().flatten() {
        let color = match p.kelvin {
            Some(k) => kelvin_rgb(k)?,
            None => [1.0; 3],
        };
        lighting.lights.push(Light::Point {
            position: DVec3::from_array(p.position).as_vec3(),
            color,
            intensity: p.intensity as f32,
        });
    }
    Ok(lighting)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::randomize::draw::randomize_rng;

    /// The light budget of `recipe` (JSON) over `base`: `Ok` or the error message.
    fn budget(base: &Lighting, recipe: &str) -> std::result::Result<(), String> {
        let recipe: Recipe = serde_json::from_str(recipe).unwrap();
        check_light_budget(base, &recipe).map_err(|e| e.to_string())
    }

    #[test]
    fn the_light_budget_counts_what_a_pair_can_hold() {
        let one_sun = Lighting::default();
        let no_sun = Lighting {
            lights: Vec::new(),
            ..Lighting::default()
        };
        let points = |n: u32| format!(r#"{{"randomize": {{"point_lights": {{"count": {n}}}}}}}"#);
        // Open rooms: the scene's sun plus up to 15 point lights fit the 16; 16 do not.
        assert!(budget(&one_sun, &points(15)).is_ok());
        let e = budget(&one_sun, &points(16)).unwrap_err();
        assert!(
            e.contains("up to 17 lights") && e.contains("point_lights.count"),
            "{e}"
        );
        // A randomised sun is added to a scene without one.
        let sun_and_16 =
            r#"{"randomize": {"sun": {}, "point_lights": {"count": {"uniform": [0, 16]}}}}"#;
        let e = budget(&no_sun, sun_and_16).unwrap_err();
        assert!(
            e.contains("up to 17 lights") && e.contains("a sun the recipe adds"),
            "{e}"
        );
        assert!(budget(&no_sun, &points(16)).is_ok());
        // Under a ceiling the sun goes and the lamps come: 8 + 8 fit, 8 + 9 do not.
        let closed = |n: u32| {
            format!(
                r#"{{"procedural": {{"room": {{"ceiling": {{"lamps": {{"count": 8}}}}}}}},
                    "randomize": {{"point_lights": {{"count": {n}}}}}}}"#
            )
        };
        assert!(budget(&one_sun, &closed(8)).is_ok());
        let e = budget(&one_sun, &closed(9)).unwrap_err();
        assert!(
            e.contains("up to 17 lights") && e.contains("ceiling.lamps.count"),
            "{e}"
        );
        assert!(budget(&one_sun, "{}").is_ok());
    }

    fn randomize(text: &str) -> Randomize {
        let r: Randomize = serde_json::from_str(text).unwrap();
        r.validate().unwrap();
        r
    }

    #[test]
    fn scene_sun_round_trips_through_angles() {
        let base = scenes::default_scene().unwrap().scene.lighting;
        let sun = scene_sun(&base);
        assert!(
            (sun.azimuth_deg - 90.0).abs() < 1e-4 && (sun.elevation_deg - 60.0).abs() < 1e-4,
            "{sun:?}"
        );
        let rebuilt = build_lighting(
            &LightingDraw {
                sun: Some(sun),
                ..Default::default()
            },
            &base,
        )
        .unwrap();
        let (Light::Sun { direction: a, .. }, Light::Sun { direction: b, .. }) =
            (&base.lights[0], &rebuilt.lights[0])
        else {
            panic!("the thesis scene starts with a sun")
        };
        assert!((*a - *b).length() < 1e-6);
        assert_eq!(rebuilt.ambient, base.ambient);
    }

    #[test]
    fn drawn_lighting_stays_in_the_distributions_and_reaches_the_lights() {
        let base = scenes::default_scene().unwrap().scene.lighting;
        let r = randomize(
            r#"{"sun": {"azimuth_deg": {"uniform": [0, 360]}, "elevation_deg": {"uniform": [10, 80]},
                        "intensity": {"normal": {"mean": 3, "std": 1, "min": 1, "max": 5}},
                        "kelvin": {"choice": [3000, 6500]}, "softness": {"uniform": [0, 4]}},
                "ambient": {"intensity": {"uniform": [0.1, 0.6]}, "kelvin": {"uniform": [5000, 9000]}},
                "point_lights": {"count": {"choice": [0, 1, 3]}, "region": {"min": [0, 0, 1], "max": [2, 3, 2]},
                                 "intensity": {"uniform": [1, 4]}, "kelvin": 2700}}"#,
        );
        let mut counts = [0usize; 4];
        for i in 0..500 {
            let mut rng = randomize_rng(1, i);
            let d = draw_lighting(&r, &base, None, &mut rng).unwrap();
            let sun = d.sun.clone().unwrap();
            assert!(
                (0.0..=360.0).contains(&sun.azimuth_deg)
                    && (10.0..=80.0).contains(&sun.elevation_deg)
            );
            assert!((1.0..=5.0).contains(&sun.intensity) && (0.0..=4.0).contains(&sun.softness));
            assert!(sun.kelvin == Some(3000.0) || sun.kelvin == Some(6500.0));
            let amb = d.ambient.clone().unwrap();
            assert!(
                (0.1..=0.6).contains(&amb.intensity)
                    && (5000.0..=9000.0).contains(&amb.kelvin.unwrap())
            );
            let lights = d.point_lights.clone().unwrap();
            counts[lights.len()] += 1;
            for p in &lights {
                assert!(p.position[0] >= 0.0 && p.position[0] <= 2.0 && p.position[1] <= 3.0);
                assert!((1.0..=2.0).contains(&p.position[2]) && (1.0..=4.0).contains(&p.intensity));
            }
            let built = build_lighting(&d, &base).unwrap();
            assert_eq!(built.lights.len(), base.lights.len() + lights.len());
            let Light::Sun { intensity, .. } = built.lights[0] else {
                panic!("sun first")
            };
            assert_eq!(intensity, sun.intensity as f32);
            let max = built.ambient.iter().copied().fold(0.0f32, f32::max);
            assert!(
                (f64::from(max) - amb.intensity).abs() < 1e-6,
                "ambient max {max} vs {}",
                amb.intensity
            );
        }
        assert_eq!(counts[2], 0);
        assert!(
            counts[0] > 100 && counts[1] > 100 && counts[3] > 100,
            "{counts:?}"
        );
    }

    #[test]
    fn sweeps_replace_only_their_parameter() {
        let base = scenes::default_scene().unwrap().scene.lighting;
        let mut d = LightingDraw::default();
        apply_sweep(&mut d, &base, SweepParameter::SunElevationDeg, 15.0).unwrap();
        let sun = d.sun.clone().unwrap();
        assert_eq!(sun.elevation_deg, 15.0);
        assert!((sun.azimuth_deg - 90.0).abs() < 1e-4);
        assert!(d.ambient.is_none());
        let built = build_lighting(&d, &base).unwrap();
        let Light::Sun { direction, .. } = built.lights[0] else {
            panic!("sun first")
        };
        assert!((f64::from(-direction.z) - 15f64.to_radians().sin()).abs() < 1e-6);
        apply_sweep(&mut d, &base, SweepParameter::AmbientIntensity, 0.9).unwrap();
        let built = build_lighting(&d, &base).unwrap();
        assert!((built.ambient[2] - 0.9).abs() < 1e-6, "{:?}", built.ambient);
    }
}
