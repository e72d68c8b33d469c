//! `terrapn-trainer`: the operator-workstation trainer. The command line is `cli.rs`, each command
//! in `commands/`, the trainer itself in the library (`terrapn_offboard`).

mod cli;
mod commands;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = cli::Cli::parse();
    terrapn_core::process::init_logging();
    terrapn_core::process::exit_code(commands::run(cli))
}
