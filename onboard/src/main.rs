//! `terrapn-onboard`: the robot process. The command line and the commands live in the binary, so
//! the runtime library needs no argument parser.

mod cli;
mod commands;

use clap::Parser;
use cli::{Cli, Command};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    let result = match cli.command {
        #[cfg(feature = "sim")]
        Command::Collect(args) => commands::collect::run(&cli.config_dir, args),
        Command::CheckConfig => commands::check_config::run(&cli.config_dir),
        Command::Replay(args) => commands::replay::run(&cli.config_dir, args),
        Command::Run(args) => commands::run::run(&cli.config_dir, args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
