// The 3D view of quadsim: lit triangles (the quadrotor, its shadow, arrow heads) and unlit lines (grid,
// reference, flown and predicted paths, body axes, the disturbance arrow), in world coordinates (z up).
// Colours arrive linear and are encoded to sRGB here: egui shows the (Rgba8Unorm) target as gamma-encoded,
// and an sRGB view of it is not available on every backend.

struct Uniforms {
    view_proj: mat4x4<f32>,
    // xyz: direction towards the light (normalised); w: ambient light level.
    light: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexIn {
    @location(0) position: vec3<f32>,
    // Zero for lines, which are drawn unlit.
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = u.view_proj * vec4<f32>(v.position, 1.0);
    out.normal = v.normal;
    out.color = v.color;
    return out;
}

fn encode_srgb(c: vec3<f32>) -> vec3<f32> {
    let low = c * 12.92;
    let high = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(high, low, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    let n_len = length(v.normal);
    var rgb = v.color.rgb;
    if (n_len > 0.5) {
        // Two-sided Lambert plus ambient, so thin parts read from below too.
        let diffuse = abs(dot(v.normal / n_len, u.light.xyz));
        rgb = rgb * (u.light.w + (1.0 - u.light.w) * diffuse);
    }
    return vec4<f32>(encode_srgb(clamp(rgb, vec3<f32>(0.0), vec3<f32>(1.0))), v.color.a);
}
