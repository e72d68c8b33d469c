//! Running the real binaries: ports, processes, logs and their JSON summaries.

use std::collections::BTreeSet;
use std::net::{SocketAddr, TcpListener};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, RwLock, RwLockReadGuard, RwLockWriteGuard};
use std::time::{Duration, Instant};

/// The link tests run on the repository's `config/`, which trusts the development key: the robot's
/// commands refuse it unless told (`--allow-dev-key`, or this variable). The fleet tests provision
/// their own keys instead.
pub const ALLOW_DEV_KEY: &str = "TERRAPN_ALLOW_DEV_KEY";
/// The trainer's `--signing-key` (`config/` names no signing key: it is the folder a robot gets).
pub const SIGNING_KEY: &str = "TERRAPN_SIGNING_KEY";

/// The development signing key, a test fixture outside `config/`.
pub fn dev_signing_key() -> PathBuf {
    repo_root().join("fixtures/dev-secrets/dev-trainer.key")
}

/// The development key as the trainer's signing key when the command's config folder (`--config-dir`,
/// default the repository's `config/`, or a copy of it) names none; none for a folder that names its
/// own, such as a provisioned trainer's.
fn dev_signing_key_for(args: &[&str]) -> Option<(&'static str, PathBuf)> {
    let dir = args
        .iter()
        .position(|a| *a == "--config-dir")
        .and_then(|i| args.get(i + 1))
        .map_or_else(|| repo_root().join("config"), |d| repo_root().join(d));
    let link = std::fs::read_to_string(dir.join("link.toml")).unwrap_or_default();
    let names_own = link.lines().any(|l| l.trim_start().starts_with("signing_key"));
    (!names_own).then(|| (SIGNING_KEY, dev_signing_key()))
}

/// End-to-end tests share the machine's two cores. One test binary's tests run in libtest's threads;
/// this lock decides which of them may overlap.
static MACHINE: RwLock<()> = RwLock::new(());

/// Run alone: the default, and the only choice for a test whose processes keep more than a core
/// busy, or that asserts on timing another test's robot could disturb (the control loop's rate). It waits
/// for every other test of its binary to finish, and none starts beside it.
pub fn serial() -> RwLockWriteGuard<'static, ()> {
    MACHINE.write().unwrap_or_else(|p| p.into_inner())
}

/// Run beside other light tests: for a test that mostly waits (a graph replayed at its recorded
/// pace, a link through its sleeps and timeouts), whose processes use a small share of a core and
/// whose timing checks are medians or generous bounds. Measured with `/proc/stat` over each binary
/// run alone (2-core AMD EPYC): the ROS 2 tests kept 0.03 cores busy on average over 91 s. Also for
/// a binary of two untimed tests that keep at most a core busy each (`training`, `collection_seeds`):
/// libtest's two threads give each a core. Never overlaps a `serial` test.
pub fn light() -> RwLockReadGuard<'static, ()> {
    MACHINE.read().unwrap_or_else(|p| p.into_inner())
}

/// The repository root (the tests run with the config folder from there).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A built binary of the workspace in `target/<profile>/`: beside this executable (a benchmark
/// binary) or one folder up (a test executable in `deps/`).
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("current exe");
    let here = exe.parent().expect("exe folder");
    let path = [here.join(name), here.join("..").join(name)]
        .into_iter()
        .find(|p| p.exists())
        .unwrap_or_else(|| here.join("..").join(name));
    assert!(
        path.exists(),
        "{} is not built: run the tests with `cargo test --release --workspace`",
        path.display()
    );
    path
}

/// The value after `--name` on this process's command line, parsed, or `default` (benchmarks' flags).
pub fn cli_arg(name: &str, default: u64) -> u64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A port that was free a moment ago, and never handed out before in this test process: `light`
/// tests pick ports at the same time, and two of them must not be given one port.
pub fn free_port() -> u16 {
    static HANDED_OUT: Mutex<BTreeSet<u16>> = Mutex::new(BTreeSet::new());
    let mut handed_out = HANDED_OUT.lock().unwrap_or_else(|p| p.into_inner());
    loop {
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map(|a| a.port())
            .expect("free port");
        if handed_out.insert(port) {
            return port;
        }
    }
}

pub fn addr(port: u16) -> SocketAddr {
    SocketAddr::from(([127, 0, 0, 1], port))
}

/// A running binary whose stdout and stderr go to files.
pub struct Proc {
    pub child: Child,
    pub stdout: PathBuf,
    pub stderr: PathBuf,
}

impl Proc {
    pub fn spawn(bin_name: &str, args: &[&str], logs: &Path, tag: &str) -> Proc {
        let stdout = logs.join(format!("{tag}.out"));
        let stderr = logs.join(format!("{tag}.err"));
        let child = Command::new(bin(bin_name))
            .args(args)
            .current_dir(repo_root())
            .env("RUST_LOG", "info")
            .env(ALLOW_DEV_KEY, "1")
            .envs(dev_signing_key_for(args))
            .stdout(std::fs::File::create(&stdout).expect("stdout file"))
            .stderr(std::fs::File::create(&stderr).expect("stderr file"))
            .stdin(Stdio::null())
            .spawn()
            .expect("spawn");
        Proc {
            child,
            stdout,
            stderr,
        }
    }

    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Send SIGTERM (a graceful stop).
    pub fn terminate(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
    }

    /// Wait for exit; kill and fail after `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Ok(Some(status)) = self.child.try_wait() {
                return status;
            }
            if Instant::now() > deadline {
                self.kill();
                panic!(
                    "process did not finish within {timeout:?}; stderr:\n{}",
                    self.log_tail()
                );
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    pub fn log_tail(&self) -> String {
        let log = self.log();
        let lines: Vec<&str> = log.lines().collect();
        lines[lines.len().saturating_sub(40)..].join("\n")
    }

    /// The last stdout line, parsed as JSON.
    pub fn summary(&self) -> serde_json::Value {
        let out = std::fs::read_to_string(&self.stdout).unwrap_or_default();
        let line = out.lines().rev().find(|l| l.starts_with('{')).unwrap_or("");
        serde_json::from_str(line)
            .unwrap_or_else(|e| panic!("no JSON summary ({e}) in {out:?}; stderr:\n{}", self.log_tail()))
    }

    /// Wait until the log contains `needle`.
    pub fn wait_for_log(&self, needle: &str, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if self.log().contains(needle) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        false
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            self.kill();
        }
    }
}

/// Start `terrapn-trainer serve` and wait until it listens.
/// A trainer that only stores and relays (`--no-train`): the link tests publish their own weights.
pub fn start_trainer(port: u16, store: &Path, logs: &Path, tag: &str, extra: &[&str]) -> Proc {
    let mut args = vec!["--no-train"];
    args.extend_from_slice(extra);
    start_training_trainer(port, store, logs, tag, &args)
}

/// A trainer with online training on (its default).
pub fn start_training_trainer(port: u16, store: &Path, logs: &Path, tag: &str, extra: &[&str]) -> Proc {
    let listen = format!("tcp/127.0.0.1:{port}");
    let store = store.display().to_string();
    let mut args = vec!["serve", "--listen", &listen, "--store", &store];
    args.extend_from_slice(extra);
    let p = Proc::spawn("terrapn-trainer", &args, logs, tag);
    assert!(
        p.wait_for_log("trainer listening", Duration::from_secs(20)),
        "trainer did not start:\n{}",
        p.log_tail()
    );
    p
}

/// Run one of the workspace's binaries to completion (warnings only in its log) and parse the last
/// line of its stdout as JSON; a failed run or a missing summary fails the test with its stderr.
pub fn json_command(bin_name: &str, args: &[&str]) -> serde_json::Value {
    let out = Command::new(bin(bin_name))
        .args(args)
        .current_dir(repo_root())
        .env("RUST_LOG", "warn")
        .env(ALLOW_DEV_KEY, "1")
        .envs(dev_signing_key_for(args))
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{bin_name} {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("{bin_name} {args:?}: {e}: {text}"))
}

/// `terrapn-trainer stats --json` for one robot.
pub fn store_stats(store: &Path, robot: &str) -> serde_json::Value {
    let out = Command::new(bin("terrapn-trainer"))
        .args(["stats", "--json", "--store", &store.display().to_string()])
        .current_dir(repo_root())
        .output()
        .expect("stats");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("stats output: {e}: {}", String::from_utf8_lossy(&out.stderr)));
    v.get(robot).cloned().unwrap_or(serde_json::Value::Null)
}

/// Publish a weights file through the trainer at `port`.
pub fn publish(port: u16, file: &Path, robot: &str) {
    let status = Command::new(bin("terrapn-trainer"))
        .args([
            "publish",
            "--weights",
            &file.display().to_string(),
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
            "--robot-id",
            robot,
        ])
        .current_dir(repo_root())
        .env("RUST_LOG", "warn")
        .status()
        .expect("publish");
    assert!(status.success(), "publish failed");
}

/// Signed weights files made with the development key (and tampered variants).
pub mod weights {
    use std::path::{Path, PathBuf};
    use terrapn_costnet::examples::costnet_body;
    use terrapn_protocol::{encode, NamedTensor, SignedWeights, WeightsBody, WeightsSigner};

    pub fn dev_signer() -> WeightsSigner {
        WeightsSigner::from_file(&super::dev_signing_key()).expect("dev key")
    }

    fn write(dir: &Path, name: &str, w: &SignedWeights) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, encode(w).expect("encode")).expect("write");
        path
    }

    /// A body stamped for the shipped config's fleet, valid for a day.
    pub fn body(version: u64) -> WeightsBody {
        let config =
            terrapn_core::config::ConfigSet::load(&super::repo_root().join("config")).expect("config");
        WeightsBody {
            fleet_id: config.link.fleet_id,
            not_after_unix_ms: terrapn_protocol::wire::now_unix_ms() + 86_400_000,
            ..costnet_body(version, version)
        }
    }

    pub fn good(dir: &Path, version: u64) -> PathBuf {
        write(
            dir,
            &format!("good-v{version}.tpn"),
            &dev_signer().sign(&body(version)).expect("sign"),
        )
    }

    pub fn unknown_key(dir: &Path, version: u64) -> PathBuf {
        write(
            dir,
            &format!("stranger-v{version}.tpn"),
            &WeightsSigner::generate().sign(&body(version)).expect("sign"),
        )
    }

    pub fn wrong_hash(dir: &Path, version: u64) -> PathBuf {
        let mut w = dev_signer().sign(&body(version)).expect("sign");
        let last = w.body.len() - 1;
        w.body[last] ^= 0x01;
        write(dir, &format!("badhash-v{version}.tpn"), &w)
    }

    pub fn nan(dir: &Path, version: u64) -> PathBuf {
        let mut b = body(version);
        b.tensors[0] = NamedTensor::from_values("a", &[3], &[0.0, f32::NAN, 1.0]);
        write(
            dir,
            &format!("nan-v{version}.tpn"),
            &dev_signer().sign(&b).expect("sign"),
        )
    }

    /// Signed with the trusted key, but for another fleet.
    pub fn other_fleet(dir: &Path, version: u64) -> PathBuf {
        let b = WeightsBody {
            fleet_id: "some-other-fleet".into(),
            ..body(version)
        };
        write(
            dir,
            &format!("fleet-v{version}.tpn"),
            &dev_signer().sign(&b).expect("sign"),
        )
    }

    /// Signed with the trusted key, but expired a minute ago.
    pub fn expired(dir: &Path, version: u64) -> PathBuf {
        let b = WeightsBody {
            not_after_unix_ms: terrapn_protocol::wire::now_unix_ms() - 60_000,
            ..body(version)
        };
        write(
            dir,
            &format!("expired-v{version}.tpn"),
            &dev_signer().sign(&b).expect("sign"),
        )
    }

    /// Signed with the trusted key, for `robot` only.
    pub fn for_robot(dir: &Path, version: u64, robot: &str) -> PathBuf {
        let b = WeightsBody {
            target_robot: Some(robot.into()),
            ..body(version)
        };
        write(
            dir,
            &format!("for-{robot}-v{version}.tpn"),
            &dev_signer().sign(&b).expect("sign"),
        )
    }

    pub fn other_architecture(dir: &Path, version: u64) -> PathBuf {
        let mut b = body(version);
        b.architecture = "some-other-net".into();
        write(
            dir,
            &format!("arch-v{version}.tpn"),
            &dev_signer().sign(&b).expect("sign"),
        )
    }
}

/// A copy of the shipped config folder with `edits` (file, from, to) applied; paths inside stay valid
/// because the copy keeps the folder's layout and the textures are referenced relative to it.
pub fn config_copy(edits: &[(&str, &str, &str)]) -> tempfile::TempDir {
    let tmp = tempfile::tempdir().expect("tmp");
    copy_dir(&repo_root().join("config"), tmp.path());
    // Textures are named relative to the config folder: point the copy at the repository's.
    let surfaces = tmp.path().join("surfaces.toml");
    let text = std::fs::read_to_string(&surfaces).expect("surfaces.toml");
    let assets = format!("\"{}/assets/", repo_root().display());
    std::fs::write(&surfaces, text.replace("\"../assets/", &assets)).expect("write");
    for (file, from, to) in edits {
        let path = tmp.path().join(file);
        let text = std::fs::read_to_string(&path).expect("config file");
        assert!(text.contains(from), "{file} has no `{from}`");
        std::fs::write(&path, text.replace(from, to)).expect("write");
    }
    tmp
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for entry in std::fs::read_dir(from).expect("read_dir").flatten() {
        let target = to.join(entry.file_name());
        if entry.path().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).expect("copy");
        }
    }
}

/// Collect `minutes` simulated minutes in the training world into a local samples file, then
/// import it into `store`. No trainer needed.
pub fn collected_store(config_dir: &Path, minutes: f64, dir: &Path) -> PathBuf {
    let samples = dir.join("samples.bin");
    let store = dir.join("store.sqlite");
    let status = Command::new(bin("terrapn-onboard"))
        .args([
            "--config-dir",
            &config_dir.display().to_string(),
            "collect",
            "--minutes",
            &minutes.to_string(),
        ])
        .args([
            "--samples-file",
            &samples.display().to_string(),
            "--spool",
            &dir.join("spool").display().to_string(),
        ])
        .args(["--connect", "tcp/127.0.0.1:1", "--drain-timeout", "0"])
        .current_dir(repo_root())
        .env(ALLOW_DEV_KEY, "1")
        .env("RUST_LOG", "warn")
        .stdout(std::process::Stdio::null())
        .status()
        .expect("collect");
    assert!(status.success(), "collect failed");
    let status = Command::new(bin("terrapn-trainer"))
        .args([
            "import",
            "--file",
            &samples.display().to_string(),
            "--store",
            &store.display().to_string(),
        ])
        .current_dir(repo_root())
        .status()
        .expect("import");
    assert!(status.success(), "import failed");
    store
}

/// `terrapn-trainer provision` of `robots` into `<tmp>/fleet`, the trainer (or, with `router`, a
/// site router) on tls/127.0.0.1:`port`. Returns the fleet folder.
pub fn provision_fleet(tmp: &Path, robots: &str, port: u16, router: bool) -> PathBuf {
    let dir = tmp.join("fleet");
    let endpoint = format!("tls/127.0.0.1:{port}");
    let mut cmd = Command::new(bin("terrapn-trainer"));
    cmd.current_dir(repo_root())
        .args(["provision", "--robots", robots, "--out"])
        .arg(&dir)
        .args(["--listen", &endpoint, "--connect", &endpoint]);
    if router {
        cmd.arg("--router");
    }
    let out = cmd.output().expect("provision");
    assert!(
        out.status.success(),
        "provision: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

/// Publish a weights file to `robot` with a provisioned fleet's trainer credentials (its tools'
/// session, `fleet/trainer/zenoh/client.json5`).
pub fn publish_as_fleet_trainer(fleet: &Path, file: &Path, robot: &str) {
    let out = Command::new(bin("terrapn-trainer"))
        .current_dir(repo_root())
        .arg("--config-dir")
        .arg(fleet.join("trainer"))
        .args(["publish", "--weights"])
        .arg(file)
        .args(["--robot-id", robot])
        .output()
        .expect("publish");
    assert!(
        out.status.success(),
        "publish: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `minutes` simulated minutes of the collection at `seed` into a local samples file; its samples,
/// in order.
pub fn collect_samples(
    config_dir: &Path,
    minutes: f64,
    seed: u64,
    dir: &Path,
    tag: &str,
) -> Vec<terrapn_protocol::Sample> {
    let file = dir.join(format!("{tag}.bin"));
    let out = std::process::Command::new(bin("terrapn-onboard"))
        .current_dir(repo_root())
        .arg("--config-dir")
        .arg(config_dir)
        .args([
            "collect",
            "--minutes",
            &minutes.to_string(),
            "--seed",
            &seed.to_string(),
        ])
        .args(["--connect", "tcp/127.0.0.1:1", "--drain-timeout", "0", "--spool"])
        .arg(dir.join(format!("spool-{tag}")))
        .arg("--samples-file")
        .arg(&file)
        .env("TERRAPN_ALLOW_DEV_KEY", "1")
        .env("RUST_LOG", "warn")
        .output()
        .expect("run terrapn-onboard");
    assert!(
        out.status.success(),
        "collect failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&file).expect("samples file");
    let parsed = terrapn_protocol::samples_file::read_samples_file(&bytes);
    assert!(
        parsed.bad.is_empty() && parsed.truncated_at.is_none(),
        "a damaged samples file"
    );
    parsed.batches.into_iter().flat_map(|b| b.samples).collect()
}

#[cfg(test)]
mod tests {
    use super::free_port;
    use std::collections::BTreeSet;

    /// The kernel picks a bound port at random from about 28 000: a thousand draws repeat one
    /// almost surely (the birthday bound), so this fails for a `free_port` that only asks it.
    #[test]
    fn free_port_never_hands_out_one_port_twice() {
        let ports: Vec<u16> = (0..1000).map(|_| free_port()).collect();
        let distinct: BTreeSet<u16> = ports.iter().copied().collect();
        assert_eq!(distinct.len(), ports.len());
    }
}
