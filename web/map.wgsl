// The highlight map: the environment grid's irradiance (the crate's kernel,
// generated/kernel_env.wgsl) painted as `alhazen render` paints it: inferno
// on a log scale, light grey where no reflected light arrives, and a cross
// at the light's direction. Both the palette and the grey come from
// generated/page.js.

// Keep in sync with `mapUniform` in main.js.
struct MapView {
    scale: vec4<f32>,   // log10 of the colour bar's ends (lo, hi), grid columns, rows
    size: vec4<f32>,    // canvas width, height; the light's cross at (z, w), in pixels
    no_light: vec4<f32>,
}
@group(0) @binding(0) var<uniform> view: MapView;
@group(0) @binding(1) var<storage, read> irradiance: array<f32>;
@group(0) @binding(2) var<storage, read> palette: array<vec4<f32>>;

@vertex
fn fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(xy * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn view_map(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    // The cross: black with a white centre line, like the render's.
    let dx = abs(pos.x - view.size.z);
    let dy = abs(pos.y - view.size.w);
    if (dx < 0.5 && dy < 6.5) || (dy < 0.5 && dx < 6.5) { return vec4<f32>(1.0); }
    if (dx < 1.5 && dy < 7.5) || (dy < 1.5 && dx < 7.5) { return vec4<f32>(0.0, 0.0, 0.0, 1.0); }
    let cols = u32(view.scale.z);
    let rows = u32(view.scale.w);
    let col = min(u32(pos.x / view.size.x * f32(cols)), cols - 1u);
    let row = min(u32(pos.y / view.size.y * f32(rows)), rows - 1u);
    let e = irradiance[row * cols + col];
    if !(e > 0.0) { return vec4<f32>(view.no_light.rgb, 1.0); }
    let t = clamp((log2(e) * 0.30102999566 - view.scale.x) / (view.scale.y - view.scale.x), 0.0, 1.0);
    return vec4<f32>(palette[u32(round(t * 255.0))].rgb, 1.0);
}
