//! Packed outputs: the 4-byte normals of
//! [`Variant::with_packed_normals`](crate::Variant::with_packed_normals).
//!
//! A unit normal is mapped to the octahedron |x| + |y| + |z| = 1, whose
//! lower half is folded over the upper one onto the square [-1, 1]², and
//! each of the two coordinates is stored as a 16-bit snorm (`pack2x16snorm`:
//! x in the low half). The quantisation step is 2/32767 in the square; the
//! angle lost is measured against the unpacked kernel in
//! `tests/textures.rs` (its bound is stated in the [`crate::gpu`] docs).

/// Decodes one packed normal ([`crate::Variant::with_packed_normals`]) into
/// a unit vector. Only lit receivers' normals are meaningful (the others
/// are stored as 0, which decodes to +z).
///
/// ```
/// use alhazen::gpu::{pack_normal, unpack_normal};
/// let n = unpack_normal(pack_normal([0.0, 0.6, -0.8]));
/// assert!((n[0] - 0.0).abs() < 1e-4 && (n[1] - 0.6).abs() < 1e-4 && (n[2] + 0.8).abs() < 1e-4);
/// assert_eq!(unpack_normal(0), [0.0, 0.0, 1.0]);
/// ```
pub fn unpack_normal(packed: u32) -> [f32; 3] {
    let snorm = |bits: u32| ((bits & 0xffff) as u16 as i16 as f32 / 32767.0).max(-1.0);
    let (x, y) = (snorm(packed), snorm(packed >> 16));
    let z = 1.0 - x.abs() - y.abs();
    let t = (-z).max(0.0);
    let x = if x >= 0.0 { x - t } else { x + t };
    let y = if y >= 0.0 { y - t } else { y + t };
    let len = (x * x + y * y + z * z).sqrt();
    [x / len, y / len, z / len]
}

/// A packed normal as the unpacked outputs give normals: decoded where the
/// receiver is lit, NaN where it is not (the packing stores no NaN).
pub(crate) fn decode_normal(packed: u32, lit: bool) -> glam::DVec3 {
    match lit {
        true => glam::Vec3::from(unpack_normal(packed)).as_dvec3(),
        false => glam::DVec3::NAN,
    }
}

/// Packs a normal as `pack_normal` in `shaders/kernel.wgsl` does by the
/// WGSL spec's `pack2x16snorm` (⌊0.5 + 32767·v⌋): the CPU twin of the
/// encoder, for tests and for data an engine packs itself. A GPU's own
/// rounding of exact halves may differ from the spec's by one step.
pub fn pack_normal(n: [f32; 3]) -> u32 {
    let l1 = n[0].abs() + n[1].abs() + n[2].abs();
    let (px, py) = (n[0] / l1, n[1] / l1);
    let sign = |v: f32| if v >= 0.0 { 1.0 } else { -1.0 };
    let (fx, fy) = if n[2] < 0.0 {
        ((1.0 - py.abs()) * sign(px), (1.0 - px.abs()) * sign(py))
    } else {
        (px, py)
    };
    // WGSL's pack2x16snorm: ⌊0.5 + 32767 · clamp(v, −1, 1)⌋ (not Rust's
    // round, which takes negative halves away from zero).
    let snorm = |v: f32| ((0.5 + 32767.0 * v.clamp(-1.0, 1.0)).floor() as i16 as u16) as u32;
    snorm(fx) | (snorm(fy) << 16)
}
