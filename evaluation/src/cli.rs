//! `terrapn-eval`'s command line: the main job (the default), trials, benchmarks, pictures, and the
//! robot's computations on recorded datasets. Every command takes `--config-dir` (default `config/`).

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(
    name = "terrapn-eval",
    version,
    about = "TerraPN evaluation: the simulated robot driven by the robot's runtime, scored with the \
             paper's metrics against the oracle. Without a command it runs the main job, `demo`, \
             taking demo's options."
)]
pub struct Cli {
    /// Folder with robot.toml, camera.toml, surfaces.toml, ...
    #[arg(long, global = true, default_value = "config")]
    pub config_dir: PathBuf,
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The main job's options, when no command is given.
    #[command(flatten)]
    pub demo: DemoArgs,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Write a top-down map and the start-pose camera frame of a scenario (all worlds when omitted).
    SimPreview(SimPreviewArgs),
    /// Measure the simulator: camera render time per frame and CPU time for 6 simulated minutes.
    SimBench(SimBenchArgs),
    /// Drive straight over one simulated surface and print σ_PC1 windowed like `labels --imu-csv`,
    /// to compare the simulator with a real recording.
    SimVibration(SimVibrationArgs),
    /// How well perfect labels (steady drives at each sample's own speed and turn) would rank the
    /// ground within each speed bin of a collection's samples file: the ceiling of the per-bin label rank.
    LabelBound(LabelBoundArgs),
    /// Time encoding/decoding and push hostile inputs (≥ 1 000 000 by default) through the decoders.
    BenchProtocol(BenchProtocolArgs),
    /// Compute the self-supervised labels on a real recording (BorealTC IMU CSV, or a CARMEN log).
    Labels(LabelsArgs),
    /// Time the cost network's inference on a seeded untrained network (timings do not depend on the values).
    BenchCostnet {
        #[arg(long, default_value_t = 30)]
        runs: usize,
        #[arg(long)]
        json: bool,
    },
    /// The main job: trainer + simulated robot over Zenoh, online training, scenarios 1–5 with
    /// TerraPN, DWA and the oracle, and a report folder.
    Demo(DemoArgs),
    /// Drive a scenario to its goal (image → cost map → DWA → command at 10 Hz), streaming telemetry
    /// and, with a trainer connected, labelled samples.
    Run(RunArgs),
    /// Drive a scenario K times with one method and print the paper's metrics.
    Eval(EvalArgs),
    /// Generate N layouts nobody wrote (each checked drivable) and drive each once with each method:
    /// success, collisions, stuck, time; every failure's layout file and picture.
    Layouts(LayoutsArgs),
    /// Plan on every scan of a real CARMEN log toward a goal 3 m ahead: collisions, clearance, motion.
    ReplayScans(ReplayScansArgs),
    /// Perception + planning timings on ≥ 100 simulated frames from the scenarios.
    Bench(BenchArgs),
    /// Median predicted cost of every surface (trained or not) on simulated views of it.
    SurfaceCosts(SurfaceCostsArgs),
    /// Unseen ground per distance band: each novelty test's AUROC (untrained against trained
    /// surfaces), the share of views where every untrained surface costs more than every trained one,
    /// and each trained surface's cost per band.
    Novelty(NoveltyArgs),
    /// Several main jobs at seeds 1, 2, …: per scenario the min / median / max success over the
    /// jobs, the goals job by job, and every job's cost map of one frame side by side.
    Reliability(ReliabilityArgs),
    /// Learning in the field: a main job's trainer resumes, and the robot drives one scenario K
    /// times with the link on, learning from every trial (a stuck one too); per-trial figures.
    Field(FieldArgs),
    /// One camera frame → its surface cost map: a picture (costmap.png) and the per-patch costs.
    Costmap(CostmapArgs),
    /// One patch image (any size, resized to n×n) → λ (4 values) and its cost.
    Predict(PredictArgs),
}

#[derive(Debug, Args)]
pub struct FieldArgs {
    /// A main job's folder (`demo --out DIR`): its store.sqlite, checkpoint/, weights.tpn and
    /// fleet/ (copied; the folder is left as it was).
    #[arg(long)]
    pub from: PathBuf,
    /// The weights the robot starts on (default: the job's weights.tpn).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Scenario or world file to drive (it needs a [goal]).
    #[arg(long)]
    pub scenario: PathBuf,
    #[arg(long, default_value_t = 10)]
    pub trials: usize,
    /// The trainer's seed and the trials' (trial i uses seed + i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Simulated seconds before a trial counts as failed.
    #[arg(long, default_value_t = 90.0)]
    pub time_limit: f64,
    /// Patches per scenario surface scored at each trial's start.
    #[arg(long, default_value_t = 16)]
    pub views: usize,
    /// field.json, trajectories-by-trial.png, cost-by-version.png, the trainer's store and log.
    #[arg(long, default_value = "out/field")]
    pub out: PathBuf,
    /// Also print field.json's content as one line on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct CostmapArgs {
    #[arg(long)]
    pub weights: PathBuf,
    #[arg(long)]
    pub image: PathBuf,
    /// Velocity history (constant) the costs are evaluated at.
    #[arg(long, default_value_t = 0.4)]
    pub v: f64,
    #[arg(long, default_value_t = 0.0)]
    pub w: f64,
    #[arg(long, default_value = "out/costmap")]
    pub out: PathBuf,
    /// The paper's uniform baseline instead of non-uniform sampling.
    #[arg(long)]
    pub uniform: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct PredictArgs {
    #[arg(long)]
    pub weights: PathBuf,
    #[arg(long)]
    pub patch: PathBuf,
    #[arg(long, default_value_t = 0.4)]
    pub v: f64,
    #[arg(long, default_value_t = 0.0)]
    pub w: f64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct SimVibrationArgs {
    /// A surface of surfaces.toml.
    #[arg(long, default_value = "asphalt")]
    pub surface: String,
    /// Speeds to drive at (m/s), comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [0.22, 0.45])]
    pub speeds: Vec<f64>,
    /// Seconds of driving per speed (after 3 s to reach it).
    #[arg(long, default_value_t = 45.0)]
    pub seconds: f64,
    /// Yaw rate (rad/s) to drive at: 0 drives straight, anything else a circle of radius v / ω, to
    /// see what turning adds to the vibration.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub turn_rate: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct LabelBoundArgs {
    /// A samples file written by `terrapn-onboard collect --samples-file`.
    #[arg(long)]
    pub samples: PathBuf,
    /// Speeds of the steady-drive grid: v_max / N, 2 v_max / N, ..., v_max.
    #[arg(long, default_value_t = 12, value_parser = clap::value_parser!(u32).range(2..=100))]
    pub speed_steps: u32,
    /// Yaw rates of the grid: 0, ω_max / N, ..., ω_max.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub turn_steps: u32,
    /// Seconds of each steady drive (after 3 s to reach it).
    #[arg(long, default_value_t = 20.0)]
    pub seconds: f64,
    /// Speed bins over [0, v_max], as `terrapn-trainer eval` reports them.
    #[arg(long, default_value_t = 3)]
    pub speed_bins: usize,
    /// k of the hypothetical law σ ∝ v^k in `ideal_speed_law`. 1.4 is the real Husky's on asphalt
    /// (BorealTC runs at 0.22 and 0.45 m/s, `docs/simulator.md`); the simulator's own is about 3.6.
    #[arg(long, default_value_t = 1.4, value_parser = positive_f64)]
    pub speed_exponent: f64,
    /// Speed (m/s) at which `ideal_speed_law` takes each surface's simulated level.
    #[arg(long, default_value_t = 0.45, value_parser = positive_f64)]
    pub reference_speed: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long)]
    pub json: bool,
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

#[derive(Debug, Args)]
pub struct RunArgs {
    #[arg(long)]
    pub scenario: PathBuf,
    /// terrapn, dwa or oracle.
    #[arg(long, default_value = "terrapn")]
    pub method: String,
    /// Weights file; without one the robot takes the trainer's, and until then all ground costs
    /// `rolling_map.unknown_cost`.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// The trainer's endpoint, e.g. tcp/127.0.0.1:7447: telemetry, samples and live weights.
    #[arg(long)]
    pub connect: Option<String>,
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Accept a link.toml that trusts the repository's DEVELOPMENT signing key (tests, demos);
    /// without it such a link refuses to start.
    #[arg(long, env = "TERRAPN_ALLOW_DEV_KEY", value_parser = clap::builder::FalseyValueParser::new())]
    pub allow_dev_key: bool,
    #[arg(long)]
    pub robot_id: Option<String>,
    #[arg(long)]
    pub spool: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Vary the start pose by the world's start jitter, as `eval` does: `run --jitter --seed S`
    /// repeats `eval`'s trial with seed S, with its picture.
    #[arg(long)]
    pub jitter: bool,
    /// Simulated seconds before the run counts as failed.
    #[arg(long, default_value_t = 120.0)]
    pub time_limit: f64,
    #[arg(long)]
    pub realtime: bool,
    /// Draw the trajectory over the map here (PNG).
    #[arg(long)]
    pub picture: Option<PathBuf>,
    /// Record every sensor message, command and cost map here (MCAP, ROS 2 profile; about 9 MB per
    /// second of camera). `replay --log FILE` plays it back.
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    #[arg(long)]
    pub scenario: PathBuf,
    /// terrapn, dwa or oracle.
    #[arg(long)]
    pub method: String,
    #[arg(long, default_value_t = 5)]
    pub trials: usize,
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Trial i uses seed + i (noise streams and start jitter).
    #[arg(long, default_value_t = 100)]
    pub seed: u64,
    #[arg(long, default_value_t = 120.0)]
    pub time_limit: f64,
    /// Run this many trials at once (default: the CPU count).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Record each trial into this folder as `<world>-<method>-<i>.mcap` (about 9 MB per second of camera).
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct LayoutsArgs {
    #[arg(long, default_value_t = 20)]
    pub count: u32,
    /// Layouts are drawn from this seed (the same seed gives the same layouts).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Comma-separated: oracle, dwa, terrapn.
    #[arg(long, default_value = "oracle,dwa")]
    pub methods: String,
    /// TerraPN's weights (needed when terrapn is among the methods).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// A fixed time limit (s); default 30 s + 4 s per metre of the start-goal line.
    #[arg(long)]
    pub time_limit: Option<f64>,
    #[arg(long)]
    pub threads: Option<usize>,
    /// Layout files (layouts/), layouts.json, runs.jsonl (each run as it ends), and a picture of
    /// every failure (failures/).
    #[arg(long, default_value = "layouts-out")]
    pub out: PathBuf,
    /// Keep the runs in OUT/runs.jsonl (same seed, time limit, weights, config, textures and crate
    /// version; the same build is up to you) and drive only the missing ones: after a kill, or to
    /// add layouts or methods. Without it, OUT/runs.jsonl starts over (the old one kept as .old).
    #[arg(long)]
    pub resume: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ReplayScansArgs {
    /// A CARMEN log (plain or .gz), e.g. fixtures/lidar-carmen/intel-corrected.log.gz.
    #[arg(long)]
    pub carmen: PathBuf,
    /// Plan on every k-th scan only.
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    #[arg(long, default_value = "dwa")]
    pub method: String,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Frames per world (the 5 scenarios, or each generated layout).
    #[arg(long, default_value_t = 24)]
    pub frames_per_scenario: usize,
    /// Render from this many generated layouts instead of scenarios 1–5 (0: the scenarios).
    #[arg(long, default_value_t = 0)]
    pub layouts: u32,
    /// Seed the generated layouts are drawn from.
    #[arg(long, default_value_t = 1)]
    pub layout_seed: u64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ReliabilityArgs {
    /// Main jobs, at seeds 1 … N.
    #[arg(long, default_value_t = 3)]
    pub jobs: usize,
    /// Trials per scenario and method in each job.
    #[arg(long, default_value_t = 10)]
    pub trials: usize,
    /// Quick jobs (shorter collection and training); the oracle gap allowed is then 20 points.
    #[arg(long)]
    pub quick: bool,
    /// Scenarios to drive, e.g. `3,5` (default 1–5).
    #[arg(long)]
    pub scenarios: Option<String>,
    /// One folder per job (`job-seed-S/`), `reliability.json`, `costmaps-side-by-side.png`.
    #[arg(long, default_value = "out/reliability")]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct NoveltyArgs {
    #[arg(long)]
    pub weights: PathBuf,
    /// Camera frames per surface; each gives six patches, two per distance band.
    #[arg(long, default_value_t = 24)]
    pub views: usize,
    /// Constant speeds (m/s) of the velocity histories the patches are scored at.
    #[arg(long, value_delimiter = ',', default_value = "0.2,0.4,0.6")]
    pub speeds: Vec<f64>,
    /// Fit a fresh appearance mixture on this samples file (`terrapn-onboard collect
    /// --samples-file`) instead of the one the weights carry.
    #[arg(long)]
    pub fit_samples: Option<PathBuf>,
    /// With --fit-samples: the mixture's components (default: trainer.toml's).
    #[arg(long)]
    pub components: Option<usize>,
    /// Also draw the scored patches: a row per surface and distance band, unfamiliar ones framed red.
    #[arg(long)]
    pub patches_png: Option<PathBuf>,
    /// Also write the scored patches to this folder (`patches.npy`, uint8 [N, n, n, 3], and
    /// `patches.json`, each patch's surface, band, distance, view and appearance statistics), for
    /// `evaluation/scripts/novelty_limits.py`.
    #[arg(long)]
    pub patches_out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct SurfaceCostsArgs {
    #[arg(long)]
    pub weights: PathBuf,
    /// Views (patches) per surface.
    #[arg(long, default_value_t = 16)]
    pub views: usize,
    /// Constant speed of the velocity history the patches are scored at.
    #[arg(long, default_value_t = 0.4)]
    pub v: f64,
    /// Also write the scored patches as one PNG: a row per surface (named in a margin, in
    /// `surfaces.toml` order), a column per view with its cost, unfamiliar views framed in red, so a
    /// person can see what each cost was given for.
    #[arg(long)]
    pub patches_png: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Report folder (report.md, results.json, pictures, weights.tpn, store.sqlite).
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// 2 trials per scenario and method, a shorter collection and training: ≤ 5 minutes.
    #[arg(long)]
    pub quick: bool,
    /// Trials per scenario and method (default 5, or 2 with --quick).
    #[arg(long)]
    pub trials: Option<usize>,
    /// Scenarios to drive, e.g. `1,3` (default 1–5).
    #[arg(long)]
    pub scenarios: Option<String>,
    /// Simulated minutes of collection (default 6, or 4 with --quick).
    #[arg(long)]
    pub collect_minutes: Option<f64>,
    /// Wall seconds of training after the collection ends (default 150, or 45 with --quick).
    #[arg(long)]
    pub train_after_s: Option<f64>,
    /// Where the robot connects (default: straight to the trainer; a proxy's endpoint in tests,
    /// `tls/localhost:PORT` unless --plain-link).
    #[arg(long)]
    pub connect: Option<String>,
    /// Plain TCP and the repository's development key instead of a freshly provisioned fleet
    /// (mutual TLS, access control): for comparison only.
    #[arg(long)]
    pub plain_link: bool,
    /// The trainer's listen port on 127.0.0.1 (default: a free one).
    #[arg(long)]
    pub trainer_port: Option<u16>,
    /// Simulated seconds before a trial counts as failed.
    #[arg(long, default_value_t = 90.0)]
    pub time_limit: f64,
    /// The job's seed: the collection drive's (the unseen drive's is this + 1) and the trainer's
    /// (over trainer.toml's `seed`), so that jobs at different seeds are independent (default: the
    /// collection at 1, the trainer at trainer.toml's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Record the collection (`collect.mcap`) and every trial (`<world>-<method>-<i>.mcap`) into
    /// this folder. About 9 MB per simulated second of camera: the default main job writes ~50 GB.
    #[arg(long)]
    pub record: Option<PathBuf>,
}

/// A finite number above zero, for a clap argument.
fn positive_f64(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        Ok(x) => Err(format!("{x} is not a finite number above 0")),
        Err(e) => Err(format!("{s:?}: {e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_a_command_the_main_jobs_options_are_taken() {
        let cli = Cli::try_parse_from(["terrapn-eval", "--quick", "--out", "x"]).expect("parse");
        assert!(cli.command.is_none());
        assert!(cli.demo.quick);
        assert_eq!(cli.demo.out, PathBuf::from("x"));
        let cli = Cli::try_parse_from(["terrapn-eval", "--config-dir", "c", "sim-preview"]).expect("parse");
        assert!(matches!(cli.command, Some(Command::SimPreview(_))));
        assert_eq!(cli.config_dir, PathBuf::from("c"));
    }

    #[test]
    fn a_speed_exponent_must_be_a_finite_number_above_zero() {
        let parse = |k: &str| {
            Cli::try_parse_from([
                "terrapn-eval",
                "label-bound",
                "--samples",
                "f",
                "--speed-exponent",
                k,
            ])
        };
        assert!(parse("1.4").is_ok());
        for bad in ["0", "-1", "inf", "NaN", "x"] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
