//! Per-frame host cost of the kernel in an engine's frame: the persistent
//! bind group dispatched into the caller's pass
//! (`KernelBindGroup::dispatch`), the same pipeline dispatched by hand with
//! a bind group made once and the parameters written through the queue,
//! and `Kernel::record`, which makes its uniform and bind group per call.
//!
//! A frame is timed from the command encoder's creation to the return of
//! `queue.submit` (what the engine's thread pays); the GPU's work is waited
//! for after the clock stops. The three are interleaved frame by frame, in
//! a rotating order, over `--rounds` rounds of `--frames` frames (7 × 200 by
//! default); the median frame of each method in each round is kept, and the
//! report is the median of the rounds' medians and their range.
//!
//! Run: `cargo bench --bench engine_frame` (`-- --rounds N --frames N`).

use std::time::{Duration, Instant};

use alhazen::gpu::{self, PlaneGrid};
use alhazen::{
    GpuContext, Kernel, KernelBindGroup, KernelBindings, KernelParams, Light, Output, Precision,
    ReceiverKind, Setup, Sphere, Variant, WorldPoint,
};
use glam::DVec3;

const WIDTH: u32 = 64;

struct Frame<'a> {
    ctx: &'a GpuContext,
    kernel: &'a Kernel,
    group: &'a KernelBindGroup,
    hand: (&'a wgpu::Buffer, &'a wgpu::BindGroup),
    output: &'a wgpu::Buffer,
    sphere: Sphere,
    floor: PlaneGrid,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Method {
    Persistent,
    ByHand,
    Record,
}

impl Frame<'_> {
    fn params(&self, frame: u32) -> KernelParams {
        let angle = f64::from(frame) * 0.01;
        let light = DVec3::new(2.5 * angle.cos(), 2.5 * angle.sin(), 3.0);
        let setup = Setup::new(self.sphere, Light::Point(light)).expect("a valid light");
        KernelParams::plane_grid(&setup, 10.0, &self.floor, 0..WIDTH).expect("parameters")
    }

    /// One frame's host time.
    fn run(&self, method: Method, frame: u32) -> Duration {
        let (device, queue) = (&self.ctx.device, &self.ctx.queue);
        let params = self.params(frame);
        let start = Instant::now();
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("bench frame"),
        });
        match method {
            Method::Persistent => {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                self.group
                    .dispatch(queue, &mut pass, &params)
                    .expect("dispatch");
            }
            Method::ByHand => {
                let (uniform, bind_group) = self.hand;
                params.write_to(queue, uniform, Precision::F32);
                let mut pass = encoder.begin_compute_pass(&Default::default());
                let (x, y) = gpu::grid_workgroups(&params).expect("whole rows");
                pass.set_pipeline(self.kernel.pipeline());
                pass.set_bind_group(0, bind_group, &[]);
                pass.dispatch_workgroups(x, y, 1);
            }
            Method::Record => {
                let bindings = KernelBindings::default()
                    .with_output(Output::Irradiance, self.output.as_entire_buffer_binding());
                self.kernel
                    .record(device, &mut encoder, &params, &bindings)
                    .expect("record");
            }
        }
        queue.submit([encoder.finish()]);
        let elapsed = start.elapsed();
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("poll");
        elapsed
    }
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() -> alhazen::Result<()> {
    let (rounds, frames) = (arg("--rounds", 7), arg("--frames", 200) as u32);
    let ctx = GpuContext::new()?;
    let device = &ctx.device;
    let variant = Variant::new(ReceiverKind::PlaneGrid, &[Output::Irradiance])?;
    let kernel = Kernel::new(device, &variant)?;
    let output = gpu::output_buffer(device, &variant, Output::Irradiance, WIDTH * WIDTH);
    let bindings = KernelBindings::default()
        .with_output(Output::Irradiance, output.as_entire_buffer_binding());
    let group = kernel.bind(device, &bindings)?;
    let uniform = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("bench hand-written uniform"),
        size: kernel.bindings()[0].size,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let hand_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("bench hand-written"),
        layout: kernel.layout(),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: kernel.binding(Output::Irradiance).unwrap_or(7),
                resource: output.as_entire_binding(),
            },
        ],
    });
    let sphere = Sphere::new(DVec3::new(0.0, 0.0, 1.0), 1.0)?;
    let step = 8.0 / f64::from(WIDTH);
    let frame = Frame {
        ctx: &ctx,
        kernel: &kernel,
        group: &group,
        hand: (&uniform, &hand_group),
        output: &output,
        sphere,
        floor: PlaneGrid {
            corner: WorldPoint(DVec3::new(-4.0, -4.0, 0.0)),
            step_u: DVec3::X * step,
            step_v: DVec3::Y * step,
            width: WIDTH,
        },
    };
    let methods = [Method::Persistent, Method::ByHand, Method::Record];
    for m in methods {
        for f in 0..20 {
            frame.run(m, f);
        }
    }
    let mut per_round: Vec<Vec<Duration>> = vec![Vec::new(); methods.len()];
    for _ in 0..rounds {
        let mut times: Vec<Vec<Duration>> = vec![Vec::new(); methods.len()];
        for f in 0..frames {
            // Frame by frame, in a rotating order, so that a change in the
            // machine's load falls on all three alike.
            for k in 0..methods.len() {
                let i = (k + f as usize) % methods.len();
                times[i].push(frame.run(methods[i], f));
            }
        }
        for (i, t) in times.into_iter().enumerate() {
            per_round[i].push(median(t));
        }
    }
    println!(
        "{} ({WIDTH}×{WIDTH} plane grid, irradiance; {rounds} interleaved rounds of {frames} frames)",
        ctx.describe()
    );
    let hand = median(per_round[1].clone());
    for (m, rounds) in methods.iter().zip(&per_round) {
        let (lo, hi) = (rounds.iter().min(), rounds.iter().max());
        let mid = median(rounds.clone());
        println!(
            "{:<11} median {:>6.1} µs per frame (rounds {:.1}–{:.1}), {:.2}× by hand",
            format!("{m:?}"),
            mid.as_secs_f64() * 1e6,
            lo.map_or(0.0, |d| d.as_secs_f64() * 1e6),
            hi.map_or(0.0, |d| d.as_secs_f64() * 1e6),
            mid.as_secs_f64() / hand.as_secs_f64()
        );
    }
    Ok(())
}
