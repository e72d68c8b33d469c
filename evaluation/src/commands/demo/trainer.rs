//! The trainer as its own process: found (or built under cargo) beside this binary, started on a
//! free localhost port, checked for an early exit, stopped with SIGTERM so it checkpoints.

use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The trainer process; stopped (SIGTERM, so it checkpoints) when dropped.
pub struct TrainerProcess(Child);

impl Drop for TrainerProcess {
    fn drop(&mut self) {
        // SAFETY: kill(2) with a pid we own; a stale pid at worst returns an error.
        unsafe {
            libc::kill(self.0.id() as i32, libc::SIGTERM);
        }
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(15) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl TrainerProcess {
    /// An error with the end of the trainer's log if it has exited (a bad config, a port in use):
    /// the main job must not collect for minutes into a link nobody listens on.
    pub fn ensure_running(&mut self, log: &Path) -> anyhow::Result<()> {
        match self.0.try_wait() {
            Ok(Some(status)) => {
                let text = std::fs::read_to_string(log).unwrap_or_default();
                let tail: Vec<&str> = text.lines().rev().take(5).collect();
                anyhow::bail!(
                    "the trainer exited ({status}); the end of {}:\n{}",
                    log.display(),
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n")
                )
            }
            Ok(None) => Ok(()),
            Err(e) => anyhow::bail!("checking the trainer process: {e}"),
        }
    }
}

/// `terrapn-trainer` beside this binary; built first when run under cargo and missing.
pub fn trainer_binary() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("locating this binary")?;
    let path = exe.with_file_name("terrapn-trainer");
    if let Ok(cargo) = std::env::var("CARGO") {
        eprintln!("[demo] building terrapn-trainer (cargo build --release -p terrapn-offboard) ...");
        let mut build = Command::new(cargo);
        for name in running_package_vars(std::env::vars_os().map(|(k, _)| k)) {
            build.env_remove(name);
        }
        let status = build
            .args([
                "build",
                "--release",
                "-p",
                "terrapn-offboard",
                "--bin",
                "terrapn-trainer",
            ])
            .status()
            .context("running cargo to build the trainer")?;
        if !status.success() {
            anyhow::bail!("building terrapn-trainer failed");
        }
    }
    if !path.exists() {
        anyhow::bail!(
            "{} not found: build it with `cargo build --release -p terrapn-offboard`",
            path.display()
        );
    }
    Ok(path)
}

/// The variables `cargo run` sets for the package it runs (this one): a nested `cargo build` must not
/// see them. Build scripts such as ring's ask to rerun when `CARGO_MANIFEST_DIR`, `CARGO_PKG_NAME` or
/// `OUT_DIR` change, and cargo compares them in its own environment: with this package's values in
/// it, the trainer's build rebuilt ring, rustls and zenoh (1 min 43 s on 2 cores), and the next
/// plain `cargo` command rebuilt them back. Cargo's own settings (`CARGO_HOME`, `CARGO_TARGET_DIR`,
/// `CARGO_PROFILE_*`, ...) stay.
fn running_package_vars(names: impl Iterator<Item = std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    const EXACT: [&str; 6] = [
        "CARGO_CRATE_NAME",
        "CARGO_BIN_NAME",
        "CARGO_PRIMARY_PACKAGE",
        "CARGO_RUSTC_CURRENT_DIR",
        "CARGO_MANIFEST_LINKS",
        "OUT_DIR",
    ];
    names
        .filter(|name| {
            name.to_str().is_some_and(|n| {
                n.starts_with("CARGO_PKG_") || n.starts_with("CARGO_MANIFEST_") || EXACT.contains(&n)
            })
        })
        .collect()
}

/// `terrapn-trainer --config-dir <config_dir> <args>`, run to its end: its stdout, or an error with
/// the end of its stderr. Run after [`start`], which found (or built) the trainer beside this binary.
pub fn run_trainer(config_dir: &Path, args: &[&std::ffi::OsStr]) -> anyhow::Result<Vec<u8>> {
    let trainer_bin = std::env::current_exe()
        .context("locating this binary")?
        .with_file_name("terrapn-trainer");
    let out = Command::new(&trainer_bin)
        .arg("--config-dir")
        .arg(config_dir)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .with_context(|| format!("running {}", trainer_bin.display()))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = err.lines().rev().take(3).collect();
        anyhow::bail!(
            "terrapn-trainer {} failed ({}): {}",
            args.first()
                .map_or(String::new(), |a| a.to_string_lossy().into_owned()),
            out.status,
            tail.into_iter().rev().collect::<Vec<_>>().join(" / ")
        );
    }
    Ok(out.stdout)
}

/// `terrapn-trainer eval --json` of `weights` on `store`, verified with the trusted keys of
/// `config_dir`: on its held-out samples, or on every sample with `all` (a store the trainer never
/// saw).
pub fn eval_figures(
    config_dir: &Path,
    store: &Path,
    weights: &Path,
    all: bool,
) -> anyhow::Result<serde_json::Value> {
    let mut args: Vec<&std::ffi::OsStr> = vec!["eval".as_ref(), "--json".as_ref(), "--store".as_ref()];
    args.extend([store.as_os_str(), "--weights".as_ref(), weights.as_os_str()]);
    if all {
        args.push("--all".as_ref());
    }
    let stdout = run_trainer(config_dir, &args)?;
    serde_json::from_slice(&stdout).context("terrapn-trainer eval printed no JSON")
}

pub fn free_port() -> anyhow::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

/// Start `terrapn-trainer serve` listening on `listen`, its store and checkpoint in `out`, its log in
/// `out/trainer.log`, `seed` (when given) over trainer.toml's; an error (with the log's end) if it
/// exits at once.
pub fn start(
    config_dir: &Path,
    signing_key: Option<&Path>,
    out: &Path,
    listen: &str,
    seed: Option<u64>,
) -> anyhow::Result<TrainerProcess> {
    let trainer_bin = trainer_binary()?;
    let log = std::fs::File::create(out.join("trainer.log")).context("trainer.log")?;
    eprintln!(
        "[demo] trainer: {} serve --listen {listen} (log: {}/trainer.log)",
        trainer_bin.display(),
        out.display()
    );
    let mut command = Command::new(&trainer_bin);
    command.arg("--config-dir").arg(config_dir);
    if let Some(key) = signing_key {
        command.arg("--signing-key").arg(key);
    }
    command
        .args(["serve", "--listen", listen, "--store"])
        .arg(out.join("store.sqlite"))
        .arg("--checkpoint")
        .arg(out.join("checkpoint"));
    if let Some(seed) = seed {
        command.args(["--seed", &seed.to_string()]);
    }
    let child = command
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .context("starting the trainer")?;
    let mut trainer = TrainerProcess(child);
    // A trainer that cannot start (bad config, port taken) exits at once.
    std::thread::sleep(Duration::from_millis(1500));
    trainer.ensure_running(&out.join("trainer.log"))?;
    Ok(trainer)
}

#[cfg(test)]
mod tests {
    use super::running_package_vars;

    #[test]
    fn a_nested_build_drops_the_running_packages_variables_and_keeps_cargos_settings() {
        let kept = [
            "CARGO",
            "CARGO_HOME",
            "CARGO_TARGET_DIR",
            "CARGO_PROFILE_RELEASE_DEBUG",
            "PATH",
            "LD_LIBRARY_PATH",
        ];
        let running_package = [
            "CARGO_MANIFEST_DIR",
            "CARGO_MANIFEST_PATH",
            "CARGO_PKG_NAME",
            "CARGO_PKG_VERSION_MAJOR",
            "CARGO_CRATE_NAME",
            "CARGO_BIN_NAME",
            "OUT_DIR",
        ];
        let env = kept.iter().chain(&running_package);
        let dropped = running_package_vars(env.map(std::ffi::OsString::from));
        let dropped: Vec<&str> = dropped.iter().filter_map(|n| n.to_str()).collect();
        assert_eq!(dropped, running_package);
    }
}
