//! `terrapn-onboard`: the robot process.

use clap::Parser;
use terrapn_onboard::cli::{Cli, Command};
use terrapn_onboard::commands;

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let Some(command) = cli.command else {
        #[cfg(feature = "sim")]
        return finish(commands::demo::run(&cli.config_dir, cli.demo));
        #[cfg(not(feature = "sim"))]
        {
            eprintln!("error: a command is required (see --help)");
            return std::process::ExitCode::FAILURE;
        }
    };
    let result = match command {
        #[cfg(feature = "sim")]
        Command::SimPreview(args) => commands::sim_preview::run(&cli.config_dir, args),
        #[cfg(feature = "sim")]
        Command::SimBench(args) => commands::sim_bench::run(&cli.config_dir, args),
        #[cfg(feature = "sim")]
        Command::SimVibration(args) => commands::sim_vibration::run(&cli.config_dir, args),
        #[cfg(feature = "sim")]
        Command::Collect(args) => commands::collect::run(&cli.config_dir, args),
        Command::BenchProtocol(args) => commands::bench_protocol::run(args),
        Command::Labels(args) => commands::labels::run(&cli.config_dir, args),
        Command::BenchCostnet { runs, json } => commands::bench_costnet::run(json, runs),
        Command::CheckConfig => commands::check_config::run(&cli.config_dir),
        #[cfg(feature = "sim")]
        Command::Demo(args) => commands::demo::run(&cli.config_dir, args),
        #[cfg(feature = "sim")]
        Command::Run(args) => commands::drive::run(&cli.config_dir, args),
        #[cfg(feature = "sim")]
        Command::Eval(args) => commands::drive::eval(&cli.config_dir, args),
        Command::ReplayScans(args) => commands::replay_scans::run(&cli.config_dir, args),
        Command::Replay(args) => commands::replay::run(&cli.config_dir, args),
        #[cfg(feature = "sim")]
        Command::Bench(args) => commands::bench::run(&cli.config_dir, args),
        #[cfg(feature = "sim")]
        Command::SurfaceCosts(args) => commands::surface_costs::run(&cli.config_dir, args),
        Command::Costmap(args) => commands::costmap::costmap(&cli.config_dir, args),
        Command::Predict(args) => commands::costmap::predict(&cli.config_dir, args),
    };
    finish(result)
}

fn finish(result: anyhow::Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
