//! `terrapn-eval sim-vibration`: what the simulated robot feels driving straight (or on a circle,
//! `--turn-rate`) over one surface, windowed exactly as `labels --imu-csv` windows a real recording,
//! so the two can be compared.

use crate::cli::SimVibrationArgs;
use std::path::Path;
use terrapn_core::config::{parse_toml, ConfigSet, WorldConfig};
use terrapn_core::stats::{log_log_slope, median};
use terrapn_robot::{high_pass, high_pass_width};
use terrapn_robot::{principal_variances, ImuVector};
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

/// One steady drive over one surface: `speed` (m/s) at `turn_rate` (rad/s) for `seconds` after 3 s
/// to reach it.
pub struct SteadyDrive<'a> {
    pub surface: &'a str,
    pub speed: f64,
    pub turn_rate: f64,
    pub seconds: f64,
    pub seed: u64,
}

/// Largest circle radius (m) a steady drive fits in its world.
pub const MAX_TURN_RADIUS: f64 = 4.5;

/// The IMU readings of a steady drive, as `[ax, ay, az, wx, wy, wz]`.
pub fn imu_at(config: &ConfigSet, drive: &SteadyDrive) -> anyhow::Result<Vec<ImuVector>> {
    let (surface, seconds, seed, speed) = (drive.surface, drive.seconds, drive.seed, drive.speed);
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
    sim.set_command(speed, drive.turn_rate);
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

/// σ_PC1 of each label window of `imu` after the labels' high-pass, as the labeller computes it.
pub fn vibration_pc1(config: &ConfigSet, imu: &[ImuVector]) -> Vec<f64> {
    let width = high_pass_width(config.sensors.imu.rate_hz, config.labels.vibration_highpass_hz);
    high_pass(imu, width)
        .chunks_exact(config.labels.imu_window as usize)
        .map(|w| principal_variances(w).0)
        .collect()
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
    let mut out = Vec::new();
    for &speed in &args.speeds {
        check_circle_fits(args.turn_rate, speed)?;
        out.push(speed_figures(&config, &args, speed)?);
    }
    // The exponent of the medians against speed, to set beside a real recording's
    // (`terrapn-eval labels --imu-csv --wheel-csv`).
    let speed_exponent = log_log_slope(
        &out.iter().map(|f| f.speed).collect::<Vec<_>>(),
        &out.iter().map(|f| f.median_pc1_vibration).collect::<Vec<_>>(),
    );
    if args.json {
        let json = serde_json::json!({
            "surface": args.surface,
            "turn_rate": args.turn_rate,
            "speeds": out,
            "speed_exponent": speed_exponent,
        });
        println!("{}", serde_json::to_string(&json)?);
        return Ok(());
    }
    print_text(&config, &args, &out, speed_exponent);
    Ok(())
}

/// Refuses a circle at `speed` that would not fit the flat world (it is 10 m wide).
fn check_circle_fits(turn_rate: f64, speed: f64) -> anyhow::Result<()> {
    if turn_rate != 0.0 && speed / turn_rate.abs() > MAX_TURN_RADIUS {
        anyhow::bail!(
            "--turn-rate {}: a circle of radius {:.1} m at {speed} m/s leaves the 10 m wide world (radius ≤ {MAX_TURN_RADIUS} m)",
            turn_rate,
            speed / turn_rate.abs()
        );
    }
    Ok(())
}

/// One steady drive at `speed` over the chosen surface, and the medians of its label windows:
/// σ_PC1 raw and after the labels' high-pass, and each channel's variance.
fn speed_figures(config: &ConfigSet, args: &SimVibrationArgs, speed: f64) -> anyhow::Result<SpeedFigures> {
    let window = config.labels.imu_window as usize;
    let drive = SteadyDrive {
        surface: &args.surface,
        speed,
        turn_rate: args.turn_rate,
        seconds: args.seconds,
        seed: args.seed,
    };
    let imu = imu_at(config, &drive)?;
    let mut raw: Vec<f64> = imu
        .chunks_exact(window)
        .map(|w| principal_variances(w).0)
        .collect();
    let mut filtered = vibration_pc1(config, &imu);
    let median_channel_variance = median_channel_variances(&imu, window);
    Ok(SpeedFigures {
        speed,
        windows: raw.len(),
        median_pc1_raw: median(&mut raw),
        median_pc1_vibration: median(&mut filtered),
        median_channel_variance,
    })
}

/// Each raw channel's median over the windows of its per-window variance: which axis the surface
/// shakes, to set beside a real recording's.
fn median_channel_variances(imu: &[ImuVector], window: usize) -> [f64; 6] {
    std::array::from_fn(|c| {
        let mut v: Vec<f64> = imu
            .chunks_exact(window)
            .map(|w| {
                let m = w.iter().map(|s| s[c]).sum::<f64>() / w.len() as f64;
                w.iter().map(|s| (s[c] - m).powi(2)).sum::<f64>() / w.len() as f64
            })
            .collect();
        median(&mut v)
    })
}

/// The figures for a person: a line per speed, then the speed exponent when there is one.
fn print_text(
    config: &ConfigSet,
    args: &SimVibrationArgs,
    out: &[SpeedFigures],
    speed_exponent: Option<f64>,
) {
    let window = config.labels.imu_window as usize;
    println!(
        "{} at yaw rate {} rad/s (windows of {window} IMU samples, high-pass {} Hz):",
        args.surface, args.turn_rate, config.labels.vibration_highpass_hz
    );
    for f in out {
        let c = f.median_channel_variance;
        println!(
            "  {:.2} m/s: {} windows, median σ_PC1 raw {:.4}, vibration {:.4}; channel variances ax {:.4} ay {:.4} az {:.4} wx {:.5} wy {:.5} wz {:.5}",
            f.speed, f.windows, f.median_pc1_raw, f.median_pc1_vibration, c[0], c[1], c[2], c[3], c[4], c[5]
        );
    }
    if let Some(k) = speed_exponent {
        println!("  median σ_PC1 (vibration) ∝ v^{k:.2} over these speeds");
    }
}
