//! The trainer's command line: one `Args` struct per command, laid out like the other binaries'
//! (`terrapn-onboard`, `terrapn-eval`); the commands themselves are in `commands/`.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use terrapn_protocol::PROTOCOL_VERSION;

#[derive(Debug, Parser)]
#[command(
    name = "terrapn-trainer",
    version,
    about = "TerraPN trainer: sample store, online training, signed weights"
)]
pub struct Cli {
    /// Folder with trainer.toml, link.toml, zenoh/trainer.json5, ...
    #[arg(long, global = true, default_value = "config")]
    pub config_dir: PathBuf,
    /// Sign weights with this key file, over link.toml's `signing_key` (a provisioned trainer folder
    /// names its own; `config/` names none, so the tests pass the development key here).
    #[arg(long, global = true, env = "TERRAPN_SIGNING_KEY")]
    pub signing_key: Option<PathBuf>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the trainer's side of the link: store and ack samples, serve the latest weights.
    Serve(ServeArgs),
    /// Train offline from a store and write signed weights.
    Train(TrainArgs),
    /// How well weights predict a store's held-out samples (mae, spearman_roughness, per speed bin).
    Eval(EvalArgs),
    /// Per-robot figures of a store: count, missing, duplicates, and each spool epoch.
    Stats(StatsArgs),
    /// Publish a signed weights file (.tpn) to a robot through a running trainer.
    Publish(PublishArgs),
    /// Load a local samples file written by `terrapn-onboard collect --samples-file` into a store.
    Import(ImportArgs),
    /// Generate a signing key; prints its public key for the robots' link.toml.
    Keygen(KeygenArgs),
    /// Print the public key of the configured signing key.
    PublicKey,
    /// Load and validate every config file the trainer reads.
    CheckConfig,
    /// Provision a fleet: a CA, the trainer's certificate and signing key, one certificate per
    /// robot, and a complete config folder for each (`OUT/trainer/`, `OUT/<robot>/`) with mutual-TLS
    /// Zenoh sessions and the access-control policy. Fresh secrets, 0600, never overwritten.
    Provision(ProvisionArgs),
    /// Add robots to a fleet `provision` made: certificates from its CA (`OUT/ca/ca-key.pem`),
    /// folders like the first robots', and the policy rewritten to let them in. Restart the trainer
    /// (or the site router) to apply it.
    AddRobots(AddRobotsArgs),
    /// Shut robots out of a provisioned fleet for good (a stolen or retired robot): the policy drops
    /// them, so their still-valid certificates can put and subscribe nothing, and their ids are never
    /// issued again. Restart the trainer (or the site router) to apply it.
    Revoke(RevokeArgs),
    /// Run a site's Zenoh router (`<config-dir>/zenoh/router.json5`, e.g. `OUT/router/` from
    /// `provision --router`) until SIGINT/SIGTERM.
    Router(RouterArgs),
}

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Zenoh endpoint to listen on (overrides zenoh/trainer.json5), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    pub listen: Option<String>,
    #[arg(long, default_value = "out/store.sqlite")]
    pub store: PathBuf,
    /// Zenoh session file (default <config-dir>/zenoh/trainer.json5; trainer-secure.json5 turns on TLS).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// Claim another protocol version (for testing how peers refuse each other).
    #[arg(long, hide = true, default_value_t = PROTOCOL_VERSION)]
    pub protocol_version: u16,
    /// Only store and relay: no online training.
    #[arg(long)]
    pub no_train: bool,
    /// Checkpoint folder (default: <store>.checkpoint next to the store). Resumed from on start.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// The training's seed (split, replay draws, initial network), over trainer.toml's `seed`:
    /// independent jobs need independent trainers.
    #[arg(long)]
    pub seed: Option<u64>,
}

#[derive(Debug, Args)]
pub struct TrainArgs {
    #[arg(long)]
    pub store: PathBuf,
    #[arg(long)]
    pub out: PathBuf,
    /// Optimiser steps.
    #[arg(long, default_value_t = 1500)]
    pub steps: u64,
    /// Resume from / write to this checkpoint folder.
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
    /// Sign the weights for this robot only (they are refused by every other robot); default:
    /// the whole fleet.
    #[arg(long)]
    pub for_robot: Option<String>,
    /// Print a JSON summary (steps, losses, timings) on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    #[arg(long)]
    pub store: PathBuf,
    #[arg(long)]
    pub weights: PathBuf,
    /// Evaluate every sample, not only the validation split.
    #[arg(long)]
    pub all: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct StatsArgs {
    #[arg(long)]
    pub store: PathBuf,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct PublishArgs {
    #[arg(long)]
    pub weights: PathBuf,
    /// The trainer's endpoint (default: from zenoh/trainer.json5's listen endpoint).
    #[arg(long)]
    pub connect: Option<String>,
    #[arg(long)]
    pub robot_id: Option<String>,
    /// Zenoh session file of the publishing client (default <config-dir>/zenoh/client.json5 where
    /// provisioned, else zenoh/robot.json5).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ImportArgs {
    #[arg(long)]
    pub file: PathBuf,
    #[arg(long)]
    pub store: PathBuf,
}

#[derive(Debug, Args)]
pub struct KeygenArgs {
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct ProvisionArgs {
    /// Robot ids, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub robots: Vec<String>,
    #[arg(long)]
    pub out: std::path::PathBuf,
    #[arg(long, default_value = "fleet")]
    pub fleet: String,
    /// The trainer's host names and IP addresses robots reach it by (its certificate's names).
    #[arg(long, value_delimiter = ',', default_value = "localhost,127.0.0.1")]
    pub trainer_hosts: Vec<String>,
    #[arg(long, default_value = "tls/0.0.0.0:7448")]
    pub listen: String,
    #[arg(long, default_value = "tls/localhost:7448")]
    pub connect: String,
    /// A site router between robots and trainer (`OUT/router/`, run with `router`): the policy is
    /// enforced there and the trainer is one of its clients.
    #[arg(long)]
    pub router: bool,
}

#[derive(Debug, Args)]
pub struct AddRobotsArgs {
    /// Robot ids, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub robots: Vec<String>,
    /// The fleet folder (`provision --out`).
    #[arg(long)]
    pub out: std::path::PathBuf,
}

#[derive(Debug, Args)]
pub struct RevokeArgs {
    /// Robot ids, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    pub robots: Vec<String>,
    /// The fleet folder (`provision --out`).
    #[arg(long)]
    pub out: std::path::PathBuf,
}

#[derive(Debug, Args)]
pub struct RouterArgs {
    /// Listen endpoint (overrides the session file's).
    #[arg(long)]
    pub listen: Option<String>,
}
