//! The fast CPU backend: [`reference::reflection_points`] solves receivers
//! in lanes ([`alhazen::math::lanes`]), branch-free, and each of its results
//! must be bit for bit the scalar twin's ([`reference::reflection_point`]):
//! same normal bits, same status, on every kind of receiver (lit,
//! shadowed, inside, σ ≈ π, on the surface, at the centre), in groups that
//! mix them and in a short last group.

mod common;

use alhazen::eval::stress::suite;
use alhazen::math::reference::{self, LANES, Reflection};
use alhazen::{LocalLight, Status};
use glam::{DVec3, DVec4};

use common::Rng;

/// The bits of a result, so that NaN normals compare equal to NaN.
fn bits(r: &Reflection) -> ([u64; 3], Status) {
    let n = r.normal;
    ([n.x.to_bits(), n.y.to_bits(), n.z.to_bits()], r.status)
}

fn assert_batch_is_scalar(receivers: &[DVec3], light: &LocalLight) {
    let batch = reference::reflection_points(receivers, light);
    let serial = reference::reflection_points_serial(receivers, light);
    assert_eq!(batch.len(), receivers.len());
    assert_eq!(serial.len(), receivers.len());
    for (i, s) in receivers.iter().enumerate() {
        let one = reference::reflection_point(*s, light);
        assert_eq!(
            bits(&batch[i]),
            bits(&one),
            "rayon batch, receiver {i} at {s:?}, light {light:?}"
        );
        assert_eq!(
            bits(&serial[i]),
            bits(&one),
            "serial batch, receiver {i} at {s:?}"
        );
    }
}

/// Random scenes whose receivers mix every status and distance, with σ ≈ π
/// receivers, a receiver at the centre and one on the surface; lengths
/// that are not multiples of [`LANES`].
fn mixed_scenes() -> Vec<(LocalLight, Vec<DVec3>)> {
    let mut rng = Rng(0x1a4e5);
    (0..60)
        .map(|i| {
            let l = rng.direction() * rng.log_range(1.0 + 1e-9, 1e8);
            let light = LocalLight(DVec4::from((l, if i % 3 == 0 { 0.0 } else { 1.0 })));
            let mut receivers: Vec<DVec3> = (0..(5 * LANES + i % LANES))
                .map(|_| rng.direction() * rng.log_range(0.5, 1e9))
                .collect();
            let u = l.normalize();
            for k in 3..=12 {
                let off = u.any_orthonormal_vector() * 10f64.powi(-k);
                receivers.push((off - u) * rng.log_range(1.5, 1e6));
            }
            receivers.push(DVec3::ZERO);
            receivers.push(rng.direction());
            (light, receivers)
        })
        .collect()
}

#[test]
fn mixed_scenes_cover_every_status() {
    let mut seen = [false; 3];
    for (light, receivers) in mixed_scenes() {
        for r in reference::reflection_points(&receivers, &light) {
            seen[r.status.code() as usize] = true;
        }
    }
    assert_eq!(seen, [true; 3]);
}

#[test]
fn lanes_are_bit_for_bit_the_scalar_twin_on_mixed_scenes() {
    for (light, receivers) in mixed_scenes() {
        assert_batch_is_scalar(&receivers, &light);
    }
}

#[test]
fn lanes_are_bit_for_bit_the_scalar_twin_on_the_stress_suite() {
    for scene in suite().expect("stress suite") {
        assert_batch_is_scalar(&scene.receivers, &scene.light);
    }
}

#[test]
fn every_short_last_group_is_solved_alone() {
    // Each length from 0 to two groups: the spare lanes of the last group
    // must not leak into the results or the length.
    let light = LocalLight(DVec4::new(0.3, 0.2, 4.0, 1.0));
    let mut rng = Rng(9);
    let all: Vec<DVec3> = (0..2 * LANES)
        .map(|_| rng.direction() * rng.range(0.5, 6.0))
        .collect();
    for n in 0..=all.len() {
        assert_batch_is_scalar(&all[..n], &light);
    }
}
