//! The report's performance targets, as ratios of its timing rows.

use super::types::{Target, TimingRow};

/// The performance targets at the largest size timed.
pub(super) fn targets(timing: &[TimingRow]) -> Vec<Target> {
    let Some(size) = timing.iter().map(|r| r.size).max() else {
        return Vec::new();
    };
    let find = |name: &str, receivers: &str| {
        timing
            .iter()
            .find(|r| r.size == size && r.name == name && r.receivers == receivers)
    };
    let mut out = Vec::new();
    let mut push = |description: String, measured: f64, required: f64| {
        out.push(Target {
            description,
            measured,
            required,
            met: measured >= required,
        })
    };
    if let Some(robust) = find("gpu robust (default)", "grid") {
        if let Some(r) = robust.throughput_vs_floor {
            push(
                format!("{size}² grid: default kernel throughput / store-only floor"),
                r,
                0.4,
            );
        }
        // The f64 reference is the kernel's own method in f64 since the
        // layers redesign; Eberly's quartic is the method it had before, the
        // one the 5× target was set against.
        for (name, required) in [
            ("cpu f64 fast rayon", 5.0),
            ("cpu f64 eberly quartic rayon", 5.0),
            ("cpu roots baseline rayon", 10.0),
        ] {
            if let Some(cpu) = find(name, "points") {
                let gpu_kernel = robust.kernel.map_or(robust.wall.median_ms, |k| k.median_ms);
                push(
                    format!("{size}²: {name} wall / default GPU kernel time"),
                    cpu.wall.median_ms / gpu_kernel,
                    required,
                );
                push(
                    format!("{size}²: {name} wall / default GPU wall time (upload + readback)"),
                    cpu.wall.median_ms / robust.wall.median_ms,
                    required,
                );
            }
        }
    }
    f64_targets(size, &find, &mut push);
    if let (Some(mask), Some(full)) = (
        find("gpu robust mask-only", "grid"),
        find("gpu robust full", "grid"),
    ) {
        let t = |r: &TimingRow| r.kernel.map_or(r.wall.median_ms, |k| k.median_ms);
        push(
            format!("{size}² grid: full / mask-only kernel time"),
            t(full) / t(mask),
            3.0,
        );
    }
    out
}

/// f64 end to end on the GPU against the CPU in f64 on the same receivers
/// as points, and the fast CPU backend against the `roots` baseline.
///
/// The GPU targets (≥ 5× by kernel time, ≥ 2× by wall time) were set
/// against "the current f64 CPU reference (rayon)" of the time, about
/// 390 ns per receiver: Eberly's quartic, still timed as its own row. The
/// fast CPU backend that has replaced it as the reference is about ten
/// times faster; the same ratios against it are reported too, as a
/// stricter reading.
fn f64_targets<'a>(
    size: u32,
    find: &dyn Fn(&str, &str) -> Option<&'a TimingRow>,
    push: &mut dyn FnMut(String, f64, f64),
) {
    for cpu_name in ["cpu f64 eberly quartic rayon", "cpu f64 fast rayon"] {
        if let (Some(g), Some(cpu)) = (
            find("gpu f64 end to end", "points"),
            find(cpu_name, "points"),
        ) {
            let kernel = g.kernel.map_or(g.wall.median_ms, |k| k.median_ms);
            push(
                format!("{size}²: {cpu_name} wall / gpu f64 end to end kernel time"),
                cpu.wall.median_ms / kernel,
                5.0,
            );
            push(
                format!(
                    "{size}²: {cpu_name} wall / gpu f64 end to end wall time (upload + readback)"
                ),
                cpu.wall.median_ms / g.wall.median_ms,
                2.0,
            );
        }
    }
    // The fast CPU backend ≥ 4× faster than the reference of the time.
    if let (Some(fast), Some(quartic)) = (
        find("cpu f64 fast rayon", "points"),
        find("cpu f64 eberly quartic rayon", "points"),
    ) {
        push(
            format!("{size}²: cpu f64 eberly quartic rayon / cpu f64 fast rayon, ns per receiver"),
            quartic.ns_per_receiver / fast.ns_per_receiver,
            4.0,
        );
    }
    // The fast CPU backend at most the `roots` baseline's time per receiver.
    if let (Some(fast), Some(roots)) = (
        find("cpu f64 fast rayon", "points"),
        find("cpu roots baseline rayon", "points"),
    ) {
        push(
            format!("{size}²: cpu roots baseline rayon / cpu f64 fast rayon, ns per receiver"),
            roots.ns_per_receiver / fast.ns_per_receiver,
            1.0,
        );
    }
}
