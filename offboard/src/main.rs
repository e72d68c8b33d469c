//! `terrapn-trainer`: the operator-workstation trainer.

use anyhow::Context;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::time::Duration;
use terrapn_core::config::ConfigSet;
use terrapn_offboard::commands;
use terrapn_offboard::serve::{self, ServeOptions};
use terrapn_offboard::store::Store;
use terrapn_offboard::training::issuer::WeightsIssuer;
use terrapn_offboard::training::online::OnlineOptions;
use terrapn_protocol::{TrustedKeys, WeightsSigner, PROTOCOL_VERSION};

#[derive(Debug, Parser)]
#[command(
    name = "terrapn-trainer",
    version,
    about = "TerraPN trainer: sample store, online training, signed weights"
)]
struct Cli {
    /// Folder with trainer.toml, link.toml, zenoh/trainer.json5, ...
    #[arg(long, global = true, default_value = "config")]
    config_dir: PathBuf,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the trainer's side of the link: store and ack samples, serve the latest weights.
    Serve {
        /// Zenoh endpoint to listen on (overrides zenoh/trainer.json5), e.g. tcp/127.0.0.1:7447.
        #[arg(long)]
        listen: Option<String>,
        #[arg(long, default_value = "out/store.sqlite")]
        store: PathBuf,
        /// Zenoh session file (default <config-dir>/zenoh/trainer.json5; trainer-secure.json5 turns on TLS).
        #[arg(long)]
        zenoh_config: Option<PathBuf>,
        /// Claim another protocol version (for testing how peers refuse each other).
        #[arg(long, hide = true, default_value_t = PROTOCOL_VERSION)]
        protocol_version: u16,
        /// Only store and relay: no online training.
        #[arg(long)]
        no_train: bool,
        /// Checkpoint folder (default: <store>.checkpoint next to the store). Resumed from on start.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// The training's seed (split, replay draws, initial network), over trainer.toml's `seed`:
        /// independent jobs need independent trainers.
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Train offline from a store and write signed weights.
    Train {
        #[arg(long)]
        store: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Optimiser steps.
        #[arg(long, default_value_t = 1500)]
        steps: u64,
        /// Resume from / write to this checkpoint folder.
        #[arg(long)]
        checkpoint: Option<PathBuf>,
        /// Sign the weights for this robot only (they are refused by every other robot); default:
        /// the whole fleet.
        #[arg(long)]
        for_robot: Option<String>,
        /// Print a JSON summary (steps, losses, timings) on stdout.
        #[arg(long)]
        json: bool,
    },
    /// How well weights predict a store's held-out samples (mae, spearman_roughness, per speed bin).
    Eval {
        #[arg(long)]
        store: PathBuf,
        #[arg(long)]
        weights: PathBuf,
        /// Evaluate every sample, not only the validation split.
        #[arg(long)]
        all: bool,
        #[arg(long)]
        json: bool,
    },
    /// Per-robot figures of a store: count, missing, duplicates, and each spool epoch.
    Stats {
        #[arg(long)]
        store: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// Publish a signed weights file (.tpn) to a robot through a running trainer.
    Publish {
        #[arg(long)]
        weights: PathBuf,
        /// The trainer's endpoint (default: from zenoh/trainer.json5's listen endpoint).
        #[arg(long)]
        connect: Option<String>,
        #[arg(long)]
        robot_id: Option<String>,
        /// Zenoh session file of the publishing client (default <config-dir>/zenoh/client.json5 where
        /// provisioned, else zenoh/robot.json5).
        #[arg(long)]
        zenoh_config: Option<PathBuf>,
    },
    /// Load a local samples file written by `terrapn-onboard collect --samples-file` into a store.
    Import {
        #[arg(long)]
        file: PathBuf,
        #[arg(long)]
        store: PathBuf,
    },
    /// Generate a signing key; prints its public key for the robots' link.toml.
    Keygen {
        #[arg(long)]
        out: PathBuf,
    },
    /// Print the public key of the configured signing key.
    PublicKey,
    /// Load and validate every config file the trainer reads.
    CheckConfig,
    /// Provision a fleet: a CA, the trainer's certificate and signing key, one certificate per
    /// robot, and a complete config folder for each (`OUT/trainer/`, `OUT/<robot>/`) with mutual-TLS
    /// Zenoh sessions and the access-control policy. Fresh secrets, 0600, never overwritten.
    Provision {
        /// Robot ids, comma-separated.
        #[arg(long, value_delimiter = ',', required = true)]
        robots: Vec<String>,
        #[arg(long)]
        out: std::path::PathBuf,
        #[arg(long, default_value = "fleet")]
        fleet: String,
        /// The trainer's host names and IP addresses robots reach it by (its certificate's names).
        #[arg(long, value_delimiter = ',', default_value = "localhost,127.0.0.1")]
        trainer_hosts: Vec<String>,
        #[arg(long, default_value = "tls/0.0.0.0:7448")]
        listen: String,
        #[arg(long, default_value = "tls/localhost:7448")]
        connect: String,
        /// A site router between robots and trainer (`OUT/router/`, run with `router`): the policy is
        /// enforced there and the trainer is one of its clients.
        #[arg(long)]
        router: bool,
    },
    /// Add robots to a fleet `provision` made: certificates from its CA (`OUT/ca/ca-key.pem`),
    /// folders like the first robots', and the policy rewritten to let them in. Restart the trainer
    /// (or the site router) to apply it.
    AddRobots {
        /// Robot ids, comma-separated.
        #[arg(long, value_delimiter = ',', required = true)]
        robots: Vec<String>,
        /// The fleet folder (`provision --out`).
        #[arg(long)]
        out: std::path::PathBuf,
    },
    /// Shut robots out of a provisioned fleet for good (a stolen or retired robot): the policy drops
    /// them, so their still-valid certificates can put and subscribe nothing, and their ids are never
    /// issued again. Restart the trainer (or the site router) to apply it.
    Revoke {
        /// Robot ids, comma-separated.
        #[arg(long, value_delimiter = ',', required = true)]
        robots: Vec<String>,
        /// The fleet folder (`provision --out`).
        #[arg(long)]
        out: std::path::PathBuf,
    },
    /// Run a site's Zenoh router (`<config-dir>/zenoh/router.json5`, e.g. `OUT/router/` from
    /// `provision --router`) until SIGINT/SIGTERM.
    Router {
        /// Listen endpoint (overrides the session file's).
        #[arg(long)]
        listen: Option<String>,
    },
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    match run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("tokio runtime")
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let dir = &cli.config_dir;
    match cli.command {
        Command::Serve {
            listen,
            store,
            zenoh_config,
            protocol_version,
            no_train,
            checkpoint,
            seed,
        } => {
            let mut config = ConfigSet::load(dir)?;
            if let Some(seed) = seed {
                config.trainer.seed = seed;
            }
            let trusted = TrustedKeys::from_hex(&config.link.trusted_keys)?;
            let training = if no_train {
                None
            } else {
                Some(OnlineOptions {
                    checkpoint_dir: checkpoint.unwrap_or_else(|| default_checkpoint(&store)),
                    store: store.clone(),
                    config: config.trainer.clone(),
                    velocity_scale: commands::velocity_scale(&config),
                    issuer: WeightsIssuer::from_config(dir, &config)?,
                    protocol_version,
                })
            };
            let opts = ServeOptions {
                zenoh_config: zenoh_config.unwrap_or_else(|| dir.join("zenoh/trainer.json5")),
                listen,
                store,
                trusted,
                fleet_id: config.link.fleet_id.clone(),
                protocol_version,
                heartbeat_period: Duration::from_secs_f64(config.link.heartbeat_period_s),
                max_robots: config.trainer.max_robots as usize,
                max_samples_per_robot: config.trainer.max_samples_per_robot,
                training,
            };
            let rt = runtime()?;
            rt.block_on(async {
                let (tx, rx) = tokio::sync::watch::channel(false);
                tokio::spawn(async move {
                    wait_for_stop_signal().await;
                    let _ = tx.send(true);
                });
                serve::run(opts, rx).await
            })
        }
        Command::Train {
            store,
            out,
            steps,
            checkpoint,
            for_robot,
            json,
        } => commands::train(
            dir,
            &commands::TrainRequest {
                store: &store,
                out: &out,
                steps,
                checkpoint: checkpoint.as_deref(),
                target_robot: for_robot.as_deref(),
                json,
            },
        ),
        Command::Eval {
            store,
            weights,
            all,
            json,
        } => commands::eval(dir, &store, &weights, all, json),
        Command::Stats { store, json } => {
            if !store.exists() {
                anyhow::bail!("{}: no such store", store.display());
            }
            let stats = Store::open(&store)?.stats()?;
            if json {
                let map: serde_json::Map<String, serde_json::Value> = stats
                    .iter()
                    .map(|(id, s)| (id.clone(), serde_json::to_value(s).unwrap_or_default()))
                    .collect();
                println!("{}", serde_json::Value::Object(map));
            } else {
                for (id, s) in stats {
                    println!(
                        "{id}: {} samples in {} epochs, {} missing, {} duplicates",
                        s.count,
                        s.epochs.len(),
                        s.missing,
                        s.duplicates
                    );
                    for e in &s.epochs {
                        println!(
                            "  epoch {}: {} samples, seq {}..={}, {} missing, contiguous {}",
                            e.epoch, e.count, e.min_seq, e.max_seq, e.missing, e.contiguous
                        );
                    }
                }
            }
            Ok(())
        }
        Command::Publish {
            weights,
            connect,
            robot_id,
            zenoh_config,
        } => {
            let config = ConfigSet::load(dir)?;
            let bytes =
                terrapn_protocol::wire::read_message_file(&weights, terrapn_protocol::wire::Kind::Weights)
                    .with_context(|| format!("reading {}", weights.display()))?;
            let robot = robot_id.unwrap_or(config.link.robot_id);
            let connect = connect.or_else(|| listen_endpoint(&dir.join("zenoh/trainer.json5")));
            // A provisioned trainer folder has its tools' own client session (its certificate).
            let file = zenoh_config.unwrap_or_else(|| {
                let tools = dir.join("zenoh/client.json5");
                if tools.exists() {
                    tools
                } else {
                    dir.join("zenoh/robot.json5")
                }
            });
            runtime()?.block_on(serve::publish(&file, connect.as_deref(), &robot, bytes))?;
            println!("published {} to {robot}", weights.display());
            Ok(())
        }
        Command::Import { file, store } => {
            let bytes = std::fs::read(&file).with_context(|| format!("reading {}", file.display()))?;
            let mut store = Store::open(&store)?;
            let read = terrapn_protocol::samples_file::read_samples_file(&bytes);
            let mut stored = 0u64;
            for batch in &read.batches {
                store.insert_batch(batch)?;
                stored += batch.samples.len() as u64;
            }
            for (at, e) in &read.bad {
                eprintln!("{}: record at byte {at}: {e}", file.display());
            }
            if let Some(at) = read.truncated_at {
                eprintln!("{}: truncated record at byte {at}: stopping", file.display());
            }
            let bad = read.bad.len();
            println!(
                "imported {stored} samples ({bad} bad records) from {}",
                file.display()
            );
            Ok(())
        }
        Command::Keygen { out } => {
            let signer = WeightsSigner::generate();
            write_secret(
                &out,
                &format!(
                    "# TerraPN weights signing key. Keep it secret.\n{}\n",
                    signer.secret_hex()
                ),
            )?;
            println!("{}", signer.public_hex());
            Ok(())
        }
        Command::PublicKey => {
            let config = ConfigSet::load(dir)?;
            let signer = WeightsSigner::from_file(&config.link.signing_key_path(dir)?)?;
            println!("{}", signer.public_hex());
            Ok(())
        }
        Command::CheckConfig => terrapn_offboard::check_config(dir),
        Command::Router { listen } => runtime()?.block_on(async {
            let (tx, rx) = tokio::sync::watch::channel(false);
            tokio::spawn(async move {
                wait_for_stop_signal().await;
                let _ = tx.send(true);
            });
            terrapn_offboard::router::run(&dir.join("zenoh/router.json5"), listen.as_deref(), rx).await
        }),
        Command::Provision {
            robots,
            out,
            fleet,
            trainer_hosts,
            listen,
            connect,
            router,
        } => {
            let p = terrapn_offboard::provision::provision(&terrapn_offboard::provision::FleetSpec {
                fleet,
                robots,
                out,
                base_config: dir.to_path_buf(),
                trainer_hosts,
                listen,
                connect,
                router,
            })?;
            println!("{}", serde_json::to_string_pretty(&p)?);
            Ok(())
        }
        Command::AddRobots { robots, out } => {
            let added = terrapn_offboard::provision::amend::add_robots(&out, dir, &robots)?;
            println!("{}", serde_json::json!({ "added": added }));
            eprintln!("restart the trainer (or the site router) to apply the new policy");
            Ok(())
        }
        Command::Revoke { robots, out } => {
            terrapn_offboard::provision::amend::revoke(&out, &robots)?;
            println!("{}", serde_json::json!({ "revoked": robots }));
            eprintln!("restart the trainer (or the site router) to apply the new policy");
            Ok(())
        }
    }
}

fn default_checkpoint(store: &std::path::Path) -> PathBuf {
    let mut name = store.file_name().unwrap_or_default().to_os_string();
    name.push(".checkpoint");
    store.with_file_name(name)
}

/// The first listen endpoint of a trainer session file, to connect a publisher to.
fn listen_endpoint(file: &std::path::Path) -> Option<String> {
    let config = zenoh::Config::from_file(file).ok()?;
    let v = config.get_json("listen/endpoints").ok()?;
    let eps: Vec<String> = serde_json::from_str(&v).ok()?;
    eps.into_iter().next()
}

async fn wait_for_stop_signal() {
    use tokio::signal::unix::{signal, SignalKind};
    match signal(SignalKind::terminate()) {
        Ok(mut term) => {
            tokio::select! { _ = tokio::signal::ctrl_c() => {}, _ = term.recv() => {} }
        }
        Err(_) => {
            let _ = tokio::signal::ctrl_c().await;
        }
    }
}

/// Create `path` readable by its owner only (0600, whatever the umask), refusing to overwrite one.
fn write_secret(path: &std::path::Path, text: &str) -> anyhow::Result<()> {
    terrapn_core::durable::write_secret(path, text.as_bytes()).with_context(|| {
        format!(
            "creating {} (an existing key is never overwritten)",
            path.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn a_secret_is_owner_only_and_never_overwritten() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("trainer.key");
        write_secret(&path, "secret\n").expect("write");
        let mode = std::fs::metadata(&path).expect("meta").permissions().mode() & 0o777;
        assert_eq!(mode, 0o600, "mode {mode:o}");
        assert!(write_secret(&path, "other\n").is_err());
        assert_eq!(std::fs::read_to_string(&path).expect("read"), "secret\n");
    }
}
