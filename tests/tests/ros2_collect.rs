//! Collection on a robot (`terrapn-onboard collect --source ros2 --area ...`), seen from outside: a
//! kinematic robot played by this test ([`terrapn_tests::kinematic_robot`]) on a simulator's clock
//! at twice real time integrates the `/cmd_vel` it hears, and its own track judges the run.

use std::time::Duration;
use terrapn_tests::harness::{free_port, serial, start_trainer, store_stats, Proc};
use terrapn_tests::kinematic_robot::{KinematicOptions, KinematicRobot, TrackPoint};
use terrapn_tests::ros2_graph::router;

/// An L with arms 2.6 m wide, a post in its foot (odometry frame, m).
const AREA: &str = "-1.3,-1.3; 5,-1.3; 5,1.3; 1.3,1.3; 1.3,5; -1.3,5";
const POST: [f64; 3] = [3.4, 0.0, 0.2];
/// robot.toml's footprint: 0.99 × 0.67 m.
const HALF: (f64, f64) = (0.495, 0.335);

fn area() -> Vec<[f64; 2]> {
    AREA.split(';')
        .map(|p| {
            let (x, y) = p.split_once(',').expect("x,y");
            [x.trim().parse().expect("x"), y.trim().parse().expect("y")]
        })
        .collect()
}

/// Even-odd rule, written here (not the robot's).
fn inside(poly: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut c = false;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        if (a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]) {
            c = !c;
        }
    }
    c
}

/// Every corner of the footprint inside the area, no corner of the area inside the footprint, and
/// the post outside it, at every step of the track.
fn check_footprint(track: &[TrackPoint]) {
    let poly = area();
    for p in track {
        let [x, y, yaw] = p.pose;
        let (c, s) = (yaw.cos(), yaw.sin());
        for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let (lx, ly) = (sx * HALF.0, sy * HALF.1);
            let (cx, cy) = (x + c * lx - s * ly, y + s * lx + c * ly);
            assert!(
                inside(&poly, cx, cy),
                "t = {:.2}: corner ({cx:.3}, {cy:.3}) outside the area, robot at {:?}",
                p.t,
                p.pose
            );
        }
        let local = |px: f64, py: f64| (c * (px - x) + s * (py - y), -s * (px - x) + c * (py - y));
        for v in &poly {
            let (lx, ly) = local(v[0], v[1]);
            assert!(
                lx.abs() > HALF.0 || ly.abs() > HALF.1,
                "t = {:.2}: the area's corner {v:?} is inside the footprint at {:?}",
                p.t,
                p.pose
            );
        }
        let (lx, ly) = local(POST[0], POST[1]);
        let gap = (lx.abs() - HALF.0).max(0.0).hypot((ly.abs() - HALF.1).max(0.0));
        assert!(
            gap > POST[2],
            "t = {:.2}: the footprint touches the post at {:?}",
            p.t,
            p.pose
        );
    }
}

/// The robot's `collect --source ros2` in the area for 45 simulated s, started on the graph at
/// `ports.0` and streaming to the trainer at `ports.1`.
fn collect_for_45_s(config: &std::path::Path, dir: &std::path::Path, ports: (u16, u16)) -> Proc {
    let (connect, trainer) = (
        format!("tcp/127.0.0.1:{}", ports.0),
        format!("tcp/127.0.0.1:{}", ports.1),
    );
    let (config_dir, spool) = (
        config.display().to_string(),
        dir.join("spool").display().to_string(),
    );
    let args = [
        "--config-dir",
        &config_dir,
        "collect",
        "--source",
        "ros2",
        "--area",
        AREA,
        "--minutes",
        "0.75",
        "--maneuver-s",
        "8",
        "--label-surface",
        "lawn",
        "--connect",
        &connect,
        "--trainer",
        &trainer,
        "--spool",
        &spool,
    ];
    Proc::spawn("terrapn-onboard", &args, dir, "robot")
}

/// Every sample the robot wrote is in the store once, each with the operator's surface name.
fn check_store(store: &std::path::Path, written: u64, out: &serde_json::Value) {
    let stored = store_stats(store, "husky1");
    assert_eq!(
        stored["count"].as_u64(),
        Some(written),
        "store: {stored}, robot: {out}"
    );
    assert_eq!(stored["missing"], 0, "{stored}");
    assert_eq!(stored["duplicates"], 0, "{stored}");
    let read = terrapn_offboard::store::Store::open(store)
        .expect("store")
        .read_since(0, 100_000)
        .expect("read");
    assert!(
        read.samples
            .iter()
            .all(|(_, s)| s.sample.surface.as_deref() == Some("lawn")),
        "a stored sample lacks the operator's surface name"
    );
}

#[test]
fn collect_on_a_robot_keeps_its_footprint_in_the_area_and_every_sample_is_stored_once() {
    let _serial = serial();
    let tmp = tempfile::tempdir().expect("tmp");
    let config =
        terrapn_tests::harness::config_copy(&[("ros2.toml", "use_sim_time = false", "use_sim_time = true")]);
    let (port, trainer_port) = (free_port(), free_port());
    let graph = router(port);
    let store = tmp.path().join("store.sqlite");
    let mut trainer = start_trainer(trainer_port, &store, tmp.path(), "trainer", &[]);
    let kinematic = KinematicRobot::start(
        &graph,
        KinematicOptions {
            speed: 2.0,
            t0: 1000.0,
            start: [0.0, 0.0, 0.0],
            posts: vec![POST],
            accel: (1.0, 2.0),
        },
    );
    let mut robot = collect_for_45_s(config.path(), tmp.path(), (port, trainer_port));
    // 45 simulated seconds at 2×, after the start's waits for camera_info and /tf_static.
    let status = robot.wait(Duration::from_secs(90));
    let heard = kinematic.commands_heard();
    let track = kinematic.finish();
    assert!(status.success(), "collect failed:\n{}", robot.log_tail());
    let out = robot.summary();
    check_footprint(&track);
    let driven: f64 = track
        .windows(2)
        .map(|w| (w[1].pose[0] - w[0].pose[0]).hypot(w[1].pose[1] - w[0].pose[1]))
        .sum();
    assert!(
        driven >= 3.0,
        "only {driven:.2} m driven ({heard} commands): {out}"
    );
    assert!(
        out["maneuvers_cut_short"].as_u64() >= Some(1),
        "the area's edge was never met, so nothing was kept in: {out}"
    );
    // Whether the robot comes near the post depends on the run's timing (the peer's clock against
    // the robot's cycles), so meeting it is not asserted here; never touching it is (above). The
    // planner's hand-over at a post is asserted in `collect::area`'s unit tests, deterministically.
    let seconds = out["seconds"].as_f64().expect("seconds");
    assert!(
        (44.0..=45.1).contains(&seconds),
        "ran {seconds} s on the simulated clock: {out}"
    );
    let written = out["samples_written"].as_u64().expect("samples_written");
    assert!(written > 0, "nothing labelled: {out}");
    assert_eq!(out["unacked"], 0, "{out}");
    trainer.terminate();
    trainer.wait(Duration::from_secs(30));
    check_store(&store, written, &out);
    // The coverage table names the operator's surface.
    assert!(out["label_coverage"]["counts"]["lawn"].is_array(), "{out}");
}
