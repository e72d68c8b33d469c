//! The robot binary's command line. Every command takes `--config-dir` (default `config/`).

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(
    name = "terrapn-onboard",
    version,
    about = "TerraPN robot process: the control loop (cost maps, DWA, labels, samples to the trainer, \
             live weights from it) on a ROS 2 graph or a recorded log, and data collection on a robot; \
             built with `--features sim`, also collecting data in the simulator. The evaluation and \
             the main job are `terrapn-eval`."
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
    /// Drive the collection's maneuvers and stream labelled samples to the trainer: on a robot
    /// (--source ros2) inside the operator's --area, else (built with --features sim) in a
    /// simulated world.
    Collect(CollectArgs),
    /// Load and validate every file of the config folder, worlds and scenarios included.
    CheckConfig,
    /// Run the robot's runtime on a recorded log (MCAP): the recorded sensors in, the commands
    /// compared with the recorded ones; with --connect it streams samples and takes live weights.
    Replay(ReplayArgs),
    /// Drive the robot to a goal on a live ROS 2 graph (rmw_zenoh's wire format; topics, frames,
    /// domain and distro from ros2.toml): sensors in, cmd_vel and the terrain cost map out.
    Run(RunArgs),
    /// Listen to the robot's inputs on the ROS 2 graph for a few seconds and say, per input, what
    /// was heard and what is wrong, each with its fix; exit status 1 when the robot could not drive.
    Doctor(DoctorArgs),
}

#[derive(Debug, Args)]
pub struct DoctorArgs {
    #[arg(long, value_enum)]
    pub source: SourceKind,
    /// The Zenoh router of the ROS 2 graph (default from the session file: tcp/localhost:7447).
    #[arg(long)]
    pub connect: Option<String>,
    /// Zenoh session file for the ROS 2 graph (default <config-dir>/zenoh/ros2.json5).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// How long to listen (s).
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// The planner the robot will run: terrapn needs the camera (so does any run that labels,
    /// with --trainer or --teleop); dwa without a trainer does not.
    #[arg(long, default_value = "terrapn")]
    pub method: String,
    #[arg(long)]
    pub json: bool,
}

/// Where the robot's sensor data comes from in `run`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SourceKind {
    /// A ROS 2 graph over Zenoh (rmw_zenoh).
    Ros2,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    #[arg(long, value_enum)]
    pub source: SourceKind,
    /// The Zenoh router of the ROS 2 graph (default from the session file: tcp/localhost:7447).
    #[arg(long)]
    pub connect: Option<String>,
    /// Zenoh session file for the ROS 2 graph (default <config-dir>/zenoh/ros2.json5).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Goal X,Y in the odometry frame (m); /goal_pose re-targets it.
    #[arg(
        long,
        required_unless_present = "teleop",
        conflicts_with = "teleop",
        allow_hyphen_values = true
    )]
    pub goal: Option<String>,
    /// A person drives (teaching by driving): the robot publishes no /cmd_vel at all, and labels,
    /// maps and streams what it is driven over, taking live weights as they come.
    #[arg(long)]
    pub teleop: bool,
    /// terrapn (surface-aware, needs the camera and a cost model) or dwa (obstacles only).
    #[arg(long, default_value = "terrapn")]
    pub method: String,
    /// Weights file; without one the robot takes the trainer's (--trainer) or has no cost model.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// The trainer's endpoint: stream labelled samples and take live weights (link.toml's link).
    #[arg(long)]
    pub trainer: Option<String>,
    /// Zenoh session file for the trainer link (default <config-dir>/zenoh/robot.json5).
    #[arg(long)]
    pub trainer_zenoh_config: Option<PathBuf>,
    /// Spool folder (default <link.toml state_dir>/spool-<robot-id>).
    #[arg(long)]
    pub spool: Option<PathBuf>,
    /// Stop after this many seconds (default: at the goal, or on SIGINT/SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Before driving, run the bring-up check (`doctor`) for this many seconds and refuse to start
    /// on a problem that blocks driving, printing its fix. Off (0) by default: a robot started
    /// before its drivers would be refused.
    #[arg(long, default_value_t = 0.0)]
    pub check: f64,
    /// Accept a link.toml that trusts the repository's DEVELOPMENT signing key (tests, demos);
    /// without it such a link refuses to start.
    #[arg(long, env = "TERRAPN_ALLOW_DEV_KEY", value_parser = clap::builder::FalseyValueParser::new())]
    pub allow_dev_key: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct CollectArgs {
    /// Collect on a robot on a ROS 2 graph (needs --area); without it, in the simulator.
    #[arg(long, value_enum, requires = "area")]
    pub source: Option<SourceKind>,
    /// The polygon to collect in, in the odometry frame: "x1,y1;x2,y2;x3,y3;..." (m, corners in
    /// order round the edge, closed from the last to the first). The footprint never leaves it.
    #[arg(long, requires = "source", allow_hyphen_values = true)]
    pub area: Option<String>,
    /// With --source ros2: the operator's name for the surface in the area, kept with each sample
    /// for the trainer's reports (never a training input).
    #[arg(long, requires = "source")]
    pub label_surface: Option<String>,
    /// The trainer's endpoint, e.g. tcp/127.0.0.1:7447 (overrides the trainer session file).
    #[arg(long)]
    pub trainer: Option<String>,
    /// Zenoh session file for the trainer link (default <config-dir>/zenoh/robot.json5;
    /// robot-secure.json5 turns on TLS).
    #[arg(long)]
    pub trainer_zenoh_config: Option<PathBuf>,
    /// With --source ros2, before driving, run the bring-up check (`doctor`) for this many seconds
    /// and refuse to start on a problem that blocks driving (0: no check).
    #[arg(long, default_value_t = 0.0, requires = "source")]
    pub check: f64,
    /// The world to drive in (default <config-dir>/worlds/training.toml).
    #[arg(long, conflicts_with = "source")]
    pub world: Option<PathBuf>,
    /// Minutes to collect (on the robot's clock: the simulator's in the simulator, /clock's with
    /// use_sim_time).
    #[arg(long, default_value_t = 6.0)]
    pub minutes: f64,
    /// With --source ros2: the Zenoh router of the ROS 2 graph, as in `run`. In the simulator: the
    /// trainer's endpoint (the same as --trainer).
    #[arg(long)]
    pub connect: Option<String>,
    /// Overrides link.toml's robot_id.
    #[arg(long)]
    pub robot_id: Option<String>,
    /// With --source ros2: the Zenoh session file for the ROS 2 graph (default
    /// <config-dir>/zenoh/ros2.json5), as in `run`. In the simulator: the trainer's (the same as
    /// --trainer-zenoh-config).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Spool folder (default <link.toml state_dir>/spool-<robot-id>). Reusing it resumes the seq numbering.
    #[arg(long)]
    pub spool: Option<PathBuf>,
    /// Where the last good weights persist (default <spool>/weights.tpn).
    #[arg(long)]
    pub weights_file: Option<PathBuf>,
    /// Pace the simulation to the wall clock (default: as fast as it runs).
    #[arg(long, conflicts_with = "source")]
    pub realtime: bool,
    /// At the end, wait at most this long (s) for the trainer to ack every sample.
    #[arg(long, default_value_t = 30.0)]
    pub drain_timeout: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Seconds per maneuver (rectangle, serpentine, random; slow then fast) before the next.
    #[arg(long, default_value_t = 30.0)]
    pub maneuver_s: f64,
    /// Transit speeds as fractions of v_max, each held for 1.5 m in turn (0.75,0.25,0.5: every
    /// surface crossed gets every speed); each in [0.05, 1]. In the simulator only (its tour of
    /// the world's surfaces; on a robot the operator moves it to the next surface).
    #[arg(long, value_delimiter = ',', default_value = "0.75", value_parser = transit_speed, conflicts_with = "source")]
    pub transit_speeds: Vec<f64>,
    /// Record the collection's sensors and commands here (MCAP, about 9 MB per second of camera).
    /// In the simulator only: on a robot, record the graph with `ros2 bag record -s mcap`.
    #[arg(long, conflicts_with = "source")]
    pub record: Option<PathBuf>,
    /// Also append every labelled sample to this local file (length-prefixed wire messages), for
    /// offline training: `terrapn-trainer import --file FILE --store STORE`. In the simulator only.
    #[arg(long, conflicts_with = "source")]
    pub samples_file: Option<PathBuf>,
    /// Write the (v, ω) coverage heat map here (PNG).
    #[arg(long)]
    pub coverage_png: Option<PathBuf>,
    /// Claim another protocol version (for testing how peers refuse each other).
    #[arg(long, hide = true, default_value_t = terrapn_protocol::PROTOCOL_VERSION)]
    pub protocol_version: u16,
    /// Accept a link.toml that trusts the repository's DEVELOPMENT signing key (tests, demos);
    /// without it such a link refuses to start.
    #[arg(long, env = "TERRAPN_ALLOW_DEV_KEY", value_parser = clap::builder::FalseyValueParser::new())]
    pub allow_dev_key: bool,
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// A log written with `--record` (or a ROS 2 MCAP bag with the same topics).
    #[arg(long)]
    pub log: PathBuf,
    /// Weights file; without one the robot takes the trainer's (--connect) or has no cost model.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// terrapn or dwa (default: the log's own method).
    #[arg(long)]
    pub method: Option<String>,
    /// Goal X,Y in the odometry frame (default: the log's own goal).
    #[arg(long)]
    pub goal: Option<String>,
    /// The trainer's endpoint, e.g. tcp/127.0.0.1:7447: telemetry, samples and live weights.
    #[arg(long)]
    pub connect: Option<String>,
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Play the log at its recorded pace (the wall clock) instead of as fast as it reads: the
    /// trainer then has the time it had, and late cycles and overruns count as on the robot.
    #[arg(long)]
    pub realtime: bool,
    /// Spool folder (default <link.toml state_dir>/spool-<robot-id>-replay).
    #[arg(long)]
    pub spool: Option<PathBuf>,
    /// Accept a link.toml that trusts the repository's DEVELOPMENT signing key (tests, demos);
    /// without it such a link refuses to start.
    #[arg(long, env = "TERRAPN_ALLOW_DEV_KEY", value_parser = clap::builder::FalseyValueParser::new())]
    pub allow_dev_key: bool,
    #[arg(long)]
    pub json: bool,
}

/// One `--transit-speeds` entry: a fraction of v_max in the driver's range.
fn transit_speed(s: &str) -> Result<f64, String> {
    let (lo, hi) = terrapn_robot::TRANSIT_SPEED_RANGE;
    let f: f64 = s
        .trim()
        .parse()
        .map_err(|e| format!("--transit-speeds: {s:?} is not a number ({e})"))?;
    if !(lo..=hi).contains(&f) {
        return Err(format!(
            "--transit-speeds: {f} is outside [{lo}, {hi}] (fractions of robot.toml's v_max)"
        ));
    }
    Ok(f)
}
