//! The trainer's commands, one module per group: `serve` (the link and online training),
//! `offline` (train, eval), `store_files` (stats, import), `keys` (keygen, public-key), `publish`,
//! `fleet` (provision, add-robots, revoke, router).

mod fleet;
mod keys;
mod offline;
mod publish;
mod serve;
mod store_files;

use crate::cli::{Cli, Command};
use anyhow::Context;
use std::path::{Path, PathBuf};
use terrapn_core::config::ConfigSet;

/// The config folder and the command line's override of its signing key.
pub struct ConfigFolder {
    pub dir: PathBuf,
    pub signing_key: Option<PathBuf>,
}

impl ConfigFolder {
    /// The config folder, with `--signing-key` (relative to the working directory) over link.toml's.
    pub fn load(&self) -> anyhow::Result<ConfigSet> {
        let mut config = ConfigSet::load(&self.dir)?;
        if let Some(key) = &self.signing_key {
            let key = std::env::current_dir().context("working directory")?.join(key);
            config.link.signing_key = Some(key.display().to_string());
        }
        Ok(config)
    }
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    let ctx = ConfigFolder {
        dir: cli.config_dir,
        signing_key: cli.signing_key,
    };
    match cli.command {
        Command::Serve(args) => serve::run(&ctx, args),
        Command::Train(args) => offline::train_command(&ctx, &args),
        Command::Eval(args) => offline::eval(&ctx.dir, &args.store, &args.weights, args.all, args.json),
        Command::Stats(args) => store_files::stats(&args),
        Command::Publish(args) => publish::run(&ctx, args),
        Command::Import(args) => store_files::import(&args),
        Command::Keygen(args) => keys::keygen(&args.out),
        Command::PublicKey => keys::public_key(&ctx),
        Command::CheckConfig => terrapn_offboard::check_config(&ctx.dir),
        Command::Provision(args) => fleet::provision(&ctx.dir, args),
        Command::AddRobots(args) => fleet::add_robots(&ctx.dir, &args),
        Command::Revoke(args) => fleet::revoke(&args),
        Command::Router(args) => fleet::router(&ctx.dir, args),
    }
}

/// The tokio runtime of the commands that speak Zenoh (two workers: the 2-core workstation).
fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("tokio runtime")
}

/// Ctrl-C or SIGTERM, whichever comes first (a service manager sends SIGTERM).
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

/// A watch channel that turns true on the first stop signal.
fn stop_on_signal() -> tokio::sync::watch::Receiver<bool> {
    let (tx, rx) = tokio::sync::watch::channel(false);
    tokio::spawn(async move {
        wait_for_stop_signal().await;
        let _ = tx.send(true);
    });
    rx
}

/// A store file that must exist already (the reading commands never create one).
fn existing(store: &Path) -> anyhow::Result<&Path> {
    if !store.exists() {
        anyhow::bail!("{}: no such store", store.display());
    }
    Ok(store)
}
