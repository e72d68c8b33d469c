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
    /// Load and validate every file of the config folder, worlds and scenarios included.
    CheckConfig,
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
