// The page's light, prepared once per frame on the GPU by the crate's own
// `prepare_light` (generated/reflection.wgsl is prepended), into the four
// light fields of the kernels' `struct Params`: the page copies each vec4
// to the offset that generated/page.js gives for its field.
//
// (The self-test does not use this: its light is prepared on the host in
// f64, as the crate's GPU solver does, so that it compares with the CPU
// reference at exactly the same inputs.)

struct PreparedFields {
    light: vec4<f32>,
    light_dir: vec4<f32>,
    light_u: vec4<f32>,
    light_terms: vec4<f32>,
}

// Sphere-local homogeneous light (w = 1: a point light).
@group(0) @binding(0) var<uniform> light: vec4<f32>;
@group(0) @binding(1) var<storage, read_write> prepared: PreparedFields;

@compute @workgroup_size(1)
fn prepare() {
    let p = prepare_light(light);
    let t = p.terms;
    prepared = PreparedFields(
        light,
        vec4<f32>(p.dir, 0.0),
        vec4<f32>(p.u, 0.0),
        vec4<f32>(t.inv, t.one_minus_inv, t.tan_half_cap, t.one_minus_tan_half_cap),
    );
}
