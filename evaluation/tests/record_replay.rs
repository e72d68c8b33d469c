//! A simulated run recorded to MCAP and replayed through the same runtime gives the same commands:
//! the recording holds everything the runtime reads, and the replay source delivers it cycle by
//! cycle as the simulator did.

use std::path::Path;
use std::sync::Arc;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_costnet::CostModel;
use terrapn_evaluation::trial::{run_trial, EvalMethod, TrialOptions};
use terrapn_onboard::record::replay_run::{replay, ReplayOptions};
use terrapn_robot::FixedModel;

#[test]
fn a_recorded_run_replays_to_the_same_commands() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
    let config = ConfigSet::load(&dir).expect("config");
    let world = WorldConfig::load(&dir.join("scenarios/scenario-2.toml"), &config.surfaces).expect("world");
    // A fixed, deterministic network: the same weights at the same times in both runs.
    let model =
        Arc::new(CostModel::from_body(&terrapn_costnet::examples::costnet_body(3, 7)).expect("model"));
    let tmp = tempfile::tempdir().expect("tmp");
    let log = tmp.path().join("run.mcap");
    let opts = TrialOptions {
        method: EvalMethod::Terrapn,
        seed: 5,
        jitter: true,
        time_limit_s: 6.0,
        realtime: false,
        frame_every: 0,
        keep_frames: 0,
        record: Some(log.clone()),
        clock_start_s: 0.0,
    };
    let source = FixedModel(Some(model.clone()));
    let trial = run_trial(&config, &world, &source, None, &opts).expect("trial");
    let written = trial.recorded.expect("recorded");
    assert_eq!(written.dropped, 0);
    assert!(
        trial.metrics.traj_length_m > 0.5,
        "the robot must move for the test to mean anything"
    );

    let outcome = replay(
        &config,
        &ReplayOptions {
            log: &log,
            method: None,
            goal: None,
            models: &source,
            link: None,
            paced: false,
        },
    )
    .expect("replay");
    let c = &outcome.comparison;
    assert_eq!(outcome.undecodable, 0);
    assert_eq!(c.recorded as u64, trial.cycles, "one cycle record per cycle");
    // Every recorded cycle replayed, plus the stop at the log's end.
    assert_eq!(c.replayed, c.recorded + 1);
    assert_eq!(c.reasons_differ, 0, "{c:?}");
    assert_eq!(c.max_dt, 0.0, "the cycles run at the recorded times: {c:?}");
    // Float tolerance: stamps are whole nanoseconds and scan angles float32 on the wire.
    assert!(c.max_dv < 1e-6 && c.max_domega < 1e-6, "{c:?}");
}

/// A recording is the robot's sensors, whichever planner drives: plain DWA and the oracle never look
/// at the camera, but their recordings must hold it like TerraPN's (issue 38: a DWA recording had no
/// `/camera/image_raw`). Read back with the mcap crate's reader, not the recorder's own summary.
#[test]
fn a_recording_holds_every_sensor_whichever_planner_drives() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
    let config = ConfigSet::load(&dir).expect("config");
    let world = WorldConfig::load(&dir.join("scenarios/scenario-1.toml"), &config.surfaces).expect("world");
    let tmp = tempfile::tempdir().expect("tmp");
    for method in [EvalMethod::Dwa, EvalMethod::Oracle] {
        let log = tmp.path().join(format!("{}.mcap", method.name()));
        let opts = TrialOptions {
            method,
            seed: 1,
            jitter: false,
            time_limit_s: 1.5,
            realtime: false,
            frame_every: 0,
            keep_frames: 0,
            record: Some(log.clone()),
            clock_start_s: 0.0,
        };
        run_trial(&config, &world, &FixedModel(None), None, &opts).expect("trial");
        let bytes = std::fs::read(&log).expect("read the recording");
        let mut per_topic = std::collections::BTreeMap::<String, u64>::new();
        for message in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
            let message = message.expect("a readable message");
            *per_topic.entry(message.channel.topic.clone()).or_default() += 1;
        }
        for sensor in ["/camera/image_raw", "/imu/data", "/odom", "/odom/lidar", "/scan"] {
            assert!(
                per_topic.get(sensor).is_some_and(|n| *n > 0),
                "{}: no {sensor} in the recording: {per_topic:?}",
                method.name()
            );
        }
    }
}
