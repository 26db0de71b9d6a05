// The camera view: a mirrored ball standing on a floor, after
// examples/engine.rs. generated/reflection.wgsl is prepended, and the glint
// is placed by `reflection_point` with the camera as the receiver: the one
// point of the ball where the law of reflection sends the light to the eye.
// The light that the ball throws onto the floor is the crate's plane-grid
// kernel (generated/kernel_plane.wgsl, irradiance output), read here from
// its output buffer.

// Keep in sync with `cameraUniform` in main.js.
struct Camera {
    eye: vec4<f32>,
    forward: vec4<f32>,
    right: vec4<f32>,
    up: vec4<f32>,
    light: vec4<f32>,        // world position, w = intensity times the exposure of direct light
    sphere: vec4<f32>,       // centre, radius
    floor_corner: vec4<f32>, // world corner of the floor grid, w = exposure of the reflected light
    floor_u: vec4<f32>,      // edge_u, w = columns
    floor_v: vec4<f32>,      // edge_v (row 0 along corner + edge_v), w = rows
    size: vec4<f32>,         // canvas width, height
}
@group(0) @binding(0) var<uniform> cam: Camera;
@group(0) @binding(1) var<storage, read> floor_light: array<f32>;

@vertex
fn fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(xy * 2.0 - 1.0, 0.0, 1.0);
}

fn ball_hit(o: vec3<f32>, d: vec3<f32>, centre: vec3<f32>, radius: f32) -> f32 {
    let oc = o - centre;
    let b = dot(oc, d);
    let c = dot(oc, oc) - radius * radius;
    let disc = b * b - c;
    if disc < 0.0 { return -1.0; }
    let t = -b - sqrt(disc);
    return select(-1.0, t, t > 1e-4);
}

fn floor_colour(p: vec3<f32>) -> vec3<f32> {
    let eu = cam.floor_u.xyz;
    let ev = cam.floor_v.xyz;
    // The floor's edges are orthogonal (web/scene.toml).
    let a = dot(p - cam.floor_corner.xyz, eu) / dot(eu, eu);
    let b = dot(p - cam.floor_corner.xyz, ev) / dot(ev, ev);
    if a < 0.0 || a >= 1.0 || b < 0.0 || b >= 1.0 { return vec3<f32>(0.05); }
    let check = (i32(floor(a * 16.0)) + i32(floor(b * 16.0))) & 1;
    let albedo = select(vec3<f32>(0.55, 0.55, 0.6), vec3<f32>(0.35, 0.35, 0.4), check == 1);
    let normal = normalize(cross(eu, ev));
    let to_light = cam.light.xyz - p;
    let dist = length(to_light);
    let l = to_light / dist;
    var direct = cam.light.w * max(dot(l, normal), 0.0) / (dist * dist);
    if ball_hit(p, l, cam.sphere.xyz, cam.sphere.w) > 0.0 { direct = 0.0; }
    // Light reflected by the ball onto the floor, from alhazen's kernel.
    let cols = u32(cam.floor_u.w);
    let rows = u32(cam.floor_v.w);
    let col = min(u32(a * f32(cols)), cols - 1u);
    let row = min(u32((1.0 - b) * f32(rows)), rows - 1u);
    let reflected = floor_light[row * cols + col] * cam.floor_corner.w;
    return albedo * (0.04 + direct) + vec3<f32>(1.0, 0.85, 0.55) * reflected;
}

fn background(o: vec3<f32>, d: vec3<f32>) -> vec3<f32> {
    let normal = normalize(cross(cam.floor_u.xyz, cam.floor_v.xyz));
    let denom = dot(d, normal);
    if denom < 0.0 {
        let t = dot(cam.floor_corner.xyz - o, normal) / denom;
        if t > 0.0 { return floor_colour(o + t * d); }
    }
    return mix(vec3<f32>(0.6, 0.7, 0.85), vec3<f32>(0.15, 0.25, 0.5), clamp(dot(d, normal), 0.0, 1.0));
}

@fragment
fn view(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let aspect = cam.size.x / cam.size.y;
    let ndc = pos.xy / cam.size.xy * 2.0 - 1.0;
    let d = normalize(cam.forward.xyz + ndc.x * aspect * 0.5 * cam.right.xyz - ndc.y * 0.5 * cam.up.xyz);
    let o = cam.eye.xyz;
    var colour: vec3<f32>;
    let t = ball_hit(o, d, cam.sphere.xyz, cam.sphere.w);
    let t_lamp = ball_hit(o, d, cam.light.xyz, 0.08 * cam.sphere.w);
    if t_lamp > 0.0 && (t < 0.0 || t_lamp < t) {
        // The lamp, warm so that only the glint is white.
        colour = vec3<f32>(1.6, 1.1, 0.35);
    } else if t > 0.0 {
        let p = o + t * d;
        let n = (p - cam.sphere.xyz) / cam.sphere.w;
        colour = 0.9 * background(p, reflect(d, n));
        // The glint: alhazen's reflection point for the camera as receiver.
        let s_local = (o - cam.sphere.xyz) / cam.sphere.w;
        let l_local = (cam.light.xyz - cam.sphere.xyz) / cam.sphere.w;
        let r = reflection_point(s_local, vec4<f32>(l_local, 1.0));
        if r.status == STATUS_LIT {
            let c = dot(n, r.normal);
            colour += vec3<f32>(6.0) * smoothstep(0.9975, 0.9992, c);
        }
    } else {
        colour = background(o, d);
    }
    let mapped = clamp(colour / (colour + vec3<f32>(1.0)) * 1.6, vec3<f32>(0.0), vec3<f32>(1.0));
    return vec4<f32>(pow(mapped, vec3<f32>(1.0 / 2.2)), 1.0);
}
