//! Link benchmark: the real robot link and the real trainer, in one process over loopback TCP.
//!
//! - Sample throughput: N samples of 50×50 patches appended as fast as possible; the time until the
//!   trainer has stored and acked all of them.
//! - Weights latency: K signed weights of the real model size published one by one; the time from
//!   `put` to the robot having verified and swapped them in.
//!
//! With `--fleet` both sides run on a freshly provisioned fleet (mutual TLS, access control: what the
//! main job uses). With `--secure` both sides use the TLS + user/password session files (`fixtures/dev-secrets/*-secure.json5`,
//! development certificates for localhost; run from the repository root, where their paths point).
//!
//!     cargo run --release -p terrapn-tests --bin link-bench -- [--samples N] [--weights K] [--secure | --fleet]

use std::time::{Duration, Instant};
use terrapn_core::stats::median;
use terrapn_costnet::examples::costnet_body;
use terrapn_offboard::serve::{self, ServeOptions};
use terrapn_onboard::link::spool::Spool;
use terrapn_onboard::link::{Link, LinkOptions};
use terrapn_protocol::examples::sample_batch;
use terrapn_protocol::{encode, keys, TrustedKeys, WeightsSigner, PROTOCOL_VERSION};

use terrapn_tests::harness::cli_arg as arg;

fn main() -> anyhow::Result<()> {
    let samples = arg("--samples", 20_000);
    let weights = arg("--weights", 30);
    let secure = std::env::args().any(|a| a == "--secure");
    let fleet = std::env::args().any(|a| a == "--fleet");
    let root = terrapn_tests::harness::repo_root();
    let tmp = tempfile::tempdir()?;
    let port = terrapn_tests::harness::free_port();
    let sessions = if fleet {
        provision_bench_fleet(&root, tmp.path(), port)?
    } else {
        let (endpoint, suffix) = if secure {
            ("tls/localhost", "-secure")
        } else {
            ("tcp/127.0.0.1", "")
        };
        let robot = root.join(format!("config/zenoh/robot{suffix}.json5"));
        Sessions {
            endpoint,
            trainer: root.join(format!("config/zenoh/trainer{suffix}.json5")),
            publisher: robot.clone(),
            robot,
        }
    };
    let endpoint = sessions.endpoint;
    let signer = WeightsSigner::from_file(&root.join("fixtures/dev-secrets/dev-trainer.key"))?;
    let trusted = TrustedKeys::from_hex(&[signer.public_hex()])?;

    let trainer_rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let opts = ServeOptions {
        zenoh_config: sessions.trainer.clone(),
        listen: Some(format!("{endpoint}:{port}")),
        store: tmp.path().join("store.sqlite"),
        trusted: trusted.clone(),
        fleet_id: terrapn_protocol::examples::EXAMPLE_FLEET.into(),
        protocol_version: PROTOCOL_VERSION,
        heartbeat_period: Duration::from_secs(1),
        max_robots: 16,
        max_samples_per_robot: u64::MAX,
        training: None,
    };
    let trainer = trainer_rt.spawn(serve::run(opts, stop_rx));
    std::thread::sleep(Duration::from_millis(500));

    let spool = Spool::open(&tmp.path().join("spool"), 10_000_000, 1 << 34)?;
    let link = Link::start(
        LinkOptions {
            robot_id: "bench".into(),
            fleet_id: terrapn_protocol::examples::EXAMPLE_FLEET.into(),
            zenoh_config: sessions.robot.clone(),
            connect: Some(format!("{endpoint}:{port}")),
            trusted,
            weights_file: tmp.path().join("weights.tpn"),
            batch_max: 64,
            window: 512,
            resend_after: Duration::from_secs(2),
            heartbeat_period: Duration::from_secs(1),
            telemetry_period: Duration::from_millis(500),
            weights_query_period: Duration::from_secs(3600),
            protocol_version: PROTOCOL_VERSION,
        },
        spool,
    )?;
    let deadline = Instant::now() + Duration::from_secs(10);
    while !link.connected() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }

    // Throughput.
    let template = sample_batch("bench", 1, 1, 50).samples.remove(0);
    let t0 = Instant::now();
    for _ in 0..samples {
        link.spool
            .lock()
            .map_err(|_| anyhow::anyhow!("spool lock"))?
            .append(template.clone())?;
    }
    let appended = t0.elapsed().as_secs_f64();
    let unacked = link.drain(Duration::from_secs(300));
    let total = t0.elapsed().as_secs_f64();
    let throughput = samples as f64 / total;

    // Weights latency at the model's size.
    let client_rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()?;
    let mut latencies = Vec::new();
    let mut bytes_len = 0;
    client_rt.block_on(async {
        let mut config = terrapn_offboard::zenoh_config(
            &sessions.publisher,
            "connect/endpoints",
            Some(&format!("{endpoint}:{port}")),
        )?;
        config
            .insert_json5("mode", "\"client\"")
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let session = zenoh::open(config).await.map_err(|e| anyhow::anyhow!("{e}"))?;
        let publisher = session
            .declare_publisher(keys::weights("bench"))
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .await
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        tokio::time::sleep(Duration::from_millis(500)).await;
        for v in 1..=weights {
            let signed = signer.sign(&costnet_body(v, v)).map_err(|e| anyhow::anyhow!(e))?;
            let bytes = encode(&signed)?;
            bytes_len = bytes.len();
            let t = Instant::now();
            publisher.put(bytes).await.map_err(|e| anyhow::anyhow!("{e}"))?;
            while link.weights.version() < v && t.elapsed() < Duration::from_secs(5) {
                tokio::time::sleep(Duration::from_micros(200)).await;
            }
            if link.weights.version() >= v {
                latencies.push(t.elapsed().as_secs_f64() * 1e3);
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        let _ = tokio::time::timeout(Duration::from_secs(3), session.close()).await;
        anyhow::Ok(())
    })?;
    let delivered = latencies.len();
    let weights_median = median(&mut latencies);
    let weights_max = latencies.iter().copied().fold(f64::NAN, f64::max);

    let _ = stop_tx.send(true);
    let _ = trainer_rt.block_on(trainer);
    link.shutdown();
    println!(
        "{}",
        serde_json::json!({
            "secure": secure,
            "fleet": fleet,
            "samples": samples,
            "samples_unacked": unacked,
            "append_s": (appended * 1000.0).round() / 1000.0,
            "throughput_samples_per_s": throughput.round(),
            "weights_published": weights,
            "weights_delivered": delivered,
            "weights_message_bytes": bytes_len,
            "weights_tensor_bytes": costnet_body(1, 1).tensors.iter().map(|t| t.data.len()).sum::<usize>(),
            "weights_latency_ms_median": (weights_median * 100.0).round() / 100.0,
            "weights_latency_ms_max": (weights_max * 100.0).round() / 100.0,
        })
    );
    Ok(())
}

/// The session files each side uses.
struct Sessions {
    endpoint: &'static str,
    trainer: std::path::PathBuf,
    robot: std::path::PathBuf,
    /// Who publishes the weights: under the fleet's policy only the trainer's certificate may.
    publisher: std::path::PathBuf,
}

/// `--fleet`: a provisioned one-robot fleet (mutual TLS, the access-control policy at the trainer),
/// the secure configuration the main job runs on.
fn provision_bench_fleet(
    root: &std::path::Path,
    tmp: &std::path::Path,
    port: u16,
) -> anyhow::Result<Sessions> {
    let endpoint = format!("tls/127.0.0.1:{port}");
    let p = terrapn_offboard::provision::provision(&terrapn_offboard::provision::FleetSpec {
        fleet: "bench".into(),
        robots: vec!["bench".into()],
        out: tmp.join("fleet"),
        base_config: root.join("config"),
        trainer_hosts: vec!["127.0.0.1".into()],
        listen: endpoint.clone(),
        connect: endpoint,
        router: false,
    })?;
    Ok(Sessions {
        endpoint: "tls/127.0.0.1",
        trainer: p.trainer_dir.join("zenoh/trainer.json5"),
        robot: p.robot_dirs[0].1.join("zenoh/robot.json5"),
        publisher: p.trainer_dir.join("zenoh/client.json5"),
    })
}
