//! `terrapn-eval sim-vibration`: what the simulated robot feels driving straight (or on a circle,
//! `--turn-rate`) over one surface, windowed exactly as `labels --imu-csv` windows a real recording,
//! so the two can be compared.

use crate::cli::SimVibrationArgs;
use std::path::Path;
use terrapn_core::config::{parse_toml, ConfigSet, WorldConfig};
use terrapn_core::stats::median;
use terrapn_onboard::labels::pca::{principal_variances, ImuVector};
use terrapn_onboard::labels::vibration::{high_pass, high_pass_width};
use terrapn_sim::{SensorEvent, SimOptions, Simulator};

#[derive(Debug, serde::Serialize)]
struct SpeedFigures {
    speed: f64,
    windows: usize,
    median_pc1_raw: f64,
    median_pc1_vibration: f64,
    /// Median per-window variance of ax, ay, az, wx, wy, wz (raw).
    median_channel_variance: [f64; 6],
}

/// A world of one surface, large enough to drive straight for `seconds` at `speed` (a circle fits
/// in its width when its radius is under 5 m).
fn flat_world(surface: &str, length: f64) -> anyhow::Result<WorldConfig> {
    let text = format!(
        "name = \"vibration-{surface}\"\ndefault_surface = \"{surface}\"\nbounds = {{ min_x = -5.0, min_y = -5.0, max_x = {:.1}, max_y = 5.0 }}\nstart = {{ x = 0.0, y = 0.0, theta_deg = 0.0 }}\n",
        length + 5.0
    );
    Ok(parse_toml(&text, Path::new("sim-vibration.toml"))?)
}

fn imu_at(config: &ConfigSet, args: &SimVibrationArgs, speed: f64) -> anyhow::Result<Vec<ImuVector>> {
    let (surface, seconds, seed) = (args.surface.as_str(), args.seconds, args.seed);
    let world = flat_world(surface, speed * (seconds + 5.0) + 5.0)?;
    let mut sim = Simulator::new(
        config,
        &world,
        SimOptions {
            seed,
            render_camera: false,
            ..Default::default()
        },
    )?;
    sim.set_command(speed, args.turn_rate);
    let mut events = Vec::new();
    sim.run_for(3.0, &mut events);
    events.clear();
    sim.run_for(seconds, &mut events);
    Ok(events
        .into_iter()
        .filter_map(|e| match e {
            SensorEvent::Imu(i) => Some([
                i.accel[0], i.accel[1], i.accel[2], i.gyro[0], i.gyro[1], i.gyro[2],
            ]),
            _ => None,
        })
        .collect())
}

pub fn run(config_dir: &Path, args: SimVibrationArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    if config.surfaces.find(&args.surface).is_none() {
        anyhow::bail!(
            "--surface {}: not in surfaces.toml (one of {:?})",
            args.surface,
            config.surfaces.names()
        );
    }
    let window = config.labels.imu_window as usize;
    let width = high_pass_width(config.sensors.imu.rate_hz, config.labels.vibration_highpass_hz);
    let mut out = Vec::new();
    for &speed in &args.speeds {
        if args.turn_rate != 0.0 && speed / args.turn_rate.abs() > 4.5 {
            anyhow::bail!(
                "--turn-rate {}: a circle of radius {:.1} m at {speed} m/s leaves the 10 m wide world (radius ≤ 4.5 m)",
                args.turn_rate,
                speed / args.turn_rate.abs()
            );
        }
        let imu = imu_at(&config, &args, speed)?;
        let vibration = high_pass(&imu, width);
        let mut raw: Vec<f64> = imu
            .chunks_exact(window)
            .map(|w| principal_variances(w).0)
            .collect();
        let mut filtered: Vec<f64> = vibration
            .chunks_exact(window)
            .map(|w| principal_variances(w).0)
            .collect();
        let median_channel_variance = std::array::from_fn(|c| {
            let mut v: Vec<f64> = imu
                .chunks_exact(window)
                .map(|w| {
                    let m = w.iter().map(|s| s[c]).sum::<f64>() / w.len() as f64;
                    w.iter().map(|s| (s[c] - m).powi(2)).sum::<f64>() / w.len() as f64
                })
                .collect();
            median(&mut v)
        });
        out.push(SpeedFigures {
            speed,
            windows: raw.len(),
            median_pc1_raw: median(&mut raw),
            median_pc1_vibration: median(&mut filtered),
            median_channel_variance,
        });
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string(
                &serde_json::json!({ "surface": args.surface, "turn_rate": args.turn_rate, "speeds": out })
            )?
        );
        return Ok(());
    }
    println!(
        "{} at yaw rate {} rad/s (windows of {window} IMU samples, high-pass {} Hz):",
        args.surface, args.turn_rate, config.labels.vibration_highpass_hz
    );
    for f in &out {
        let c = f.median_channel_variance;
        println!(
            "  {:.2} m/s: {} windows, median σ_PC1 raw {:.4}, vibration {:.4}; channel variances ax {:.4} ay {:.4} az {:.4} wx {:.5} wy {:.5} wz {:.5}",
            f.speed, f.windows, f.median_pc1_raw, f.median_pc1_vibration, c[0], c[1], c[2], c[3], c[4], c[5]
        );
    }
    Ok(())
}
