//! Simulator benchmark: real rendering and real physics, timed by thread CPU time.

use super::{median, thread_cpu_seconds};
use crate::cli::SimBenchArgs;
use std::path::Path;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::geometry::Pose2;
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

pub fn run(config_dir: &Path, args: SimBenchArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let mut render_ms = time_renders(config_dir, &config, args.frames)?;
    let frames = render_ms.len();
    let render_median = median(&mut render_ms);
    let render_p90 = render_ms[(frames * 9 / 10).min(frames - 1)];
    let total = args.minutes * 60.0;
    let (cpu, counts) = drive_every_sensor(config_dir, &config, total)?;
    let result = BenchResult {
        frames,
        render_median,
        render_p90,
        total,
        cpu,
        counts,
    };
    if args.json {
        result.print_json();
    } else {
        result.print_text();
    }
    Ok(())
}

/// Render time: `frames` spread over every scenario, at poses along each start → goal line (so
/// every surface and obstacle kind is in view somewhere); the CPU milliseconds of each frame.
fn time_renders(config_dir: &Path, config: &ConfigSet, frames: usize) -> anyhow::Result<Vec<f64>> {
    let mut render_ms = Vec::with_capacity(frames);
    let worlds = terrapn_core::config::ConfigSet::shipped_worlds(config_dir);
    let per_world = frames.div_ceil(worlds.len()).max(1);
    for file in &worlds {
        let world = WorldConfig::load(file, &config.surfaces)?;
        let s = world.start;
        let (gx, gy) = world.goal.map_or((s.x + 10.0, s.y), |g| (g.x, g.y));
        for k in 0..per_world {
            let f = k as f64 / per_world as f64;
            let pose = Pose2::new(
                s.x + f * (gx - s.x),
                s.y + f * (gy - s.y),
                (gy - s.y).atan2(gx - s.x) + 0.6 * (f * 7.0).sin(),
            );
            let sim = Simulator::new(
                config,
                &world,
                SimOptions {
                    start: Some(pose),
                    render_camera: false,
                    ..Default::default()
                },
            )?;
            let t0 = thread_cpu_seconds();
            let img = sim.render_camera();
            render_ms.push((thread_cpu_seconds() - t0) * 1e3);
            std::hint::black_box(img);
        }
    }
    Ok(render_ms)
}

/// Whole simulator: every sensor, camera frames included, while driving a varied pattern for
/// `total` simulated seconds; the CPU seconds it took and the readings of each kind (imu, wheel
/// odometry, lidar odometry, scans, camera frames).
fn drive_every_sensor(
    config_dir: &Path,
    config: &ConfigSet,
    total: f64,
) -> anyhow::Result<(f64, [usize; 5])> {
    let world = WorldConfig::load(&ConfigSet::training_world(config_dir), &config.surfaces)?;
    let mut sim = Simulator::new(
        config,
        &world,
        SimOptions {
            seed: 1,
            ..Default::default()
        },
    )?;
    let mut events = Vec::new();
    let mut counts = [0usize; 5];
    let t0 = thread_cpu_seconds();
    while sim.time() < total {
        let t = sim.time();
        sim.set_command(0.3 + 0.25 * (t * 0.21).sin(), 0.6 * (t * 0.13).sin());
        sim.step(&mut events);
        for e in events.drain(..) {
            let k = match e {
                SensorEvent::Imu(_) => 0,
                SensorEvent::WheelOdometry(_) => 1,
                SensorEvent::LidarOdometry(_) => 2,
                SensorEvent::Scan(_) => 3,
                SensorEvent::Camera(_) => 4,
                // The simulator produces no goals.
                SensorEvent::Goal(_) => continue,
            };
            counts[k] += 1;
        }
    }
    Ok((thread_cpu_seconds() - t0, counts))
}

/// Both measurements, gathered so the text and JSON outputs are written from one place.
struct BenchResult {
    frames: usize,
    render_median: f64,
    render_p90: f64,
    total: f64,
    cpu: f64,
    /// Readings of each kind: imu, wheel odometry, lidar odometry, scans, camera frames.
    counts: [usize; 5],
}

impl BenchResult {
    /// One JSON object, for scripts that track the numbers.
    fn print_json(&self) {
        let Self {
            frames,
            render_median,
            render_p90,
            total,
            cpu,
            counts,
        } = *self;
        println!(
            "{}",
            serde_json::json!({
                "render_frames": frames,
                "render_ms_median": render_med_round(render_median),
                "render_ms_p90": render_med_round(render_p90),
                "simulated_s": total,
                "cpu_s": (cpu * 100.0).round() / 100.0,
                "realtime_factor": (total / cpu * 10.0).round() / 10.0,
                "readings": { "imu": counts[0], "wheel_odometry": counts[1], "lidar_odometry": counts[2], "scans": counts[3], "camera_frames": counts[4] },
            })
        );
    }

    /// Two lines for a person: the render times, then the whole simulator's.
    fn print_text(&self) {
        let Self {
            frames,
            render_median,
            render_p90,
            total,
            cpu,
            counts,
        } = *self;
        println!("camera render over {frames} frames: median {render_median:.2} ms, p90 {render_p90:.2} ms (one core, thread CPU time)");
        println!(
            "{total:.0} simulated s with every sensor: {cpu:.2} s CPU ({:.1}× real time); imu {} wheel {} lidar-odom {} scans {} frames {}",
            total / cpu,
            counts[0],
            counts[1],
            counts[2],
            counts[3],
            counts[4]
        );
    }
}

fn render_med_round(ms: f64) -> f64 {
    (ms * 100.0).round() / 100.0
}
