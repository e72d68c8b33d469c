//! `terrapn-trainer`: the operator-workstation trainer.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(
    name = "terrapn-trainer",
    version,
    about = "TerraPN trainer: sample store, online training, signed weights"
)]
struct Cli {
    /// Folder with trainer.toml, perception.toml, zenoh/trainer.json5, ...
    #[arg(long, global = true, default_value = "config")]
    config_dir: PathBuf,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Load and validate every config file the trainer reads.
    CheckConfig,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::CheckConfig => terrapn_offboard::check_config(&cli.config_dir),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
