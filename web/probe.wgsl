// Probes of the exact-arithmetic helpers of reflection.wgsl (prepended), run
// by the self-test on inputs read from a buffer, so that no compiler can
// fold them as constants: does this compiler and driver keep `two_sum`,
// `difference_of_products` and `norm2_minus_one` exact, and does it fuse a
// plain a * b - c * d? tests/browser.rs compares the outputs with the
// exact values, in the browser and on wgpu.

@group(0) @binding(0) var<storage, read> probe_in: array<f32, 13>;
@group(0) @binding(1) var<storage, read_write> probe_out: array<f32, 4>;

@compute @workgroup_size(1)
fn probe() {
    let x = probe_in;
    probe_out[0] = two_sum(x[0], x[1]).y;
    probe_out[1] = difference_of_products(x[2], x[3], x[4], x[5]);
    probe_out[2] = norm2_minus_one(vec3<f32>(x[6], x[7], x[8]));
    probe_out[3] = x[9] * x[10] - x[11] * x[12];
}
