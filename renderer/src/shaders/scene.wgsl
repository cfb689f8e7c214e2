// Scene shaders: shadow map, lit colour, labels (planar depth bits + instance id), silhouettes.
// Conventions: see docs/renderer.md. All colour maths in linear RGB; the colour target is sRGB.

const PI: f32 = 3.14159265358979;
const MAX_LIGHTS: u32 = 16u;
// Light counts each colour pipeline is compiled for (`pipelines::ColorKey`): constant loop
// counts let the compiler unroll the light loops, which llvmpipe would otherwise run at least
// once even with no light of that kind.
override SUNS: u32 = 0u;
override LOCAL_LIGHTS: u32 = 0u;
// Whether the frame has a shadow map: without one the lookups compile away.
override SHADOWS: bool = false;
// Whether any point or spot light of the frame has a range: without one the range window
// compiles away (frames without ranges shade exactly as before, at the same cost).
override RANGED: bool = false;
// Whether the drawn material has a texture: without one the fetch compiles away.
override TEXTURED: bool = true;
// Whether the drawn material emits light: without emission the emissive term compiles away, so
// other materials' shading is unchanged to the bit and costs nothing more.
override EMISSIVE: bool = false;
// Unlit materials (glTF KHR_materials_unlit): the colour is the base colour, no lighting.
override UNLIT: bool = false;
// Whether the frame has an environment map: without one its lighting compiles away, so frames
// without a map shade exactly as before.
override ENVIRONMENT: bool = false;

struct Light {
    // x: kind (0 sun, 1 point, 2 spot), y: cos(inner angle), z: cos(outer angle), w: range in
    // metres (0: unlimited).
    kind: vec4<f32>,
    position: vec4<f32>,
    // Unit travel direction (sun) or axis (spot).
    direction: vec4<f32>,
    // Linear colour × intensity × π (renderer units, see docs).
    radiance: vec4<f32>,
}

struct Frame {
    projection: mat4x4<f32>,
    shadow_view_proj: mat4x4<f32>,
    camera_position: vec4<f32>,
    ambient: vec4<f32>,
    // x: shadows on (1/0), y: PCF radius in texels, z: 1 / map size, w: normal offset (m).
    shadow: vec4<f32>,
    // x: light count, y: index of the shadow-casting sun (0, or none: u32 max), z: number of
    // suns. Suns come first in `lights` (the shadow-casting one at 0), then point and spot
    // lights.
    counts: vec4<u32>,
    lights: array<Light, MAX_LIGHTS>,
}

// The environment map of a frame (see docs/renderer.md, "Environment lighting").
struct EnvironmentLight {
    // Diffuse spherical-harmonic coefficients × intensity (rgb), in the map's frame:
    // Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22 (scenes::environment::sh_basis).
    sh: array<vec4<f32>, 9>,
    // x, y: cos and sin of −rotation (world → map frame about +Z), z: intensity.
    rotation: vec4<f32>,
    // 1/fx, 1/fy, cx, cy: pixel → camera ray.
    inverse_intrinsics: vec4<f32>,
    // Camera (OpenCV axes) → world rotation.
    camera_to_world: mat4x4<f32>,
}

struct Object {
    model: mat4x4<f32>,
    // Object → camera (OpenCV axes), composed in f64 on the CPU for depth precision.
    model_view: mat4x4<f32>,
    normal: mat4x4<f32>,
    // x: instance id (object index + 1).
    id: vec4<u32>,
}

struct Material {
    base_color: vec4<f32>,
    // x: metallic, y: perceptual roughness, z: double-sided (1/0), w: sine of the UV turn
    // between the scale and the offset.
    params: vec4<f32>,
    // xy: UV scale (per-view overrides tile textures; 1 = unchanged); zw: UV offset, last.
    uv_transform: vec4<f32>,
    // rgb: emitted light (renderer units), multiplied by the emissive texture; w: cosine of
    // the UV turn minus 1.
    emissive: vec4<f32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
@group(0) @binding(1) var<uniform> environment: EnvironmentLight;
@group(0) @binding(2) var environment_map: texture_2d<f32>;
@group(0) @binding(3) var environment_sampler: sampler;
@group(1) @binding(0) var<uniform> object: Object;
@group(2) @binding(0) var<uniform> material: Material;
@group(2) @binding(1) var base_texture: texture_2d<f32>;
@group(2) @binding(2) var base_sampler: sampler;
@group(2) @binding(3) var emissive_texture: texture_2d<f32>;
@group(2) @binding(4) var emissive_sampler: sampler;
@group(3) @binding(0) var shadow_map: texture_depth_2d;
@group(3) @binding(1) var shadow_sampler: sampler_comparison;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) color: vec4<f32>,
}

// ---------------------------------------------------------------- shadow map

@vertex
fn vs_shadow(v: VertexIn) -> @builtin(position) vec4<f32> {
    return frame.shadow_view_proj * (object.model * vec4<f32>(v.position, 1.0));
}

// ---------------------------------------------------------------- labels

struct LabelsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) z_cam: f32,
    @location(1) @interpolate(flat) id: u32,
}

@vertex
fn vs_labels(v: VertexIn) -> LabelsOut {
    let p_cam = object.model_view * vec4<f32>(v.position, 1.0);
    var out: LabelsOut;
    out.clip = frame.projection * p_cam;
    out.z_cam = p_cam.z;
    out.id = object.id.x;
    return out;
}

// Depth as raw f32 bits (GL cannot render to R32Float), id in the second channel.
@fragment
fn fs_labels(in: LabelsOut) -> @location(0) vec2<u32> {
    return vec2<u32>(bitcast<u32>(in.z_cam), in.id);
}

// One object's silhouette: its id wherever it covers the pixel, drawn with no depth test.
@fragment
fn fs_silhouette(in: LabelsOut) -> @location(0) u32 {
    return in.id;
}

// ---------------------------------------------------------------- colour

struct ColorOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world_position: vec3<f32>,
    @location(1) world_normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) color: vec4<f32>,
    @location(4) z_cam: f32,
    @location(5) @interpolate(flat) id: u32,
}

@vertex
fn vs_color(v: VertexIn) -> ColorOut {
    let p_cam = object.model_view * vec4<f32>(v.position, 1.0);
    var out: ColorOut;
    out.clip = frame.projection * p_cam;
    out.world_position = (object.model * vec4<f32>(v.position, 1.0)).xyz;
    out.world_normal = (object.normal * vec4<f32>(v.normal, 0.0)).xyz;
    out.uv = v.uv;
    out.color = v.color;
    out.z_cam = p_cam.z;
    out.id = object.id.x;
    return out;
}

// Software rasterisers (llvmpipe, which Mesa's lavapipe uses) run both sides of every `if`
// with lanes masked off, even when the condition is uniform; a loop runs as many iterations as
// its busiest lane needs, but at least one (measured: an empty loop costs one masked pass
// through its body). So the shadow
// taps are loops whose per-fragment length is 0 where no lookup is needed (shadows off,
// outside the map, surface facing away from the sun), 4 corner taps where those agree (fully
// lit or fully shadowed, far from a penumbra) and the whole kernel only in a penumbra.

fn shadow_factor(world_position: vec3<f32>, normal: vec3<f32>, wanted: bool) -> f32 {
    // Normal offset keeps lit surfaces from shadowing themselves (acne).
    let p = frame.shadow_view_proj * vec4<f32>(world_position + normal * frame.shadow.w, 1.0);
    let ndc = p.xyz / p.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    let inside = all(uv >= vec2<f32>(0.0)) && all(uv <= vec2<f32>(1.0)) && ndc.z <= 1.0;
    let on = SHADOWS && wanted && frame.shadow.x >= 0.5 && inside;
    let reference = ndc.z - 0.0005;
    let radius = frame.shadow.y;
    // n×n taps spread over [−radius, radius] texels (n = 2..4 grows with the radius; one tap
    // when the radius is below a quarter texel); each tap is itself a 2×2 bilinear compare, so
    // few taps already give a smooth penumbra.
    let n = select(i32(clamp(round(radius) + 1.0, 2.0, 4.0)), 1, radius < 0.25);
    let last = n - 1;
    let half = f32(last) * 0.5;
    let step = select(radius * frame.shadow.z / max(half, 0.5), 0.0, n == 1);
    var lit = 0.0;
    var used = 0.0;
    // The kernel's corners first (the only tap when n = 1)...
    let corners = select(0, min(n * n, 4), on);
    for (var t = 0; t < corners; t++) {
        let cell = vec2<i32>(select(0, last, (t & 1) == 1), select(0, last, t >= 2));
        let offset = (vec2<f32>(cell) - vec2<f32>(half)) * step;
        lit += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + offset, reference);
        used += 1.0;
    }
    // ...then, only where they disagree (a penumbra), the other cells in row-major order.
    // Cells are counted row by row: a division or modulo per tap would be emulated lane by
    // lane in software.
    let rows = select(0, n, on && n > 2 && lit > 0.0 && lit < 4.0);
    for (var row = 0; row < rows; row++) {
        for (var col = 0; col < n; col++) {
            if (row == 0 || row == last) && (col == 0 || col == last) {
                continue;
            }
            let offset = (vec2<f32>(f32(col), f32(row)) - vec2<f32>(half)) * step;
            lit += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + offset, reference);
            used += 1.0;
        }
    }
    return select(1.0, lit / max(used, 1.0), on);
}

// Lambert diffuse + GGX specular (Smith–Schlick visibility, Schlick Fresnel), times n·l.
fn shade(n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, base: vec3<f32>, metallic: f32, roughness: f32) -> vec3<f32> {
    let n_dot_l = dot(n, l);
    if n_dot_l <= 0.0 {
        return vec3<f32>(0.0);
    }
    let n_dot_v = max(dot(n, v), 1e-4);
    let h = normalize(v + l);
    let n_dot_h = max(dot(n, h), 0.0);
    let v_dot_h = max(dot(v, h), 0.0);
    let a = max(roughness * roughness, 0.002);
    let a2 = a * a;
    let denom = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    let d = a2 / (PI * denom * denom);
    let k = a * 0.5;
    let g = (n_dot_v / (n_dot_v * (1.0 - k) + k)) * (n_dot_l / (n_dot_l * (1.0 - k) + k));
    let f0 = mix(vec3<f32>(0.04), base, metallic);
    // (1 − v·h)⁵ by multiplication: a software `pow` is an exp2 and a log2.
    let x = 1.0 - v_dot_h;
    let x2 = x * x;
    let f = f0 + (vec3<f32>(1.0) - f0) * (x2 * x2 * x);
    let specular = d * g * f / max(4.0 * n_dot_l * n_dot_v, 1e-4);
    let diffuse = (vec3<f32>(1.0) - f) * (1.0 - metallic) * base / PI;
    return (diffuse + specular) * n_dot_l;
}

// ---------------------------------------------------------------- environment

// A world direction turned into the environment map's frame (about +Z).
fn to_map_frame(d: vec3<f32>) -> vec3<f32> {
    let c = environment.rotation.x;
    let s = environment.rotation.y;
    return vec3<f32>(c * d.x - s * d.y, s * d.x + c * d.y, d.z);
}

// Light a white Lambert surface with world normal `n` reflects of the map: the order-2
// spherical-harmonic sum (irradiance / π, premultiplied on the CPU). Nine constants and no
// texture fetch: cheap on software rasterisers.
fn environment_diffuse(world_normal: vec3<f32>) -> vec3<f32> {
    let d = to_map_frame(world_normal);
    let sh = environment.sh;
    var e = sh[0].rgb * 0.282095;
    e += (sh[1].rgb * d.y + sh[2].rgb * d.z + sh[3].rgb * d.x) * 0.488603;
    e += (sh[4].rgb * (d.x * d.y) + sh[5].rgb * (d.y * d.z) + sh[7].rgb * (d.x * d.z)) * 1.092548;
    e += sh[6].rgb * (0.315392 * (3.0 * d.z * d.z - 1.0));
    e += sh[8].rgb * (0.546274 * (d.x * d.x - d.y * d.y));
    // The truncated series can ring below zero opposite a small bright source.
    return max(e, vec3<f32>(0.0));
}

// Equirectangular coordinates of a map-frame direction: u = 0.5 − atan2(y, x)/2π (the centre
// column looks along +X), v = acos(z)/π (the top row is the zenith).
fn equirect_uv(d: vec3<f32>) -> vec2<f32> {
    let u = 0.5 - atan2(d.y, d.x) / (2.0 * PI);
    let v = acos(clamp(d.z, -1.0, 1.0)) / PI;
    return vec2<f32>(u, v);
}

// A full-screen triangle at the far plane (reversed Z: depth 0).
@vertex
fn vs_background(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32(i32(i & 1u) * 4 - 1);
    let y = f32(i32(i >> 1u) * 4 - 1);
    return vec4<f32>(x, y, 0.0, 1.0);
}

// The map's radiance in the direction of the pixel's ray, times the intensity.
fn background_color(position: vec4<f32>) -> vec3<f32> {
    // Framebuffer x = OpenCV u + 0.5 (see projection.rs).
    let k = environment.inverse_intrinsics;
    let ray_cam = vec3<f32>((position.x - 0.5 - k.z) * k.x, (position.y - 0.5 - k.w) * k.y, 1.0);
    let ray = normalize((environment.camera_to_world * vec4<f32>(ray_cam, 0.0)).xyz);
    let uv = equirect_uv(to_map_frame(ray));
    // Level 0 only: the u seam would otherwise pick a tiny mip from its derivative jump.
    let radiance = textureSampleLevel(environment_map, environment_sampler, uv, 0.0).rgb;
    return radiance * environment.rotation.z;
}

@fragment
fn fs_background(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(background_color(position), 1.0);
}

// Single-sample frames: the labels target is attached but masked (background stays id 0).
@fragment
fn fs_background_both(@builtin(position) position: vec4<f32>) -> BothOut {
    var out: BothOut;
    out.color = vec4<f32>(background_color(position), 1.0);
    out.labels = vec2<u32>(0u);
    return out;
}

// ---------------------------------------------------------------- lighting

// The material's texture coordinates: scaled, turned, then offset. The turn's sine and
// cosine come from the CPU (no trigonometry or branch per fragment); unturned materials pick
// the one multiply-add they always had, so their pixels do not move by a rounding.
fn material_uv(uv: vec2<f32>) -> vec2<f32> {
    let plain = uv * material.uv_transform.xy + material.uv_transform.zw;
    let s = material.params.w;
    let c = 1.0 + material.emissive.w;
    let scaled = uv * material.uv_transform.xy;
    let turned = vec2<f32>(c * scaled.x - s * scaled.y, s * scaled.x + c * scaled.y)
        + material.uv_transform.zw;
    return select(turned, plain, s == 0.0 && material.emissive.w == 0.0);
}

fn lit_color(in: ColorOut, front_facing: bool) -> vec3<f32> {
    var n = normalize(in.world_normal);
    if !front_facing {
        // Only double-sided materials reach here with back faces (others are culled).
        n = -n;
    }
    // Untextured materials skip the fetch (it would return the white texel's 1.0).
    var texel = vec4<f32>(1.0);
    if TEXTURED {
        texel = textureSample(base_texture, base_sampler, material_uv(in.uv));
    }
    let base = (material.base_color * texel * in.color).rgb;
    if UNLIT {
        return base;
    }
    let metallic = clamp(material.params.x, 0.0, 1.0);
    let roughness = clamp(material.params.y, 0.0, 1.0);
    let v = normalize(frame.camera_position.xyz - in.world_position);
    let f0 = mix(vec3<f32>(0.04), base, metallic);
    var color = frame.ambient.rgb * (base * (1.0 - metallic) + f0);
    if ENVIRONMENT {
        // Diffuse light of the map, weighted like the ambient term (a constant map is exactly
        // an ambient light of its radiance).
        color += environment_diffuse(n) * (base * (1.0 - metallic) + f0);
    }
    // The shadow sun's lookups, once, outside the light loop (see `shadow_factor`). A surface
    // facing away from the sun gets nothing from it, so it needs no lookup.
    let facing_sun = SUNS > 0u && dot(n, -frame.lights[0].direction.xyz) > 0.0;
    let shadow = shadow_factor(in.world_position, n, frame.counts.y == 0u && facing_sun);
    // One loop per kind of light instead of an `if` on the kind (llvmpipe would run the code
    // of every kind for every light), each with a constant count (see `SUNS`).
    for (var i = 0u; i < min(SUNS, MAX_LIGHTS); i++) {
        let light = frame.lights[i];
        let radiance = light.radiance.rgb * select(1.0, shadow, i == frame.counts.y);
        color += radiance * shade(n, v, -light.direction.xyz, base, metallic, roughness);
    }
    for (var i = SUNS; i < min(SUNS + LOCAL_LIGHTS, MAX_LIGHTS); i++) {
        let light = frame.lights[i];
        let to_light = light.position.xyz - in.world_position;
        let d2 = max(dot(to_light, to_light), 1e-8);
        let l = to_light * inverseSqrt(d2);
        // Spot lights (kind 2) fade across their cone; point lights (kind 1) shine everywhere.
        let cone = smoothstep(light.kind.z, light.kind.y, dot(-l, light.direction.xyz));
        var radiance = light.radiance.rgb / d2 * select(1.0, cone, light.kind.x > 1.5);
        if RANGED {
            // glTF's recommended range window, clamp(1 − (d/range)⁴, 0, 1); exactly 1 for the
            // frame's lights without a range (w = 0).
            let range = light.kind.w;
            let q = d2 / max(range * range, 1e-30);
            radiance *= select(1.0, clamp(1.0 - q * q, 0.0, 1.0), range > 0.0);
        }
        color += radiance * shade(n, v, l, base, metallic, roughness);
    }
    return color;
}

// Lit (or unlit) colour plus the material's emission.
fn surface_color(in: ColorOut, front_facing: bool) -> vec3<f32> {
    var color = lit_color(in, front_facing);
    if EMISSIVE {
        color += material.emissive.rgb * textureSample(emissive_texture, emissive_sampler, material_uv(in.uv)).rgb;
    }
    return color;
}

@fragment
fn fs_color(in: ColorOut, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    return vec4<f32>(surface_color(in, front_facing), 1.0);
}

struct BothOut {
    @location(0) color: vec4<f32>,
    @location(1) labels: vec2<u32>,
}

// Single-sample views draw colour and labels in one pass.
@fragment
fn fs_both(in: ColorOut, @builtin(front_facing) front_facing: bool) -> BothOut {
    var out: BothOut;
    out.color = vec4<f32>(surface_color(in, front_facing), 1.0);
    out.labels = vec2<u32>(bitcast<u32>(in.z_cam), in.id);
    return out;
}
