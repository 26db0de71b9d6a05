//! The stress suite's scenes: nine families of stiff and extreme cases,
//! deterministic (the crate's one generator, seeded).

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use glam::DVec3;

use super::types::{Case, Category};
use crate::error::Result;
use crate::math::rng::SplitMix64 as Rng;
use crate::problem::{Light, LocalLight, Setup, Sphere};

/// A random orthonormal frame.
fn random_frame(rng: &mut Rng) -> Frame {
    let e1 = rng.direction();
    let (a, b) = e1.any_orthonormal_pair();
    let t = rng.range(0.0, TAU);
    Frame {
        e1,
        e2: t.cos() * a + t.sin() * b,
    }
}

/// Two orthonormal vectors: the light along `e1`, receivers in the plane
/// of `e1` and `e2`.
#[derive(Debug, Clone, Copy)]
struct Frame {
    e1: DVec3,
    e2: DVec3,
}

impl Frame {
    /// The point at distance `d` and angle `sigma` from e1.
    fn at(&self, d: f64, sigma: f64) -> DVec3 {
        d * (sigma.cos() * self.e1 + sigma.sin() * self.e2)
    }
}

fn rounded(v: DVec3) -> DVec3 {
    v.as_vec3().as_dvec3()
}

fn point_light(l: DVec3) -> LocalLight {
    LocalLight(rounded(l).extend(1.0))
}

fn directional_light(d: DVec3) -> LocalLight {
    LocalLight(rounded(d.normalize()).extend(0.0))
}

/// acos(1/d) without the cancellation of acos near 1.
fn cap_angle(d: f64) -> f64 {
    ((d - 1.0) * (d + 1.0)).sqrt().atan()
}

/// Half-angle of the cap the light sees: π/2 at infinity.
fn light_cap(dl: Option<f64>) -> f64 {
    dl.map_or(FRAC_PI_2, cap_angle)
}

/// σ across the lit range [0, extent) (both ends approached), and past it.
fn spread(rng: &mut Rng, extent: f64) -> Vec<f64> {
    const FRACTIONS: [f64; 10] = [0.0, 0.02, 0.2, 0.4, 0.6, 0.8, 0.95, 0.999, 1.001, 1.05];
    let mut sigmas: Vec<f64> = FRACTIONS.iter().map(|f| f * extent).collect();
    sigmas.push(rng.range(0.0, extent));
    sigmas.push(rng.range(0.0, extent));
    sigmas.push(rng.range(extent, PI.max(extent)));
    sigmas.into_iter().filter(|s| *s <= PI).collect()
}

/// Signed permutations of the axes, so that exact constructions are not
/// all along x.
fn permute(v: DVec3, i: usize) -> DVec3 {
    let p = match i % 6 {
        0 => v,
        1 => DVec3::new(v.z, v.x, v.y),
        2 => DVec3::new(v.y, v.z, v.x),
        3 => DVec3::new(v.y, v.x, v.z),
        4 => DVec3::new(v.x, v.z, v.y),
        _ => DVec3::new(v.z, v.y, v.x),
    };
    let signs = [
        DVec3::ONE,
        DVec3::new(-1.0, 1.0, -1.0),
        DVec3::new(1.0, -1.0, 1.0),
    ];
    p * signs[(i / 6 + i) % 3]
}

/// A scene of a light in `frame` at `dl` (None: directional) with
/// receivers at the given (distance, σ) pairs.
fn frame_scene(
    category: Category,
    frame: Frame,
    dl: Option<f64>,
    receivers: impl IntoIterator<Item = (f64, f64)>,
) -> Case {
    let light = match dl {
        Some(d) => point_light(d * frame.e1),
        None => directional_light(frame.e1),
    };
    Case {
        category,
        light,
        receivers: receivers
            .into_iter()
            .map(|(d, sigma)| rounded(frame.at(d, sigma)))
            .collect(),
        world: None,
    }
}

/// Receivers at distance `ds` spread over the lit range of a light at `dl`.
fn spread_at(rng: &mut Rng, dl: Option<f64>, ds: f64) -> Vec<(f64, f64)> {
    let extent = light_cap(dl) + cap_angle(ds);
    spread(rng, extent).into_iter().map(|s| (ds, s)).collect()
}

fn far_light(rng: &mut Rng) -> Vec<Case> {
    [
        1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e12, 1e20, 1e30, 1e36,
    ]
    .into_iter()
    .map(|dl| {
        let frame = random_frame(rng);
        let mut receivers = Vec::new();
        for _ in 0..2 {
            let ds = rng.log_range(1.001, 1e4);
            receivers.extend(spread_at(rng, Some(dl), ds));
        }
        frame_scene(Category::FarLight, frame, Some(dl), receivers)
    })
    .collect()
}

fn light_near_surface(rng: &mut Rng) -> Vec<Case> {
    [1e-2, 1e-3, 1e-4, 1e-5, 2f64.powi(-16), 2f64.powi(-20)]
        .into_iter()
        .map(|h| {
            let frame = random_frame(rng);
            let dl = Some(1.0 + h);
            let mut receivers = Vec::new();
            for _ in 0..4 {
                let ds = rng.log_range(1.001, 1e3);
                receivers.extend(spread_at(rng, dl, ds));
            }
            frame_scene(Category::LightNearSurface, frame, dl, receivers)
        })
        .collect()
}

fn receiver_near_surface(rng: &mut Rng) -> Vec<Case> {
    (8..=22)
        .map(|k| {
            let h = 2f64.powi(-k);
            let frame = random_frame(rng);
            let dl = (k % 5 != 0).then(|| rng.log_range(1.01, 100.0));
            let mut receivers = spread_at(rng, dl, 1.0 + h);
            // The other side of the surface.
            for _ in 0..3 {
                let sigma = rng.range(0.0, PI);
                receivers.push((1.0 - h, sigma));
            }
            frame_scene(Category::ReceiverNearSurface, frame, dl, receivers)
        })
        .collect()
}

fn near_axis(rng: &mut Rng) -> Vec<Case> {
    // (light distance, receiver distance); None: directional.
    let combos: [(Option<f64>, f64); 8] = [
        (Some(3.0), 1.5),
        (Some(3.0), 40.0),
        (Some(1.01), 2.0),
        (Some(100.0), 1.001),
        (Some(1e6), 5.0),
        (Some(2.0), 1e5),
        (None, 1.5),
        (None, 1e3),
    ];
    let angles = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-15, 1e-30];
    combos
        .into_iter()
        .enumerate()
        .map(|(i, (dl, ds))| {
            let mut receivers = Vec::new();
            // Lights off the axes (odd i): L in the xy plane, S a
            // power-of-two multiple of it plus an offset along z, so that
            // the angle survives rounding. On an axis (even i): L along x, S
            // offset in a random direction of the yz plane.
            let l = if i % 2 == 1 {
                let a = rng.range(0.0, TAU);
                rounded(DVec3::new(a.cos(), a.sin(), 0.0) * dl.unwrap_or(1.0))
            } else {
                rounded(DVec3::X * dl.unwrap_or(1.0))
            };
            let k = 2f64.powf((ds / l.length()).log2().ceil());
            let base = k * l;
            for side in [1.0, -1.0] {
                receivers.push(side * base);
                for &eps in &angles {
                    let offsets: &[f64] = if side > 0.0 { &[1.0, -1.0] } else { &[1.0] };
                    for &o in offsets {
                        let s = if i % 2 == 1 {
                            side * base + DVec3::Z * (o * eps * base.length())
                        } else {
                            let b = rng.range(0.0, TAU);
                            let r = base.length();
                            DVec3::new(
                                side * r * eps.cos(),
                                o * r * eps.sin() * b.cos(),
                                o * r * eps.sin() * b.sin(),
                            )
                        };
                        receivers.push(s);
                    }
                }
            }
            let light = match dl {
                Some(_) => LocalLight(permute(l, i).extend(1.0)),
                None => LocalLight(permute(l, i).extend(0.0)),
            };
            Case {
                category: Category::NearAxis,
                light,
                receivers: receivers
                    .into_iter()
                    .map(|s| rounded(permute(s, i)))
                    .collect(),
                world: None,
            }
        })
        .collect()
}

fn near_terminator(rng: &mut Rng) -> Vec<Case> {
    let deltas = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7];
    (0..24)
        .map(|i| {
            let frame = random_frame(rng);
            let dl = (i % 6 != 5).then(|| rng.log_range(1.001, 1e4));
            let ds = rng.log_range(1.001, 1e4);
            let edge = light_cap(dl) + cap_angle(ds);
            let receivers: Vec<(f64, f64)> = deltas
                .iter()
                .flat_map(|&d| [edge - d, edge + d])
                .filter(|s| *s <= PI)
                .map(|s| (ds, s))
                .collect();
            frame_scene(Category::NearTerminator, frame, dl, receivers)
        })
        .collect()
}

fn far_receiver(rng: &mut Rng) -> Vec<Case> {
    let mut scenes = Vec::new();
    for ds in [1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e12, 1e20, 1e30] {
        for j in 0..3 {
            let frame = random_frame(rng);
            let dl = (j != 2).then(|| rng.log_range(1.01, 1e4));
            let receivers = spread_at(rng, dl, ds);
            scenes.push(frame_scene(Category::FarReceiver, frame, dl, receivers));
        }
    }
    scenes
}

fn world_spheres(rng: &mut Rng) -> Result<Vec<Case>> {
    let centres = [
        DVec3::new(1.0e6, -2.5e5, 3.3e4),
        DVec3::new(-7.1e3, 4.2e2, 9.9e3),
    ];
    let mut scenes = Vec::new();
    for centre in centres {
        for e in -3..=3 {
            let sphere = Sphere::new(centre, 10f64.powi(e))?;
            let frame = random_frame(rng);
            let dl = rng.log_range(1.05, 1e3);
            let world_light = sphere.to_world(dl * frame.e1);
            let light = Setup::new(sphere, Light::Point(world_light))?
                .local_light()?
                .rounded_to_f32();
            let mut receivers = Vec::new();
            for _ in 0..2 {
                let ds = rng.log_range(1.01, 1e4);
                for (d, sigma) in spread_at(rng, Some(dl), ds) {
                    let world = sphere.to_world(frame.at(d, sigma));
                    receivers.push(rounded(sphere.to_local(world)));
                }
            }
            scenes.push(Case {
                category: Category::WorldSpheres,
                light,
                receivers,
                world: Some(sphere),
            });
        }
    }
    Ok(scenes)
}

fn directional(rng: &mut Rng) -> Vec<Case> {
    (0..10)
        .map(|_| {
            let frame = random_frame(rng);
            let ds = rng.log_range(1.001, 1e6);
            let mut receivers = spread_at(rng, None, ds);
            let hugging = 1.0 + 2f64.powi(-(rng.range(8.0, 21.0) as i32));
            receivers.extend(spread_at(rng, None, hugging));
            frame_scene(Category::Directional, frame, None, receivers)
        })
        .collect()
}

fn random(rng: &mut Rng) -> Vec<Case> {
    (0..24)
        .map(|i| {
            let light = if i % 4 == 3 {
                directional_light(rng.direction())
            } else {
                point_light(rng.direction() * rng.log_range(1.0 + 2f64.powi(-14), 1e4))
            };
            let receivers = (0..10)
                .map(|_| rounded(rng.direction() * rng.log_range(1.0 + 2f64.powi(-20), 1e4)))
                .collect();
            Case {
                category: Category::Random,
                light,
                receivers,
                world: None,
            }
        })
        .collect()
}

/// The stress suite: every category of [`Category::ALL`], deterministic.
pub fn suite() -> Result<Vec<Case>> {
    let mut rng = Rng(0x5eed_a1ba_2e4e);
    let mut scenes = far_light(&mut rng);
    scenes.extend(light_near_surface(&mut rng));
    scenes.extend(receiver_near_surface(&mut rng));
    scenes.extend(near_axis(&mut rng));
    scenes.extend(near_terminator(&mut rng));
    scenes.extend(far_receiver(&mut rng));
    scenes.extend(world_spheres(&mut rng)?);
    scenes.extend(directional(&mut rng));
    scenes.extend(random(&mut rng));
    Ok(scenes)
}
