//! Fleet benchmark (issue 16): samples per second into the trainer from several robots meeting it at
//! a site router, against one robot connected straight to the trainer, measured in the same run on
//! the same machine. Both are provisioned fleets (mutual TLS, the access-control policy: at the
//! router, or at the trainer). The router and the trainer (`terrapn-trainer router`, `serve
//! --no-train`) run as their own processes, as deployed; the robots' links run in this process.
//! (All in one process, zenoh's shared runtime let the router's blocked forwarding starve the
//! trainer's reads until the 5 s congestion timeout closed the transport: an artefact, not the
//! deployment.) Everything is on loopback and shares the machine's cores: the figure is what the
//! software path allows, not a network's.
//!
//! Build the workspace's binaries first (`cargo build --release --workspace --bins`).
//!
//!     cargo run --release -p terrapn-tests --bin fleet-bench -- [--samples N] [--robots K] [--reps R] [--batch-max B] [--keep]
//!
//! Each robot appends N samples of 50×50 patches as fast as it can; the time runs until every robot's
//! spool is acked. Prints medians over R repetitions and their ratio as JSON.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use terrapn_core::stats::median;
use terrapn_offboard::provision::{provision, FleetSpec, Provisioned};
use terrapn_onboard::link::spool::Spool;
use terrapn_onboard::link::{Link, LinkOptions};
use terrapn_protocol::examples::sample_batch;
use terrapn_protocol::{TrustedKeys, PROTOCOL_VERSION};
use terrapn_tests::harness::Proc;

use terrapn_tests::harness::cli_arg as arg;

fn main() -> anyhow::Result<()> {
    // The link's and trainer's warnings (resends, refusals) on stderr; RUST_LOG for more.
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let samples = arg("--samples", 10_000);
    let robots = arg("--robots", 3).clamp(1, 64) as usize;
    let reps = arg("--reps", 3).max(1);
    let keep = std::env::args().any(|a| a == "--keep");
    let root = terrapn_tests::harness::repo_root();
    let (mut direct, mut routed) = (Vec::new(), Vec::new());
    for rep in 0..reps {
        let tmp = tempfile::tempdir()?;
        direct.push(measure(&root, &tmp.path().join("direct"), 1, samples, false)?);
        routed.push(measure(&root, &tmp.path().join("router"), robots, samples, true)?);
        if keep {
            eprintln!("[fleet-bench] logs and stores kept in {}", tmp.keep().display());
        }
        eprintln!(
            "[fleet-bench] rep {}: direct {:.0} samples/s, {robots} robots through the router {:.0} samples/s",
            rep + 1,
            direct[direct.len() - 1],
            routed[routed.len() - 1]
        );
    }
    let (d, r) = (median(&mut direct.clone()), median(&mut routed.clone()));
    println!(
        "{}",
        serde_json::json!({
            "samples_per_robot": samples,
            "robots_through_router": robots,
            "repetitions": reps,
            "direct_one_robot_samples_per_s": direct.iter().map(|x| x.round()).collect::<Vec<_>>(),
            "router_samples_per_s": routed.iter().map(|x| x.round()).collect::<Vec<_>>(),
            "direct_one_robot_median": d.round(),
            "router_median": r.round(),
            "router_over_direct": (r / d * 1000.0).round() / 1000.0,
        })
    );
    Ok(())
}

/// One measurement: a fresh fleet of `robots`, each appending `samples`; samples/s until all acked.
fn measure(root: &Path, dir: &Path, robots: usize, samples: u64, router: bool) -> anyhow::Result<f64> {
    std::fs::create_dir_all(dir)?;
    let port = terrapn_tests::harness::free_port();
    let endpoint = format!("tls/127.0.0.1:{port}");
    let ids: Vec<String> = (1..=robots).map(|i| format!("r{i}")).collect();
    let fleet = provision(&FleetSpec {
        fleet: "bench".into(),
        robots: ids.clone(),
        out: dir.join("fleet"),
        base_config: root.join("config"),
        trainer_hosts: vec!["127.0.0.1".into()],
        listen: endpoint.clone(),
        connect: endpoint.clone(),
        router,
    })?;
    let (mut router_proc, mut trainer) = start_infrastructure(&fleet, dir, &endpoint, router)?;
    let links = fleet
        .robot_dirs
        .iter()
        .map(|(id, robot_dir)| start_link(&fleet, id, robot_dir, dir))
        .collect::<anyhow::Result<Vec<Link>>>()?;
    let deadline = Instant::now() + Duration::from_secs(20);
    while !links.iter().all(Link::connected) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let t0 = Instant::now();
    let unacked: u64 = std::thread::scope(|s| {
        let handles: Vec<_> = links
            .iter()
            .zip(&ids)
            .map(|(link, id)| s.spawn(move || feed(link, id, samples)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or(Ok(samples)))
            .sum::<anyhow::Result<u64>>()
    })?;
    let seconds = t0.elapsed().as_secs_f64();
    let fast: u64 = links.iter().map(|l| l.stats.fast_resends()).sum();
    eprintln!("[fleet-bench] {robots} robot(s), router {router}: {fast} fast resends");
    for link in links {
        link.shutdown();
    }
    trainer.terminate();
    trainer.wait(Duration::from_secs(30));
    if let Some(r) = router_proc.as_mut() {
        r.terminate();
        r.wait(Duration::from_secs(30));
    }
    anyhow::ensure!(unacked == 0, "{unacked} samples unacked after 300 s");
    Ok((samples * robots as u64) as f64 / seconds)
}

/// Append `samples` to the robot's spool and wait for them to be acked; returns how many were not.
fn feed(link: &Link, id: &str, samples: u64) -> anyhow::Result<u64> {
    let template = sample_batch(id, 1, 1, 50).samples.remove(0);
    for _ in 0..samples {
        link.spool
            .lock()
            .map_err(|_| anyhow::anyhow!("spool lock"))?
            .append(template.clone())?;
    }
    Ok(link.drain(Duration::from_secs(300)))
}

/// The site router (with `router`) and the trainer, each its own process; returns once both listen
/// (or the trainer has connected to the router).
fn start_infrastructure(
    fleet: &Provisioned,
    dir: &Path,
    endpoint: &str,
    router: bool,
) -> anyhow::Result<(Option<Proc>, Proc)> {
    let router_proc = if router {
        let config = dir.join("fleet/router").display().to_string();
        let p = Proc::spawn(
            "terrapn-trainer",
            &["--config-dir", &config, "router"],
            dir,
            "router",
        );
        anyhow::ensure!(
            p.wait_for_log("router listening", Duration::from_secs(20)),
            "the router did not start:\n{}",
            p.log_tail()
        );
        Some(p)
    } else {
        None
    };
    let config = fleet.trainer_dir.display().to_string();
    let store = dir.join("store.sqlite").display().to_string();
    let mut args = vec!["--config-dir", &config, "serve", "--no-train", "--store", &store];
    // Through a router the trainer is its client; direct, it listens itself.
    if !router {
        args.extend(["--listen", endpoint]);
    }
    let trainer = Proc::spawn("terrapn-trainer", &args, dir, "trainer");
    anyhow::ensure!(
        trainer.wait_for_log("trainer listening", Duration::from_secs(20)),
        "the trainer did not start:\n{}",
        trainer.log_tail()
    );
    Ok((router_proc, trainer))
}

fn start_link(fleet: &Provisioned, id: &str, robot_dir: &Path, dir: &Path) -> anyhow::Result<Link> {
    let spool = Spool::open(&dir.join(format!("spool-{id}")), 10_000_000, 1 << 34)?;
    // Samples per batch; the window stays 8 batches whatever the batch size.
    let batch_max = arg("--batch-max", 64).clamp(1, 4096);
    Link::start(
        LinkOptions {
            robot_id: id.into(),
            fleet_id: "bench".into(),
            zenoh_config: robot_dir.join("zenoh/robot.json5"),
            connect: None,
            trusted: TrustedKeys::from_hex(std::slice::from_ref(&fleet.trainer_public_key))?,
            weights_file: PathBuf::from(dir).join(format!("weights-{id}.tpn")),
            batch_max: batch_max as usize,
            window: 8 * batch_max,
            resend_after: Duration::from_secs(2),
            heartbeat_period: Duration::from_secs(1),
            telemetry_period: Duration::from_millis(500),
            weights_query_period: Duration::from_secs(3600),
            protocol_version: PROTOCOL_VERSION,
        },
        spool,
    )
}
