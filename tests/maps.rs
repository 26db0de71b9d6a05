//! Highlight maps: scene files, grids and their f32 twin, the irradiance
//! against an independent Monte-Carlo ray tracer, every map decoding, band
//! streaming, and golden mask and normal maps.

mod common;

use std::path::{Path, PathBuf};

use alhazen::GpuSolver;
use alhazen::gpu::Job;
use alhazen::gpu::pack_receivers;
use alhazen::grid::Grid;
use alhazen::math::optics::optics;
use alhazen::math::reference;
use alhazen::render::Layout;
use alhazen::render::{RenderOptions, render};
use alhazen::scene::{ReceiverSpec, Scene};
use alhazen::{Backend, Error, ErrorCategory, LocalPoint};
use alhazen::{KernelParams, LightKind, Output, Precision, ReceiverKind, Solver, Variant};
use alhazen::{Light, Setup, Sphere, Status};
use glam::DVec3;

use common::{Rng, gpu, temp_dir};

fn parse(text: &str) -> alhazen::Result<Scene> {
    Scene::from_toml(text, "test.toml", Path::new("."))
}

// ---------------------------------------------------------------------------
// Scene files

const GOOD: &str = r#"
name = "test"
outputs = ["normal", "mask", "irradiance", "error"]

[sphere]
centre = [1.0, 2.0, 3.0]
radius = 2.0

[[lights]]
position = [9.0, 2.0, 3.0]
intensity = 10.0

[[lights]]
direction = [0.0, 0.0, 1.0]

[[receivers]]
kind = "plane"
name = "wall"
corner = [-3.0, -4.0, -2.0]
edge_u = [0.0, 10.0, 0.0]
edge_v = [0.0, 0.0, 10.0]
resolution = [64, 32]

[[receivers]]
kind = "environment"
centre = [1.0, 2.0, 3.0]
radius = 10.0
resolution = [64, 32]
"#;

#[test]
fn a_good_scene_parses_with_defaults_filled_in() {
    let scene = parse(GOOD).unwrap();
    assert_eq!(scene.display_name(), "test");
    assert_eq!(
        scene.sphere,
        Sphere::new(DVec3::new(1.0, 2.0, 3.0), 2.0).unwrap()
    );
    assert_eq!(scene.lights.len(), 2);
    assert_eq!(scene.lights[1].intensity, 1.0, "default intensity");
    assert_eq!(scene.backend, Backend::Gpu);
    assert_eq!(scene.solver, Solver::Robust);
    assert_eq!(scene.receivers[0].name(), "wall");
    assert_eq!(scene.receivers[1].name(), "environment", "default name");
    let ReceiverSpec::Environment(e) = &scene.receivers[1] else {
        panic!("expected an environment grid");
    };
    assert_eq!((e.up, e.forward), (DVec3::Z, DVec3::X));
    let setups = scene.setups().unwrap();
    assert_eq!(
        setups[0].setup.light,
        Light::Point(DVec3::new(9.0, 2.0, 3.0))
    );
    assert_eq!(setups[1].setup.light, Light::Directional(DVec3::Z));
}

#[test]
fn every_shipped_scene_parses_and_the_default_is_built_in() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            Scene::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            names.push(path.file_name().unwrap().to_string_lossy().into_owned());
        }
    }
    assert!(
        names.len() >= 4,
        "default plus at least 3 examples: {names:?}"
    );
    let built_in = Scene::default_scene().unwrap();
    let shipped = Scene::load(&dir.join("default.toml")).unwrap();
    assert_eq!(built_in.receivers, shipped.receivers);
    assert_eq!(built_in.lights, shipped.lights);
    let kinds: Vec<_> = built_in.receivers.iter().map(|r| r.kind()).collect();
    assert!(
        kinds.contains(&"environment") && kinds.contains(&"plane"),
        "{kinds:?}"
    );
}

#[test]
fn the_documented_example_scene_parses() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/cli.md")).unwrap();
    let section = &doc[doc.find("## The scene format").expect("a scene section")..];
    let start = section.find("```toml\n").expect("a toml example") + "```toml\n".len();
    let end = start + section[start..].find("```").unwrap();
    let scene = parse(&section[start..end]).unwrap();
    let kinds: Vec<_> = scene.receivers.iter().map(|r| r.kind()).collect();
    assert_eq!(kinds, ["plane", "environment", "points"]);
    assert_eq!(scene.lights.len(), 2);
}

/// Each bad variant of [`GOOD`] must fail with exit code 2 and a message
/// containing every one of the given fragments (the field or key it names).
#[test]
fn bad_scenes_fail_naming_the_field() {
    let cases: &[(&str, &str, &[&str])] = &[
        // (replace this, with this, expected fragments)
        (
            "name = \"test\"",
            "name = \"test\"\ncolour = 3",
            &["colour", "unknown field"],
        ),
        (
            "intensity = 10.0",
            "intensity = 10.0\nradius = 1",
            &["radius", "unknown field"],
        ),
        (
            "resolution = [64, 32]\n\n",
            "resolutoin = [64, 32]\n\n",
            &["resolutoin"],
        ),
        ("kind = \"plane\"", "kind = \"wall\"", &["wall", "plane"]),
        ("\"error\"]", "\"eror\"]", &["eror", "irradiance"]),
        (
            "centre = [1.0, 2.0, 3.0]\nradius = 2.0",
            "centre = [nan, 2.0, 3.0]\nradius = 2.0",
            &["sphere.centre", "not finite"],
        ),
        ("radius = 2.0", "radius = -2.0", &["sphere.radius", "> 0"]),
        ("radius = 2.0", "radius = inf", &["sphere.radius"]),
        ("radius = 2.0", "radius = \"big\"", &["radius", "string"]),
        (
            "position = [9.0, 2.0, 3.0]",
            "position = [2.0, 2.0, 3.0]",
            &["lights[0].position", "inside"],
        ),
        (
            "direction = [0.0, 0.0, 1.0]",
            "direction = [0.0, 0.0, 0.0]",
            &["lights[1].direction", "zero"],
        ),
        (
            "direction = [0.0, 0.0, 1.0]",
            "direction = [0.0, 0.0, 1.0]\nposition = [9.0, 9.0, 9.0]",
            &["lights[1]", "not both"],
        ),
        (
            "direction = [0.0, 0.0, 1.0]",
            "intensity = 2.0",
            &["lights[1].position", "missing"],
        ),
        (
            "intensity = 10.0",
            "intensity = 0.0",
            &["lights[0].intensity"],
        ),
        (
            "resolution = [64, 32]\n\n",
            "resolution = [0, 32]\n\n",
            &["receivers[0].resolution", "1 to 16384"],
        ),
        (
            "resolution = [64, 32]\n\n",
            "resolution = [16385, 32]\n\n",
            &["receivers[0].resolution", "16384"],
        ),
        (
            "resolution = [64, 32]\n\n",
            "resolution = [64, -3]\n\n",
            &["resolution", "-3"],
        ),
        (
            "edge_v = [0.0, 0.0, 10.0]",
            "edge_v = [0.0, 20.0, 0.0]",
            &["receivers[0].edge_v", "parallel"],
        ),
        (
            "edge_u = [0.0, 10.0, 0.0]",
            "edge_u = [0.0, 0.0, 0.0]",
            &["receivers[0].edge_u", "zero"],
        ),
        (
            "corner = [-3.0, -4.0, -2.0]",
            "corner = [-3.0, -inf, -2.0]",
            &["receivers[0].corner", "not finite"],
        ),
        ("radius = 10.0", "radius = 0.0", &["receivers[1].radius"]),
        (
            "radius = 10.0",
            "radius = 10.0\nup = [1.0, 0.0, 0.0]",
            &["receivers[1].forward", "parallel"],
        ),
        (
            "name = \"wall\"",
            "name = \"environment\"",
            &["receivers[1].name", "distinct"],
        ),
        (
            "name = \"wall\"",
            "name = \"../wall\"",
            &["receivers[0].name"],
        ),
        (
            "corner = [-3.0, -4.0, -2.0]",
            "corner = [-3.0, -4.0, 1e39]",
            &["receivers[0].corner", "f32"],
        ),
    ];
    for (from, to, fragments) in cases {
        assert!(
            GOOD.contains(from),
            "case {to:?}: {from:?} is not in the good scene"
        );
        let text = GOOD.replacen(from, to, 1);
        let err = parse(&text).expect_err(&format!("{to:?} should be rejected"));
        assert_eq!(err.category(), ErrorCategory::Input, "{to:?}: {err}");
        let message = err.to_string();
        for f in *fragments {
            assert!(
                message.contains(f),
                "{to:?}: {message:?} should mention {f:?}"
            );
        }
    }
}

#[test]
fn scene_level_limits_are_enforced() {
    let no_lights = GOOD.replace("[[lights]]", "[[unused]]");
    assert!(
        parse(&no_lights)
            .unwrap_err()
            .to_string()
            .contains("unknown field")
    );
    let mut scene = parse(GOOD).unwrap();
    scene.lights.clear();
    assert!(matches!(scene.validate(), Err(Error::Scene { field, .. }) if field == "lights"));
    // Two lights × two full-size grids is 2^30 evaluations: the limit.
    let mut scene = parse(GOOD).unwrap();
    scene.set_grid_resolution([16384, 16384]).unwrap();
    let mut more = scene.clone();
    more.lights.push(more.lights[0]);
    let err = more.validate().unwrap_err();
    assert!(err.to_string().contains("lower the resolutions"), "{err}");
    assert!(scene.set_grid_resolution([0, 4]).is_err());
}

// ---------------------------------------------------------------------------
// Grids

fn test_grids() -> (Sphere, Vec<Grid>) {
    let scene = parse(GOOD).unwrap();
    let grids = scene
        .receivers
        .iter()
        .map(|r| match r {
            ReceiverSpec::Plane(p) => p.grid(&scene.sphere),
            ReceiverSpec::Environment(e) => e.grid(&scene.sphere),
            other => panic!("GOOD has grids only, not {other:?}"),
        })
        .collect();
    (scene.sphere, grids)
}

#[test]
fn grids_are_oriented_as_documented() {
    let (sphere, grids) = test_grids();
    let (plane, env) = (&grids[0], &grids[1]);
    // Plane: corner (-3, -4, -2) bottom-left, edge_u (0, 10, 0) to the
    // right, edge_v (0, 0, 10) up; 64 × 32 cells.
    let bottom_left = plane.world_position(0, 31);
    let want = DVec3::new(-3.0, -4.0 + 10.0 / 128.0, -2.0 + 10.0 / 64.0);
    assert!((bottom_left - want).length() < 1e-12, "{bottom_left}");
    let top_right = plane.world_position(63, 0);
    let want = DVec3::new(-3.0, 6.0 - 10.0 / 128.0, 8.0 - 10.0 / 64.0);
    assert!((top_right - want).length() < 1e-12, "{top_right}");
    // Environment: the centre column looks along +x, the top row up.
    let centre = DVec3::new(1.0, 2.0, 3.0);
    let mid = (env.world_position(31, 16) + env.world_position(32, 15)) / 2.0 - centre;
    assert!(mid.normalize().dot(DVec3::X) > 0.99, "{mid}");
    assert!((env.world_position(5, 0) - centre).normalize().z > 0.99);
    assert!(
        (env.world_position(48, 16) - centre).normalize().y > 0.9,
        "+90 deg is +y"
    );
    for (c, r) in [(0, 0), (40, 20), (63, 31)] {
        let p = env.world_position(c, r);
        assert!(((p - centre).length() - 10.0).abs() < 1e-12);
        let (col, row) = env.direction_position(p - centre).unwrap();
        assert!((col - (c as f64 + 0.5)).abs() < 1e-9 && (row - (r as f64 + 0.5)).abs() < 1e-9);
    }
    // The f32 receivers of every band are the exact ones, rounded.
    for grid in &grids {
        for rows in grid.band_rows(64 * 5) {
            let band = grid.band(rows.clone());
            let positions = band.positions();
            assert_eq!(positions.len(), rows.len() * 64);
            for (i, p) in positions.iter().enumerate() {
                let (c, r) = (i as u32 % 64, rows.start + i as u32 / 64);
                let exact = sphere.to_local(grid.world_position(c, r));
                assert!((p.as_dvec3() - exact).length() < 1e-5 * exact.length().max(1.0));
            }
        }
    }
}

#[test]
fn bands_cover_a_grid_once_within_the_receiver_budget() {
    let scene = parse(GOOD).unwrap();
    let ReceiverSpec::Plane(mut p) = scene.receivers[0].clone() else {
        unreachable!()
    };
    p.resolution = [16384, 40];
    let grid = p.grid(&scene.sphere);
    let bands: Vec<_> = grid.band_rows(alhazen::grid::BAND_RECEIVERS).collect();
    assert_eq!(bands, [0..16, 16..32, 32..40]);
    assert!(
        bands
            .iter()
            .all(|b| b.len() as u64 * 16384 <= alhazen::grid::BAND_RECEIVERS)
    );
    // A band is at least one row, even when a row exceeds the budget.
    assert_eq!(grid.band_rows(100).count(), 40);
}

/// With the store-only solver the kernel writes the receiver position S as
/// its normal: this checks the f32 twin against the GPU bit for bit.
#[test]
fn the_twin_gives_exactly_the_gpus_receivers() {
    let Some(mut gpu) = gpu("the_twin_gives_exactly_the_gpus_receivers") else {
        return;
    };
    let (sphere, grids) = test_grids();
    let light = Setup::new(sphere, Light::Point(DVec3::new(9.0, 2.0, 3.0)))
        .unwrap()
        .local_light()
        .unwrap();
    for grid in &grids {
        let variant = Variant::new(grid.kind, &[Output::Normal])
            .unwrap()
            .with_solver(Solver::StoreOnly);
        for rows in [0..7, 7..32] {
            let band = grid.band(rows);
            let job = Job {
                params: band.params(&light, &sphere, 1.0),
                total: band.len() as u64,
                receivers: None,
                wide_receivers: None,
                table: (grid.kind == ReceiverKind::EnvGrid).then_some(&band.table[..]),
                wide_table: None,
            };
            let saved = gpu.tile_receivers;
            // Several tiles per band: `first` must be honoured as in the shader.
            gpu.tile_receivers = 100;
            let result = gpu.run_collect(&variant, &job);
            gpu.tile_receivers = saved;
            let (data, _) = result.unwrap();
            let twin = band.positions();
            for (i, (g, t)) in data.normal.iter().zip(&twin).enumerate() {
                assert_eq!(
                    [g[0], g[1], g[2]],
                    t.to_array(),
                    "{:?} receiver {i} of band at row {}",
                    grid.kind,
                    band.first_row
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Irradiance against Monte Carlo

/// A Monte-Carlo estimate of the irradiance at `s` (normal to the rays)
/// from a perfect mirror sphere: rays from the light, reflected exactly,
/// counted when they pass within `rho` of `s` (a small ball, so that its
/// cross-section is a disc facing every ray). Rays are aimed at a small
/// box of directions around the reflection point `p` found by a pilot run;
/// the test checks that no hit lies near the box's edge, so the box holds
/// every ray that can reach the ball.
struct MonteCarlo {
    sphere: Sphere,
    light: Light,
    /// Point light: intensity; directional: beam irradiance.
    intensity: f64,
}

struct Estimate {
    irradiance: f64,
    hits: usize,
}

impl MonteCarlo {
    /// The reflected ray of a ray from `origin` along unit `dir`, if it hits.
    fn reflect(&self, origin: DVec3, dir: DVec3) -> Option<(DVec3, DVec3)> {
        let oc = origin - self.sphere.centre;
        let b = oc.dot(dir);
        let c = oc.length_squared() - self.sphere.radius * self.sphere.radius;
        let disc = b * b - c;
        if disc <= 0.0 {
            return None;
        }
        let t = -b - disc.sqrt();
        if t <= 0.0 {
            return None;
        }
        let hit = origin + t * dir;
        let n = (hit - self.sphere.centre) / self.sphere.radius;
        Some((hit, dir - 2.0 * dir.dot(n) * n))
    }

    fn passes(&self, ray: Option<(DVec3, DVec3)>, s: DVec3, rho: f64) -> bool {
        let Some((hit, r)) = ray else { return false };
        let t = (s - hit).dot(r);
        t > 0.0 && (hit + t * r - s).length_squared() < rho * rho
    }

    /// Traces `n` rays over box `(x0, x1) × (y0, y1)` of the sampling plane;
    /// returns the hit coordinates and the sum of their weights.
    fn trace(
        &self,
        frame: &Frame,
        bx: [f64; 4],
        n: usize,
        s: DVec3,
        rho: f64,
        rng: &mut Rng,
    ) -> (Vec<(f64, f64)>, f64) {
        let mut hits = Vec::new();
        let mut weight = 0.0;
        for _ in 0..n {
            let (x, y) = (rng.range(bx[0], bx[1]), rng.range(bx[2], bx[3]));
            let (origin, dir, w) = frame.ray(x, y);
            if self.passes(self.reflect(origin, dir), s, rho) {
                hits.push((x, y));
                weight += w;
            }
        }
        (hits, weight)
    }

    fn estimate(&self, p: DVec3, s: DVec3, rng: &mut Rng) -> Estimate {
        let d2 = (s - p).length();
        let rho = 1.5e-3 * d2;
        let frame = Frame::new(&self.light, p, s, self.sphere.radius);
        // Pilot: a flat mirror would need rays within rho of the image of S;
        // a convex mirror spreads the beam, so it needs fewer.
        let half = match frame {
            Frame::Point { origin, .. } => 1.5 * rho / ((p - origin).length() + d2),
            Frame::Beam { .. } => 1.5 * rho,
        };
        let (pilot, _) = self.trace(&frame, [-half, half, -half, half], 60_000, s, rho, rng);
        assert!(pilot.len() >= 40, "pilot found {} hits", pilot.len());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in &pilot {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        let (mx, my) = (0.25 * (x1 - x0), 0.25 * (y1 - y0));
        let bx = [x0 - mx, x1 + mx, y0 - my, y1 + my];
        let n = 250_000;
        let (hits, weight) = self.trace(&frame, bx, n, s, rho, rng);
        let (ex, ey) = (0.05 * (bx[1] - bx[0]), 0.05 * (bx[3] - bx[2]));
        for &(x, y) in &hits {
            assert!(
                x > bx[0] + ex && x < bx[1] - ex && y > bx[2] + ey && y < bx[3] - ey,
                "a hit near the edge of the sampling box: the box is too small"
            );
        }
        let area = (bx[1] - bx[0]) * (bx[3] - bx[2]);
        // Point light: weights are solid angle per unit box area; beam: area.
        let power = self.intensity * weight * area / n as f64;
        Estimate {
            irradiance: power / (std::f64::consts::PI * rho * rho),
            hits: hits.len(),
        }
    }
}

/// How sample coordinates (x, y) become rays.
enum Frame {
    /// From a point light: directions a + x e1 + y e2 (normalised), weighted
    /// by the solid angle per unit (x, y) area, 1 / (1 + x² + y²)^(3/2).
    Point {
        origin: DVec3,
        a: DVec3,
        e1: DVec3,
        e2: DVec3,
    },
    /// A beam: parallel rays from points on a plane across it.
    Beam {
        centre: DVec3,
        dir: DVec3,
        e1: DVec3,
        e2: DVec3,
    },
}

impl Frame {
    /// The sampling frame for a ray that reflects at `p` towards `s`: `e1`
    /// in the plane of incidence and `e2` across it, the axes of the
    /// elliptical set of rays that reach a small ball at `s`.
    fn new(light: &Light, p: DVec3, s: DVec3, radius: f64) -> Frame {
        let across = |a: DVec3| {
            let e2 = a.cross(s - p).normalize();
            (e2.cross(a), e2)
        };
        match *light {
            Light::Point(l) => {
                let a = (p - l).normalize();
                let (e1, e2) = across(a);
                Frame::Point {
                    origin: l,
                    a,
                    e1,
                    e2,
                }
            }
            Light::Directional(d) => {
                let u = d.normalize();
                let (e1, e2) = across(-u);
                Frame::Beam {
                    centre: p + 10.0 * radius * u,
                    dir: -u,
                    e1,
                    e2,
                }
            }
        }
    }

    fn ray(&self, x: f64, y: f64) -> (DVec3, DVec3, f64) {
        match *self {
            Frame::Point { origin, a, e1, e2 } => {
                let v = a + x * e1 + y * e2;
                (origin, v.normalize(), (1.0 + x * x + y * y).powf(-1.5))
            }
            Frame::Beam {
                centre,
                dir,
                e1,
                e2,
            } => (centre + x * e1 + y * e2, dir, 1.0),
        }
    }
}

/// Receiver S at `d2` (local units) along the ray reflected at incidence
/// `theta` (radians), in the plane z = 0 of the sphere-local frame.
fn receiver_at_incidence(light_local: Option<DVec3>, theta: f64, d2: f64) -> (DVec3, DVec3) {
    let at = |alpha: f64| {
        let n = DVec3::new(alpha.cos(), alpha.sin(), 0.0);
        let w = match light_local {
            Some(l) => (l - n).normalize(),
            None => DVec3::X,
        };
        (n, w, n.dot(w).clamp(-1.0, 1.0).acos())
    };
    // θ grows from 0 at α = 0 to 90° at the edge of the lit cap.
    let (mut lo, mut hi) = (0.0, std::f64::consts::FRAC_PI_2);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        let (_, _, t) = at(mid);
        if t.is_nan() || t > theta {
            hi = mid
        } else {
            lo = mid
        }
    }
    let (n, w, _) = at(0.5 * (lo + hi));
    let r = 2.0 * n.dot(w) * n - w;
    (n, n + d2 * r)
}

#[test]
fn irradiance_agrees_with_monte_carlo_at_several_incidences() {
    // Within 2 %: about 4 standard deviations of the estimate with ≥ 50 000
    // hits, and far above the bias of the finite detector ball.
    const TOLERANCE: f64 = 0.02;
    let sphere = Sphere::new(DVec3::new(0.5, -1.0, 2.0), 2.0).unwrap();
    let point_local = DVec3::new(3.0, 0.0, 0.0);
    let configs: Vec<(Light, f64, f64, f64)> = [5.0, 30.0, 60.0, 80.0, 87.0]
        .iter()
        .map(|&deg| (Light::Point(sphere.to_world(point_local)), 50.0, deg, 2.5))
        .chain(
            [45.0, 86.0]
                .iter()
                .map(|&deg| (Light::Directional(DVec3::X), 7.0, deg, 4.0)),
        )
        .collect();
    let mut rng = Rng(11);
    let mut cases = Vec::new();
    for &(light, intensity, deg, d2) in &configs {
        let setup = Setup::new(sphere, light).unwrap();
        let local_light = setup.local_light().unwrap();
        let l = (!local_light.is_directional()).then(|| local_light.xyz());
        let (n, s_local) = receiver_at_incidence(l, deg.to_radians(), d2);
        let reflection = reference::reflection_point(s_local, &local_light);
        assert_eq!(reflection.status, Status::Lit);
        assert!(
            reflection.normal.dot(n) > 1.0 - 1e-12,
            "the reference finds the same point"
        );
        let cpu = optics(s_local, &local_light, &reflection, &sphere, intensity);
        assert!((cpu.cos_incidence - deg.to_radians().cos()).abs() < 1e-9);
        let mc = MonteCarlo {
            sphere,
            light,
            intensity,
        };
        let est = mc.estimate(sphere.to_world(n), sphere.to_world(s_local), &mut rng);
        assert!(est.hits >= 50_000, "{deg} deg: only {} hits", est.hits);
        let rel = est.irradiance / cpu.irradiance - 1.0;
        eprintln!(
            "{:?} theta {deg:>4} deg: Coddington {:.6e}, Monte Carlo {:.6e} ({:+.2}%, {} hits)",
            light,
            cpu.irradiance,
            est.irradiance,
            100.0 * rel,
            est.hits
        );
        assert!(
            rel.abs() < TOLERANCE,
            "{deg} deg: Monte Carlo is {:+.2}% off",
            100.0 * rel
        );
        cases.push((setup, intensity, s_local, cpu.irradiance));
    }
    // The GPU kernel computes the same irradiance, in f32.
    let Some(mut gpu) = gpu("irradiance_agrees_with_monte_carlo_at_several_incidences") else {
        return;
    };
    for (setup, intensity, s, cpu) in cases {
        let variant = Variant::new(ReceiverKind::Points, &[Output::Irradiance])
            .unwrap()
            .with_light(LightKind::of(&setup.local_light().unwrap()));
        let packed = pack_receivers(&[LocalPoint::from_local(s)], Precision::F32);
        let params = KernelParams::points(&setup, intensity as f32, 0).unwrap();
        let job = Job::points(params, &packed);
        let (data, _) = gpu.run_collect(&variant, &job).unwrap();
        let rel = data.irradiance[0] as f64 / cpu - 1.0;
        assert!(
            rel.abs() < 1e-4,
            "GPU {} vs CPU {cpu}: {rel:e}",
            data.irradiance[0]
        );
    }
}

#[test]
fn irradiance_is_finite_and_non_negative_up_to_the_shadow_boundary() {
    let Some(mut gpu) = gpu("irradiance_is_finite_and_non_negative_up_to_the_shadow_boundary")
    else {
        return;
    };
    // Receivers on rays reflected 1e-3 to 1e-9 rad from grazing, for a
    // point light and a directional one: the last lit receivers. Before the
    // clamp the GPU gave −1.6e-8 at cos θ ≈ 2e-8 (the CPU +1.6e-8).
    let sphere = Sphere::UNIT;
    for light in [
        Light::Point(DVec3::new(0.0, 0.0, 4.0)),
        Light::Directional(DVec3::Z),
    ] {
        let setup = Setup::new(sphere, light).unwrap();
        let local = setup.local_light().unwrap();
        let l = (!local.is_directional()).then(|| local.xyz());
        let mut receivers = Vec::new();
        for k in 0..200 {
            let theta = std::f64::consts::FRAC_PI_2 - 10f64.powf(-3.0 - 6.0 * k as f64 / 199.0);
            let (_, s) = receiver_at_incidence(l.map(|l| DVec3::new(l.z, 0.0, 0.0)), theta, 3.0);
            // Rotate x to z (the light's axis) and spin about it.
            let phi = k as f64 * 0.37;
            let r = DVec3::new(s.y * phi.cos(), s.y * phi.sin(), s.x);
            receivers.push(r);
        }
        let outputs = [Output::Irradiance, Output::Mask, Output::Incidence];
        let variant = Variant::new(ReceiverKind::Points, &outputs)
            .unwrap()
            .with_light(LightKind::of(&local));
        let local_receivers: Vec<_> = receivers
            .iter()
            .map(|&r| LocalPoint::from_local(r))
            .collect();
        let packed = pack_receivers(&local_receivers, Precision::F32);
        let job = Job::points(KernelParams::points(&setup, 1.0, 0).unwrap(), &packed);
        let (data, _) = gpu.run_collect(&variant, &job).unwrap();
        let mut lit = 0;
        for (i, (&e, &m)) in data.irradiance.iter().zip(&data.mask).enumerate() {
            assert!(
                e.is_finite() && e >= 0.0,
                "{light:?} receiver {i} ({m}): irradiance {e}"
            );
            if m == 0 {
                lit += 1;
                let c = data.incidence[i];
                assert!(
                    (0.0..=1.0).contains(&c),
                    "{light:?} receiver {i}: cos θ {c}"
                );
            }
        }
        // The grazing receivers must be lit for the check to mean anything.
        assert!(
            lit >= 150,
            "{light:?}: only {lit} of 200 grazing receivers lit"
        );
    }
}

// ---------------------------------------------------------------------------
// Rendering

/// The GPU when available (and not skipped), else the CPU backend.
fn backend_for(test: &str) -> (Option<std::sync::MutexGuard<'static, GpuSolver>>, Backend) {
    match gpu(test) {
        Some(g) => (Some(g), Backend::Gpu),
        None => (None, Backend::Cpu),
    }
}

fn decode(path: &Path) -> image::RgbImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

#[test]
fn every_map_is_written_and_decodes() {
    let tmp = temp_dir("all");
    let dir = tmp.path().to_path_buf();
    let points = dir.join("probes.npy");
    alhazen::io::write_points_npy(
        &points,
        &Default::default(),
        &[
            DVec3::new(6.0, 2.0, 3.0),
            DVec3::new(-9.0, 2.0, 3.0),
            DVec3::new(1.0, 2.0, 3.5),
        ],
    )
    .unwrap();
    let text = GOOD.replace(
        "outputs = [\"normal\", \"mask\", \"irradiance\", \"error\"]",
        "outputs = [\"normal\", \"mask\", \"point\", \"path_length\", \"incidence\", \"irradiance\", \"error\"]",
    ) + "\n[[receivers]]\nkind = \"points\"\nname = \"probes\"\npath = \"probes.npy\"\n";
    let mut scene = Scene::from_toml(&text, "all.toml", &dir).unwrap();
    scene.set_grid_resolution([40, 20]).unwrap();
    let (mut gpu, backend) = backend_for("every_map_is_written_and_decodes");
    let mut options = RenderOptions::new(dir.join("out"));
    options.backend = Some(backend);
    options.npz = true;
    let rendered = render(&scene, &options, gpu.as_deref_mut()).unwrap();
    let out = dir.join("out");
    let mut expected = Vec::new();
    for set in ["wall", "environment"] {
        for light in ["light1", "light2"] {
            for map in ["normal", "mask", "path_length", "incidence", "irradiance"] {
                expected.push(format!("{set}.{light}.{map}.png"));
            }
            if backend == Backend::Gpu {
                expected.push(format!("{set}.{light}.error.png"));
            }
            expected.push(format!("{set}.{light}.npz"));
        }
        expected.push(format!("{set}.irradiance.png"));
    }
    expected.extend([
        "probes.light1.npz".into(),
        "probes.light2.npz".into(),
        "summary.json".into(),
    ]);
    let mut written: Vec<String> = rendered
        .files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    written.sort();
    expected.sort();
    assert_eq!(written, expected);
    let layout = Layout::new(40, 20);
    for f in &rendered.files {
        assert!(f.exists(), "{}", f.display());
        if f.extension().is_some_and(|e| e == "png") {
            let img = decode(f);
            assert_eq!(
                (img.width(), img.height()),
                (layout.width, layout.height),
                "{}",
                f.display()
            );
        }
    }
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");

    // Pixels: the mask and normal maps show each receiver's result.
    let sphere = scene.sphere;
    let grid = match &scene.receivers[0] {
        ReceiverSpec::Plane(p) => p.grid(&sphere),
        _ => unreachable!(),
    };
    let light = scene.setups().unwrap()[0].setup.local_light().unwrap();
    let mask = decode(&out.join("wall.light1.mask.png"));
    let normal = decode(&out.join("wall.light1.normal.png"));
    let z = layout.zoom;
    let mut seen = [false; 2];
    for row in 0..20 {
        let band = grid.band(row..row + 1);
        for (col, p) in band.positions().iter().enumerate() {
            let r = reference::reflection_point(p.as_dvec3(), &light);
            let (x, y) = (col as u32 * z + z / 2, row * z + z / 2);
            // Receivers right at the shadow boundary may go either way on the GPU.
            let m = mask.get_pixel(x, y).0;
            if m != alhazen::render::mask_colour(r.status) {
                assert_eq!(backend, Backend::Gpu, "({col}, {row})");
                continue;
            }
            seen[r.status as usize % 2] = true;
            let n = normal.get_pixel(x, y).0;
            let want = alhazen::render::normal_colour(r.normal);
            assert!(
                n.iter().zip(want).all(|(&a, b)| a.abs_diff(b) <= 1),
                "({col}, {row}): {n:?} vs {want:?}"
            );
        }
    }
    assert_eq!(
        seen,
        [true, true],
        "the wall has lit and shadowed receivers"
    );

    // The summary and the arrays.
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let sets = summary["receivers"].as_array().unwrap();
    assert_eq!(sets.len(), 3);
    let counts = &sets[0]["lights"][0]["counts"];
    let total: u64 = ["lit", "shadowed", "inside"]
        .iter()
        .map(|k| counts[k].as_u64().unwrap())
        .sum();
    assert_eq!(total, 800);
    assert!(summary["timing"]["cpu_reference_s"].as_f64().unwrap() > 0.0);
    if backend == Backend::Gpu {
        assert!(summary["adapter"].is_string());
        let e = &sets[0]["lights"][0]["error"];
        assert!(e["angle"]["max"].as_f64().unwrap() < 1e-5, "{e}");
    }
    let probes = &sets[2]["lights"][0]["counts"];
    assert_eq!(
        [&probes["lit"], &probes["shadowed"], &probes["inside"]].map(|v| v.as_u64().unwrap()),
        [1, 1, 1]
    );
    let (shape, status) =
        alhazen::io::read_npz_f64(&out.join("probes.light1.npz"), "status").unwrap();
    assert_eq!((shape, status), (vec![3], vec![0.0, 1.0, 2.0]));
    let (shape, _) = alhazen::io::read_npz_f64(&out.join("wall.light2.npz"), "normal").unwrap();
    assert_eq!(shape, [20, 40, 3]);
    let (shape, rx) = alhazen::io::read_npz_f64(&out.join("wall.light2.npz"), "receiver").unwrap();
    assert_eq!(shape, [20, 40, 3]);
    let first = DVec3::new(rx[0], rx[1], rx[2]);
    assert!(
        (first - grid.world_position(0, 0)).length() < 1e-5,
        "{first}"
    );
}

#[test]
fn streaming_in_small_bands_gives_the_same_images() {
    let mut scene = parse(GOOD).unwrap();
    scene.lights.truncate(1);
    scene.set_grid_resolution([48, 24]).unwrap();
    let (mut gpu, backend) = backend_for("streaming_in_small_bands_gives_the_same_images");
    let tmp = temp_dir("bands");
    let dir = tmp.path().to_path_buf();
    let mut files = Vec::new();
    for (name, band) in [
        ("whole", alhazen::grid::BAND_RECEIVERS),
        ("bands", 48 * 5 + 7),
    ] {
        let mut options = RenderOptions::new(dir.join(name));
        options.backend = Some(backend);
        options.band_receivers = band;
        let rendered = render(&scene, &options, gpu.as_deref_mut()).unwrap();
        files.push(rendered.files);
    }
    let pngs = |files: &[PathBuf]| -> Vec<PathBuf> {
        files
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "png"))
            .cloned()
            .collect()
    };
    let (whole, banded) = (pngs(&files[0]), pngs(&files[1]));
    // Normal, mask, irradiance (and error with the GPU) for two grids.
    assert_eq!(whole.len(), if backend == Backend::Gpu { 8 } else { 6 });
    for (a, b) in whole.iter().zip(&banded) {
        assert_eq!(a.file_name(), b.file_name());
        // A band is the whole grid's dispatch started at its first row, so
        // every receiver, and so every pixel, is the same.
        assert!(
            decode(a) == decode(b),
            "{}: banded rendering differs",
            a.display()
        );
    }
}

// ---------------------------------------------------------------------------
// Golden images

const GOLDEN_SCENE: &str = r#"
name = "golden"
outputs = ["normal", "mask"]

[sphere]
centre = [0.0, 0.0, 0.0]
radius = 1.0

[[lights]]
position = [2.0, 1.0, 1.5]

[[receivers]]
kind = "plane"
name = "wall"
corner = [4.0, -2.0, -2.0]
edge_u = [-8.0, 0.0, 0.0]
edge_v = [0.0, 0.0, 4.0]
resolution = [48, 24]

[[receivers]]
kind = "environment"
name = "env"
centre = [0.0, 0.0, 0.0]
radius = 3.0
resolution = [48, 24]
"#;

/// Set to 1 to rewrite `tests/golden/*.png` from the CPU reference.
const UPDATE_GOLDEN: &str = "ALHAZEN_UPDATE_GOLDEN";
/// A pixel matches when no channel differs by more than this (rounding of
/// N·0.5 + 0.5 in f32 and f64).
const PIXEL_TOLERANCE: u8 = 2;
/// At most this fraction of pixels may differ: about five receivers that
/// lie on the shadow boundary flipping status.
const MAX_DIFFERING_FRACTION: f64 = 0.005;

/// Compares the map area of two images (the key panel beside it is text
/// and legend, not results, and may change without changing a map).
fn compare_to_golden(rendered: &Path, golden: &Path) -> Result<(), String> {
    let (a, b) = (decode(rendered), decode(golden));
    if a.dimensions() != b.dimensions() {
        return Err(format!(
            "size {:?}, golden {:?}",
            a.dimensions(),
            b.dimensions()
        ));
    }
    // The golden grids are 48 × 24.
    let layout = Layout::new(48, 24);
    let (w, h) = (layout.map_width, layout.map_height);
    let map = |img: &image::RgbImage| image::imageops::crop_imm(img, 0, 0, w, h).to_image();
    let (a, b) = (map(&a), map(&b));
    let differing = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| {
            p.0.iter()
                .zip(q.0)
                .any(|(&x, y)| x.abs_diff(y) > PIXEL_TOLERANCE)
        })
        .count();
    let fraction = differing as f64 / (w * h) as f64;
    if fraction > MAX_DIFFERING_FRACTION {
        return Err(format!(
            "{differing} pixels ({:.2}%) differ",
            100.0 * fraction
        ));
    }
    Ok(())
}

#[test]
fn mask_and_normal_maps_match_the_golden_images() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let scene = parse(GOLDEN_SCENE).unwrap();
    let tmp = temp_dir("golden");
    let dir = tmp.path().to_path_buf();
    let names = [
        "wall.normal.png",
        "wall.mask.png",
        "env.normal.png",
        "env.mask.png",
    ];
    let mut options = RenderOptions::new(dir.join("cpu"));
    options.backend = Some(Backend::Cpu);
    render(&scene, &options, None).unwrap();
    if std::env::var(UPDATE_GOLDEN).is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(&golden).unwrap();
        for n in names {
            std::fs::copy(dir.join("cpu").join(n), golden.join(n)).unwrap();
        }
        eprintln!("rewrote the golden images in {}", golden.display());
    }
    let mut runs = vec![dir.join("cpu")];
    if let Some(mut gpu) = gpu("mask_and_normal_maps_match_the_golden_images") {
        let mut options = RenderOptions::new(dir.join("gpu"));
        options.backend = Some(Backend::Gpu);
        render(&scene, &options, Some(&mut gpu)).unwrap();
        runs.push(dir.join("gpu"));
    }
    for run in &runs {
        for n in names {
            compare_to_golden(&run.join(n), &golden.join(n)).unwrap_or_else(|e| {
                // Beside the golden image, for a look.
                let new = golden.join(n.replace(".png", ".new.png"));
                let _ = std::fs::copy(run.join(n), &new);
                panic!(
                    "{}: {e}; the image is in {}. If the change is intended, rerun with \
                     {UPDATE_GOLDEN}=1 and look at the new images",
                    run.join(n).display(),
                    new.display()
                )
            });
        }
    }
    // The comparison can fail: a map of another light must not match.
    let mut other = scene.clone();
    other.lights[0].position = Some(DVec3::new(-2.0, 1.0, 1.5));
    let mut options = RenderOptions::new(dir.join("other"));
    options.backend = Some(Backend::Cpu);
    render(&other, &options, None).unwrap();
    assert!(
        compare_to_golden(
            &dir.join("other/wall.mask.png"),
            &golden.join("wall.mask.png")
        )
        .is_err()
    );
}

#[test]
fn without_maps_a_render_writes_its_arrays_and_no_png() {
    let mut scene = parse(GOOD).unwrap();
    scene.set_grid_resolution([24, 12]).unwrap();
    let tmp = temp_dir("no-maps");
    let dir = tmp.path().to_path_buf();
    let mut rendered = Vec::new();
    for (name, maps) in [("maps", true), ("arrays", false)] {
        let mut options = RenderOptions::new(dir.join(name));
        options.backend = Some(Backend::Cpu);
        options.npz = true;
        options.maps = maps;
        rendered.push(render(&scene, &options, None).unwrap());
    }
    let names = |r: &alhazen::render::Rendered| -> Vec<String> {
        r.files
            .iter()
            .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
            .collect()
    };
    let (with, without) = (names(&rendered[0]), names(&rendered[1]));
    assert!(with.iter().any(|f| f.ends_with(".png")));
    let expected: Vec<String> = with.into_iter().filter(|f| !f.ends_with(".png")).collect();
    assert_eq!(without, expected);
    let on_disk = std::fs::read_dir(dir.join("arrays")).unwrap().count();
    assert_eq!(on_disk, expected.len());
    for f in expected.iter().filter(|f| f.ends_with(".npz")) {
        for array in ["receiver", "status", "normal", "irradiance"] {
            let read = |d: &str| alhazen::io::read_npz_f64(&dir.join(d).join(f), array).unwrap();
            let ((shape_a, a), (shape_b, b)) = (read("maps"), read("arrays"));
            assert_eq!(shape_a, shape_b);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert!(bits(&a) == bits(&b), "{f}: {array} differs without maps");
        }
    }
    // The same summary statistics, maps or not.
    let sets = |r: &alhazen::render::Rendered| {
        serde_json::to_value(&r.summary.receivers[0].lights).unwrap()
    };
    assert_eq!(sets(&rendered[0]), sets(&rendered[1]));
}
