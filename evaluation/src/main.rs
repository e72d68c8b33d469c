//! `terrapn-eval`: the main job (without a command), trials, benchmarks and pictures in the
//! simulator, and the robot's computations on recorded datasets. The command line and the commands
//! live in the binary; the library holds what they share.

mod cli;
mod commands;

use clap::Parser;
use cli::{Cli, Command};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    terrapn_core::process::init_logging();
    let dir = &cli.config_dir;
    let Some(command) = cli.command else {
        return terrapn_core::process::exit_code(commands::demo::run(dir, cli.demo));
    };
    let result = match command {
        Command::SimPreview(args) => commands::sim_preview::run(dir, args),
        Command::SimBench(args) => commands::sim_bench::run(dir, args),
        Command::SimVibration(args) => commands::sim_vibration::run(dir, args),
        Command::LabelBound(args) => commands::label_bound::run(dir, args),
        Command::BenchProtocol(args) => commands::bench_protocol::run(args),
        Command::Labels(args) => commands::labels::run(dir, args),
        Command::BenchCostnet { runs, json } => commands::bench_costnet::run(json, runs),
        Command::Demo(args) => commands::demo::run(dir, args),
        Command::Run(args) => commands::drive::run(dir, args),
        Command::Eval(args) => commands::drive::eval(dir, args),
        Command::Layouts(args) => commands::layouts::run(dir, args),
        Command::ReplayScans(args) => commands::replay_scans::run(dir, args),
        Command::Bench(args) => commands::bench::run(dir, args),
        Command::SurfaceCosts(args) => commands::surface_costs::run(dir, args),
        Command::Novelty(args) => commands::novelty::run(dir, args),
        Command::Reliability(args) => commands::reliability::run(dir, args),
        Command::Field(args) => commands::field::run(dir, args),
        Command::Costmap(args) => commands::costmap::costmap(dir, args),
        Command::Predict(args) => commands::costmap::predict(dir, args),
    };
    terrapn_core::process::exit_code(result)
}
