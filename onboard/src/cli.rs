//! Command-line interface. Every command takes `--config-dir` (default `config/`).

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(
    name = "terrapn-onboard",
    version,
    about = "TerraPN robot process: labels, collection, cost maps, navigation"
)]
pub struct Cli {
    /// Folder with robot.toml, camera.toml, surfaces.toml, ...
    #[arg(long, global = true, default_value = "config")]
    pub config_dir: PathBuf,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Write a top-down map and the start-pose camera frame of a scenario (all worlds when omitted).
    #[cfg(feature = "sim")]
    SimPreview(SimPreviewArgs),
    /// Measure the simulator: camera render time per frame and CPU time for 6 simulated minutes.
    #[cfg(feature = "sim")]
    SimBench(SimBenchArgs),
    /// Drive the simulated robot in a world and stream labelled samples to the trainer.
    #[cfg(feature = "sim")]
    Collect(CollectArgs),
    /// Time encoding/decoding and push hostile inputs (≥ 1 000 000 by default) through the decoders.
    BenchProtocol(BenchProtocolArgs),
    /// Compute the self-supervised labels on a real recording (BorealTC IMU CSV, or a CARMEN log).
    Labels(LabelsArgs),
    /// Time the cost network's inference (work in progress: untrained weights).
    BenchCostnet {
        #[arg(long, default_value_t = 30)]
        runs: usize,
        #[arg(long)]
        json: bool,
    },
    /// Load and validate every file of the config folder, worlds and scenarios included.
    CheckConfig,
}

#[derive(Debug, Args)]
pub struct LabelsArgs {
    /// IMU CSV: `time,wx,wy,wz,ax,ay,az` at 100 Hz (σ_PC1, σ_PC2 per window).
    #[arg(long, conflicts_with = "carmen")]
    pub imu_csv: Option<PathBuf>,
    /// Wheel speeds `time,curL,curR,velL,velR`, to judge which windows were moving.
    #[arg(long, requires = "imu_csv")]
    pub wheel_csv: Option<PathBuf>,
    /// A CARMEN log (plain or .gz) with raw odometry and scan-matched poses (d_error, θ_error).
    #[arg(long)]
    pub carmen: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct BenchProtocolArgs {
    #[arg(long, default_value_t = 1_000_000)]
    pub inputs: u64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct CollectArgs {
    #[arg(long, default_value = "config/worlds/training.toml")]
    pub world: PathBuf,
    /// Simulated minutes to collect.
    #[arg(long, default_value_t = 6.0)]
    pub minutes: f64,
    /// The trainer's endpoint (overrides zenoh/robot.json5), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    pub connect: Option<String>,
    /// Overrides link.toml's robot_id.
    #[arg(long)]
    pub robot_id: Option<String>,
    /// Zenoh session file (default <config-dir>/zenoh/robot.json5; robot-secure.json5 turns on TLS).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Spool folder (default out/spool-<robot-id>). Reusing it resumes the seq numbering.
    #[arg(long)]
    pub spool: Option<PathBuf>,
    /// Where the last good weights persist (default <spool>/weights.tpn).
    #[arg(long)]
    pub weights_file: Option<PathBuf>,
    /// Pace the simulation to the wall clock (default: as fast as it runs).
    #[arg(long)]
    pub realtime: bool,
    /// At the end, wait at most this long (s) for the trainer to ack every sample.
    #[arg(long, default_value_t = 30.0)]
    pub drain_timeout: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Seconds per maneuver (rectangle, serpentine, random; slow then fast) before the next.
    #[arg(long, default_value_t = 30.0)]
    pub maneuver_s: f64,
    /// Also append every labelled sample to this local file (length-prefixed wire messages), for
    /// offline training: `terrapn-trainer import --file FILE --store STORE`.
    #[arg(long)]
    pub samples_file: Option<PathBuf>,
    /// Write the (v, ω) coverage heat map here (PNG).
    #[arg(long)]
    pub coverage_png: Option<PathBuf>,
    /// Claim another protocol version (for testing how peers refuse each other).
    #[arg(long, hide = true, default_value_t = terrapn_protocol::PROTOCOL_VERSION)]
    pub protocol_version: u16,
}

#[derive(Debug, Args)]
pub struct SimPreviewArgs {
    /// Scenario or world file; without it, the training world and scenarios 1–5 of the config folder.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/preview")]
    pub out: PathBuf,
    /// Noise seed (the picture depends on it only through sensor noise: none is drawn).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Debug, Args)]
pub struct SimBenchArgs {
    /// Frames to render for the render-time median.
    #[arg(long, default_value_t = 200)]
    pub frames: usize,
    /// Simulated minutes for the whole-simulator measurement.
    #[arg(long, default_value_t = 6.0)]
    pub minutes: f64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}
