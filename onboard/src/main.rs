//! `terrapn-onboard`: the robot process. The command line and the commands live in the binary, so
//! the runtime library needs no argument parser.

mod cli;
mod commands;

use clap::Parser;
use cli::{Cli, Command};

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    terrapn_core::process::init_logging();
    let result = match cli.command {
        Command::Collect(args) => commands::collect::run(&cli.config_dir, args),
        Command::CheckConfig => commands::check_config::run(&cli.config_dir),
        Command::Replay(args) => commands::replay::run(&cli.config_dir, args),
        Command::Run(args) => commands::run::run(&cli.config_dir, args),
        Command::Doctor(args) => commands::doctor::run(&cli.config_dir, args),
    };
    terrapn_core::process::exit_code(result)
}
