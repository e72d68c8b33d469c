//! A simulated run recorded to MCAP and replayed through the same runtime gives the same commands:
//! the recording holds everything the runtime reads, and the replay source delivers it cycle by
//! cycle as the simulator did.

use std::path::Path;
use std::sync::Arc;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_costnet::CostModel;
use terrapn_evaluation::trial::{run_trial, EvalMethod, TrialOptions};
use terrapn_onboard::record::replay_run::{replay, ReplayOptions};
use terrapn_onboard::runtime::FixedModel;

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
