//! The words on the maps: the lines of each key panel that describe the
//! receivers and the light, the light markers on environment maps, and
//! which maps a grid gets.

use glam::DVec3;

use crate::grid::Grid;
use crate::render::canvas::format_tick;
use crate::render::key::{Layout, MapImage};
use crate::render::paint::Painter;
use crate::render::plan::Plan;
use crate::render::preview::Preview;
use crate::scene::{ReceiverSpec, Scene, SceneOutput};
use crate::shader::variant::Output;

/// A vector to four decimals, for key panels.
fn fmt_vec(v: DVec3) -> String {
    let f = |x: f64| format_tick((x * 1e4).round() / 1e4);
    format!("({}, {}, {})", f(v.x), f(v.y), f(v.z))
}

/// The lines of a key panel that describe the receivers and the light
/// (`light`; `None` for a map of all lights).
pub fn key_lines(
    scene: &Scene,
    spec: &ReceiverSpec,
    layout: &Layout,
    light: Option<usize>,
) -> Vec<String> {
    let mut lines = vec![
        format!("scene: {}", scene.display_name()),
        format!("receivers: {}", spec.name()),
    ];
    let [w, h] = spec.resolution().unwrap_or_default();
    match spec {
        ReceiverSpec::Plane(_) => {
            lines.push(format!("plane grid {w} x {h}"));
            lines.push("left to right: edge_u".into());
            lines.push("bottom to top: edge_v".into());
        }
        ReceiverSpec::Environment(e) => {
            lines.push(format!("lat-long map {w} x {h}"));
            lines.push(format!("at {} around", format_tick(e.radius)));
            lines.push(fmt_vec(e.centre));
            lines.push("left to right:".into());
            lines.push(" longitude -180..180".into());
            lines.push(" (0 = forward)".into());
            lines.push("top to bottom:".into());
            lines.push(" latitude 90..-90".into());
            lines.push(" (90 = up)".into());
        }
        ReceiverSpec::Points(_) => {}
    }
    if layout.zoom > 1 {
        let z = layout.zoom;
        lines.push(format!("1 receiver = {z} x {z} px"));
    }
    let n = scene.lights.len();
    let mut describe = |l: usize| {
        let which = if n > 1 {
            format!("light {} of {n}: ", l + 1)
        } else {
            String::new()
        };
        match scene.lights[l].position {
            Some(p) => {
                lines.push(format!("{which}point light at"));
                lines.push(fmt_vec(p));
            }
            None => {
                lines.push(format!("{which}directional light"));
                let d = scene.lights[l].direction.unwrap_or_default();
                lines.push(format!("towards {}", fmt_vec(d)));
            }
        }
    };
    match light {
        Some(l) => describe(l),
        None => lines.push(format!("{n} lights")),
    }
    lines
}

/// Marks the lights on an environment map, where the map's centre sees them.
pub fn mark_lights(
    scene: &Scene,
    spec: &ReceiverSpec,
    grid: &Grid,
    image: &mut MapImage,
    light: Option<usize>,
) {
    let ReceiverSpec::Environment(e) = spec else {
        return;
    };
    let n = scene.lights.len();
    for (l, scene_light) in scene.lights.iter().enumerate() {
        if light.is_some_and(|k| k != l) {
            continue;
        }
        let dir = match (scene_light.position, scene_light.direction) {
            (Some(p), _) => p - e.centre,
            (None, Some(d)) => d,
            (None, None) => continue,
        };
        if let Some((col, row)) = grid.direction_position(dir) {
            let label = if n > 1 {
                format!("light {}", l + 1)
            } else {
                "light".to_string()
            };
            image.mark(col, row, &label);
        }
    }
}

/// The maps of one grid, per light and then the total irradiance, with
/// their colour bars from `preview` (needed for irradiance and path length).
pub fn painters(scene: &Scene, plan: &Plan, preview: Option<&Preview>) -> Vec<Painter> {
    let n = plan.lights_len();
    let w = plan.wanted;
    let wants = |o: Output| scene.wants(SceneOutput::Kernel(o));
    let mut painters = Vec::new();
    for l in 0..n {
        if wants(Output::Normal) {
            painters.push(Painter::Normal(l));
        }
        if wants(Output::Mask) {
            painters.push(Painter::Mask(l));
        }
        if let (true, Some(p)) = (w.irradiance, preview) {
            painters.push(Painter::Irradiance(l, p.irradiance[l]));
        }
        if let (true, Some(p)) = (w.path_length, preview) {
            painters.push(Painter::PathLength(l, p.path_length[l]));
        }
        if w.incidence {
            painters.push(Painter::Incidence(l));
        }
        if plan.error {
            painters.push(Painter::Error(l));
        }
    }
    if let (true, true, Some(p)) = (w.irradiance, n > 1, preview) {
        painters.push(Painter::TotalIrradiance(p.total));
    }
    painters
}
