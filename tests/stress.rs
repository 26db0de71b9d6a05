//! The stress suite: the GPU kernel and the f64 reference against the
//! double-double truth, each point within its conditioning-relative
//! tolerance; that the suite covers both sides of every boundary; that the
//! measure can fail; and κ on a case known in closed form.

mod common;

use std::f64::consts::PI;
use std::process::Command;

use alhazen::Normals;
use alhazen::eval::stress::{self, Candidate, Case, Category, F32_ROUNDING_UNIT};
use alhazen::math::compare::angle_between;
use alhazen::{Backend, math::truth};
use alhazen::{Light, LocalLight, Setup, Sphere, Status};
use glam::{DQuat, DVec3, DVec4};

use common::Rng;

/// Width of the band either side of the terminator in which every category
/// built over the lit range must have points on both sides (radians).
const TERMINATOR_NEIGHBOURHOOD_RAD: f64 = 2e-2;

/// Relative width of the truth's certified τ bracket at every lit point.
const MAX_TRUTH_BRACKET: f64 = 1e-28;

/// Points of each category the suite must have at least.
const MIN_POINTS_PER_CATEGORY: usize = 100;

fn in_category(scenes: &[Case], category: Category) -> Vec<(DVec3, LocalLight)> {
    scenes
        .iter()
        .filter(|s| s.category == category)
        .flat_map(|s| s.receivers.iter().map(|&r| (r, s.light)))
        .collect()
}

fn status(s: DVec3, light: &LocalLight) -> Status {
    truth::status(s, light).unwrap()
}

#[test]
fn suite_meets_its_tolerances_on_the_gpu_and_the_reference() {
    let mut gpu = common::gpu("suite_meets_its_tolerances_on_the_gpu_and_the_reference");
    let report = stress::run(gpu.as_deref_mut()).unwrap();
    println!("{}", report.table());
    let failures = report.failures();
    let listed: Vec<String> = failures.iter().take(20).map(|p| p.describe()).collect();
    assert!(
        failures.is_empty(),
        "{} failing points, first:\n{}",
        failures.len(),
        listed.join("\n")
    );
    assert!(report.passed());
    // The truth certified every root it was measured against.
    for p in report.points.iter().filter(|p| p.status == Status::Lit) {
        assert!(p.truth_bracket <= MAX_TRUTH_BRACKET, "{}", p.describe());
    }
    let candidates: &[Candidate] = if gpu.is_some() {
        &[Candidate::Gpu, Candidate::Reference]
    } else {
        &[Candidate::Reference]
    };
    for &candidate in candidates {
        for category in Category::ALL {
            let row = report
                .rows
                .iter()
                .find(|r| r.category == Some(category) && r.candidate == candidate)
                .unwrap_or_else(|| panic!("no row for {category:?} {candidate:?}"));
            assert!(row.lit > 0 && row.max_error.is_finite(), "{row:?}");
        }
    }
}

#[test]
fn suite_covers_both_sides_of_every_boundary() {
    let scenes = stress::suite().unwrap();
    for category in Category::ALL {
        let points = in_category(&scenes, category);
        assert!(points.len() >= MIN_POINTS_PER_CATEGORY, "{category:?}");
        let lit = points.iter().filter(|(s, l)| status(*s, l) == Status::Lit);
        let lit = lit.count();
        assert!(lit * 5 >= points.len(), "{category:?}: {lit} lit");
        assert!(lit < points.len(), "{category:?}: all lit");
        if matches!(category, Category::NearAxis | Category::Random) {
            continue;
        }
        // Both sides of the terminator, close to it.
        let near = |want: Status| {
            points
                .iter()
                .filter(|(s, l)| {
                    let m = stress::terminator_margin(*s, l);
                    m.abs() <= TERMINATOR_NEIGHBOURHOOD_RAD && status(*s, l) == want
                })
                .count()
        };
        assert!(near(Status::Lit) >= 3, "{category:?}: lit side");
        assert!(near(Status::Shadowed) >= 3, "{category:?}: shadowed side");
    }
}

#[test]
fn terminator_category_has_both_sides_at_every_distance() {
    let scenes = stress::suite().unwrap();
    let points = in_category(&scenes, Category::NearTerminator);
    for delta in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
        for (want, side) in [(Status::Lit, -1.0), (Status::Shadowed, 1.0)] {
            let n = points
                .iter()
                .filter(|(s, l)| {
                    let m = side * stress::terminator_margin(*s, l);
                    (0.5 * delta..=2.0 * delta).contains(&m) && status(*s, l) == want
                })
                .count();
            assert!(n >= 5, "delta {delta:e} {want:?}: {n} points");
        }
    }
}

#[test]
fn surface_categories_reach_their_extremes_on_both_sides() {
    let scenes = stress::suite().unwrap();
    let receivers = in_category(&scenes, Category::ReceiverNearSurface);
    for k in 8..=21 {
        let h = 2f64.powi(-k);
        let band = 0.5 * h..=2.0 * h;
        let lit = receivers
            .iter()
            .filter(|(s, l)| band.contains(&(s.length() - 1.0)) && status(*s, l) == Status::Lit);
        assert!(lit.count() >= 3, "|S| = 1 + 2^-{k}: lit side");
        let inside = receivers
            .iter()
            .filter(|(s, l)| band.contains(&(1.0 - s.length())) && status(*s, l) == Status::Inside);
        assert!(inside.count() >= 1, "|S| = 1 - 2^-{k}: inside");
    }
    let heights: Vec<f64> = in_category(&scenes, Category::LightNearSurface)
        .iter()
        .map(|(_, l)| l.xyz().length() - 1.0)
        .collect();
    assert!(heights.iter().any(|&h| h >= 0.99e-2));
    assert!(heights.iter().any(|&h| h <= 1.01 * 2f64.powi(-16)));
}

#[test]
fn distance_categories_reach_their_extremes() {
    let scenes = stress::suite().unwrap();
    let lights: Vec<f64> = in_category(&scenes, Category::FarLight)
        .iter()
        .map(|(_, l)| l.xyz().length())
        .collect();
    for decade in 2..=9 {
        let d = 10f64.powi(decade);
        assert!(
            lights.iter().any(|&l| (l / d - 1.0).abs() < 1e-3),
            "|L| = {d:e}"
        );
    }
    // Beyond: |L|² no longer fits in f32.
    assert!(lights.iter().any(|&l| l * l > f32::MAX as f64));
    let receivers: Vec<f64> = in_category(&scenes, Category::FarReceiver)
        .iter()
        .map(|(s, _)| s.length())
        .collect();
    assert!(receivers.iter().any(|&d| d <= 1.01e3));
    assert!(receivers.iter().any(|&d| d >= 0.99e8));
    let worlds: Vec<Sphere> = scenes.iter().filter_map(|s| s.world).collect();
    assert!(worlds.iter().any(|w| w.radius <= 1e-3));
    assert!(worlds.iter().any(|w| w.radius >= 1e3));
    assert!(worlds.iter().all(|w| w.centre.length() >= 1e4));
    assert!(
        scenes
            .iter()
            .filter(|s| s.category == Category::Directional)
            .all(|s| s.light.is_directional())
    );
}

#[test]
fn axis_category_has_exact_axes_and_both_sides_of_them() {
    let scenes = stress::suite().unwrap();
    let points = in_category(&scenes, Category::NearAxis);
    let on_axis = |front: bool| {
        points
            .iter()
            .any(|(s, l)| s.cross(l.xyz()) == DVec3::ZERO && (s.dot(l.xyz()) > 0.0) == front)
    };
    assert!(on_axis(true), "sigma = 0 exactly");
    assert!(on_axis(false), "sigma = pi exactly");
    for eps in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9] {
        let band = 0.5 * eps..=2.0 * eps;
        // Offsets from the axis of lit points at about eps from it.
        let offsets: Vec<DVec3> = points
            .iter()
            .filter(|(s, l)| {
                band.contains(&angle_between(*s, l.xyz())) && status(*s, l) == Status::Lit
            })
            .map(|(s, l)| {
                let u = l.xyz().normalize();
                (*s - s.dot(u) * u).normalize()
            })
            .collect();
        let opposite = offsets
            .iter()
            .any(|a| offsets.iter().any(|b| a.dot(*b) < -0.5));
        assert!(opposite, "eps {eps:e}: both sides of the axis");
        let behind = points.iter().any(|(s, l)| {
            band.contains(&(PI - angle_between(*s, l.xyz()))) && status(*s, l) == Status::Shadowed
        });
        assert!(behind, "eps {eps:e}: behind the sphere");
    }
}

/// `n` turned by `angle` about an axis perpendicular to it.
fn turned(n: DVec3, angle: f64) -> DVec3 {
    let axis = n.any_orthogonal_vector().normalize();
    DQuat::from_axis_angle(axis, angle) * n
}

#[test]
fn judge_rejects_answers_outside_the_tolerance() {
    let scenes = stress::suite().unwrap();
    let mut checked = [0usize; 2];
    let mut band_seen = false;
    for category in Category::ALL {
        for (s, light) in in_category(&scenes, category).into_iter().step_by(7) {
            let c = stress::condition(s, &light).unwrap();
            band_seen |= c.in_status_band;
            if c.truth.status != Status::Lit {
                continue;
            }
            for (i, candidate) in [Candidate::Gpu, Candidate::Reference]
                .into_iter()
                .enumerate()
            {
                let tol = candidate.tolerance(c.kappa);
                if tol > 0.1 {
                    // Turning N by more than this is not a small error.
                    continue;
                }
                let within = stress::judge(
                    candidate,
                    &c,
                    Status::Lit,
                    turned(c.truth.normal, 0.5 * tol),
                );
                let outside = stress::judge(
                    candidate,
                    &c,
                    Status::Lit,
                    turned(c.truth.normal, 1.5 * tol),
                );
                assert!(within.ok, "{category:?} {candidate:?} {within:?}");
                assert!(!outside.ok, "{category:?} {candidate:?} {outside:?}");
                let nan = stress::judge(candidate, &c, Status::Lit, DVec3::NAN);
                assert!(!nan.ok);
                let wrong = stress::judge(candidate, &c, Status::Shadowed, DVec3::NAN);
                assert_eq!(wrong.ok, c.in_status_band);
                checked[i] += 1;
            }
        }
    }
    assert!(band_seen, "no point of the sample is in the boundary band");
    assert!(checked.iter().all(|&n| n > 100), "{checked:?}");
}

#[test]
fn conditioning_of_a_light_and_receiver_at_infinity_is_half_a_rounding_unit() {
    // Both at 1e30: N bisects û and ŝ. Turning either by ε within their
    // plane turns N by ε/2, out of it by ε / (2 cos(σ/2)); moving them
    // radially does nothing.
    let mut rng = Rng(31);
    for directional in [false, true] {
        for _ in 0..20 {
            let u = rng.direction();
            let e = rng.direction();
            if angle_between(u, e) > 2.5 {
                continue;
            }
            let light = if directional {
                LocalLight(DVec4::from((u, 0.0)))
            } else {
                LocalLight(DVec4::from((1e30 * u, 1.0)))
            };
            let c = stress::condition(1e30 * e, &light).unwrap();
            let half_sigma = 0.5 * angle_between(u, e);
            let expected = 0.5 * F32_ROUNDING_UNIT / half_sigma.cos();
            assert!(
                (c.kappa / expected - 1.0).abs() < 1e-3,
                "kappa {:e}, expected {expected:e}",
                c.kappa
            );
            assert!(!c.in_status_band);
        }
    }
}

#[test]
fn directional_solve_in_world_coordinates_matches_the_truth() {
    // `alhazen solve --directional` is this library call: a sphere off the
    // origin, a directional light, world receivers.
    let sphere = Sphere::new(DVec3::new(1.0e3, -2.0e3, 5.0e2), 7.0).unwrap();
    let direction = DVec3::new(0.3, -0.5, 0.81);
    let setup = Setup::new(sphere, Light::Directional(direction)).unwrap();
    let light = setup.local_light().unwrap();
    let mut rng = Rng(41);
    let world: Vec<DVec3> = (0..400)
        .map(|_| sphere.to_world(rng.direction() * rng.range(1.01, 50.0)))
        .collect();
    let mut gpu = common::gpu("directional_solve_in_world_coordinates_matches_the_truth");
    let backends: &[Backend] = if gpu.is_some() {
        &[Backend::Cpu, Backend::Gpu]
    } else {
        &[Backend::Cpu]
    };
    for &backend in backends {
        let solved = alhazen::solve(&setup, &world, backend, gpu.as_deref_mut()).unwrap();
        let (candidate, light) = match backend {
            Backend::Gpu => (Candidate::Gpu, light.rounded_to_f32()),
            _ => (Candidate::Reference, light),
        };
        let mut lit = 0;
        for (i, &p) in world.iter().enumerate() {
            let local = sphere.to_local(p);
            // The exact inputs of each backend: f32-rounded for the GPU.
            let local = if candidate == Candidate::Gpu {
                local.as_vec3().as_dvec3()
            } else {
                local
            };
            let c = stress::condition(local, &light).unwrap();
            let n = match &solved.normals {
                Normals::F32(v) => DVec3::from_array(v[i].map(f64::from)),
                Normals::F64(v) => DVec3::from_array(v[i]),
            };
            let status = Status::from_code(solved.status[i] as u32).unwrap();
            let outcome = stress::judge(candidate, &c, status, n);
            assert!(outcome.ok, "{backend:?} receiver {i}: {outcome:?}");
            lit += usize::from(status == Status::Lit);
        }
        assert!(lit > 100, "{backend:?}: only {lit} lit");
    }
}

#[test]
fn cli_prints_the_table_writes_the_chart_and_passes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = Command::new(env!("CARGO_BIN_EXE_alhazen"))
        .args(["stress", "--backend", "cpu", "--out"])
        .arg(dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for category in Category::ALL {
        assert!(stdout.contains(category.name()), "{stdout}");
    }
    assert!(stdout.contains("cpu f64"));
    let png = std::fs::read(dir.join(stress::CHART_FILE)).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join(stress::JSON_FILE)).unwrap()).unwrap();
    assert_eq!(json["passed"], true);
}

/// The report's worst error/tolerance column on the stress suite: the
/// default kernel stays within its tolerance, one Newton step does not, and
/// the grid rows, which have no conditioning, leave the column empty.
#[test]
fn report_error_rows_judge_the_stress_suite_by_its_tolerances() {
    let Some(mut gpu) = common::gpu("report_error_rows_judge_the_stress_suite_by_its_tolerances")
    else {
        return;
    };
    // Every tenth scene of the suite keeps the test short in a debug build.
    let stress: Vec<_> = stress::suite()
        .unwrap()
        .into_iter()
        .step_by(10)
        .map(|s| (s.receivers.iter().map(|p| p.as_vec3()).collect(), s.light))
        .collect();
    let options = alhazen::eval::report::ReportOptions {
        sizes: vec![8],
        error_size: 16,
        job_side: 8,
        ..alhazen::eval::report::ReportOptions::quick()
    };
    let report = alhazen::eval::report::run_report(
        &mut gpu,
        &options,
        &stress,
        |_| {},
        &alhazen::NoProgress,
    )
    .unwrap();
    let ratio = |name: &str| {
        report
            .errors
            .iter()
            .find(|e| e.name == name && e.workload == "stress suite")
            .and_then(|e| e.worst_over_tolerance)
            .unwrap_or_else(|| panic!("no stress-suite ratio for {name}"))
    };
    // A job row per backend and precision the adapter has, each against its kernel.
    assert!(report.jobs.len() >= 2, "{:?}", report.jobs);
    for job in &report.jobs {
        assert_eq!(job.count, 64, "{}", job.name);
        assert!(job.wall_over_kernel.is_some_and(|r| r > 0.0), "{job:?}");
    }
    let robust = ratio("gpu robust (default)");
    assert!(robust > 0.0 && robust < 1.0, "gpu robust: {robust}");
    let one_step = ratio("gpu newton-1");
    assert!(
        one_step > 1.0,
        "newton-1 should fail its tolerance: {one_step}"
    );
    assert!(
        report
            .errors
            .iter()
            .filter(|e| e.workload != "stress suite")
            .all(|e| e.worst_over_tolerance.is_none())
    );
}
