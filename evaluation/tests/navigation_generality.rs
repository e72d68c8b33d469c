//! Navigation on layouts nobody wrote, with the true surface costs (the oracle) and surface-blind
//! DWA: the two hand-built freezes of issue 35 (a post just past a turn, a U open toward the start
//! with the goal behind it) and a fixed-seed subset of the generated layouts. The thousand layouts
//! are a benchmark command (`terrapn-eval layouts --count 1000`), not a test.

use std::path::Path;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_evaluation::layouts::runs::{run_layouts, summarise, RunPlan};
use terrapn_evaluation::layouts::{generate, GeneratorSettings};
use terrapn_evaluation::trial::{run_trial, EvalMethod, FixedModel, TrialOptions};

fn config() -> ConfigSet {
    ConfigSet::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config")).expect("config")
}

fn world(config: &ConfigSet, toml_text: &str) -> WorldConfig {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("layout.toml");
    std::fs::write(&path, toml_text).expect("write");
    WorldConfig::load(&path, &config.surfaces).expect("layout")
}

/// The robot's closest approach to the goal (m) and whether it arrived, over `seeds` jittered
/// oracle trials.
fn oracle_trials(
    config: &ConfigSet,
    world: &WorldConfig,
    seeds: &[u64],
    limit: f64,
) -> Vec<(bool, f64, u32)> {
    seeds
        .iter()
        .map(|&seed| {
            let opts = TrialOptions {
                method: EvalMethod::Oracle,
                seed,
                jitter: true,
                time_limit_s: limit,
                realtime: false,
                frame_every: 0,
                keep_frames: 0,
                record: None,
                clock_start_s: 0.0,
            };
            let t = run_trial(config, world, &FixedModel(None), None, &opts).expect("trial");
            (
                t.metrics.success,
                t.metrics.closest_to_goal_m,
                t.metrics.collisions,
            )
        })
        .collect()
}

/// A U of 0.2 m walls, 4 m deep and 4 m wide, open toward the start, the goal 3 m behind its closed
/// end; gravel beside it, so the cheaper side is the one a robot turns to first. Before the fix the
/// oracle stood at the U's top end, front corner at the wall, for the whole trial (the path critic
/// read the route beyond the wall at the end of a blocked arc), 6 of 6 trials in the issue.
const U_GOAL_BEHIND: &str = r#"
name = "u-goal-behind"
default_surface = "grass"
bounds = { min_x = -3.0, min_y = -8.0, max_x = 16.0, max_y = 8.0 }
start = { x = 0.0, y = 0.0, theta_deg = 0.0 }
start_jitter = { xy = 0.3, theta_deg = 8.0 }
goal = { x = 11.0, y = 0.0, tolerance = 0.6 }

[[region]]
surface = "gravel"
polygon = [[3.0, -5.0], [9.0, -5.0], [9.0, -2.2], [3.0, -2.2]]

[[obstacle]]
kind = "box"
x = 6.0
y = 2.0
length = 4.0
width = 0.2
height = 1.0

[[obstacle]]
kind = "box"
x = 6.0
y = -2.0
length = 4.0
width = 0.2
height = 1.0

[[obstacle]]
kind = "box"
x = 8.0
y = 0.0
length = 0.2
width = 4.2
height = 1.0
"#;

#[test]
fn the_oracle_gets_round_a_u_with_the_goal_behind_it() {
    assert_oracle_arrives(U_GOAL_BEHIND, 90.0);
}

/// Three jittered oracle trials of the layout must arrive without touching anything.
fn assert_oracle_arrives(layout: &str, limit: f64) {
    let config = config();
    let world = world(&config, layout);
    let runs = oracle_trials(&config, &world, &[1, 2, 3], limit);
    for (k, &(success, closest, collisions)) in runs.iter().enumerate() {
        assert!(success, "{} trial {k}: {closest:.2} m short", world.name);
        assert_eq!(collisions, 0, "{} trial {k}", world.name);
    }
}

/// Rough ground, then a turn, then a 0.3 m post 0.8 m beside the way with the goal 3 m beyond it.
const POST_AFTER_TURN: &str = r#"
name = "post-after-turn"
default_surface = "grass"
bounds = { min_x = -3.0, min_y = -6.0, max_x = 14.0, max_y = 10.0 }
start = { x = 0.0, y = 0.0, theta_deg = 0.0 }
start_jitter = { xy = 0.3, theta_deg = 8.0 }
goal = { x = 8.0, y = 5.0, tolerance = 0.6 }

[[region]]
surface = "rocks"
polygon = [[2.0, -1.5], [4.0, -1.5], [4.0, 2.0], [2.0, 2.0]]

[[obstacle]]
kind = "circle"
x = 5.2
y = 4.2
radius = 0.3
height = 1.0

[[obstacle]]
kind = "box"
x = 6.5
y = 2.2
length = 3.0
width = 0.2
yaw_deg = 90.0
height = 1.0
"#;

#[test]
fn the_oracle_passes_a_post_just_past_a_turn() {
    assert_oracle_arrives(POST_AFTER_TURN, 80.0);
}

/// Twenty generated layouts (seed 1): the oracle must arrive in at least 99 % of them (rounded down:
/// 19 of 20), and neither it nor DWA may touch anything.
#[test]
fn on_twenty_generated_layouts_the_oracle_arrives_and_nothing_collides() {
    let config = config();
    let settings = GeneratorSettings::for_robot(&config);
    let layouts: Vec<WorldConfig> = (1..=20)
        .map(|i| generate(1, i, &settings).expect("layout").world)
        .collect();
    let methods = [EvalMethod::Oracle, EvalMethod::Dwa];
    let plan = RunPlan {
        methods: &methods,
        model: None,
        threads: 2,
        time_limit_s: None,
        seed: 1,
    };
    let runs = run_layouts(&config, &layouts, &plan, &|_| {}).expect("runs");
    let oracle = summarise(EvalMethod::Oracle, &runs);
    let dwa = summarise(EvalMethod::Dwa, &runs);
    let failed: Vec<String> = runs
        .iter()
        .filter(|r| r.method == EvalMethod::Oracle && !r.success)
        .map(|r| format!("{} ({:.1} m short)", layouts[r.layout].name, r.closest_to_goal_m))
        .collect();
    let required = (0.99 * layouts.len() as f64).floor() as usize;
    assert!(oracle.successes >= required, "oracle failed on {failed:?}");
    assert_eq!(oracle.collisions, 0, "oracle collisions");
    assert_eq!(dwa.collisions, 0, "DWA collisions");
}

/// Generated layout 29 of seed 7, driven as `layouts` drives it (trial seed 7, no jitter, 30 s + 4 s
/// per metre): the robot reaches a patch of tiles inside mud and must leave it. With the defaults
/// before 2026-12-24 (surface weight δ = 20, route clearance weight 2) it circled on the tiles until
/// its time ran out, 13.4 m short: `sur`, the mean cost under a fixed arc, scored a circle on cheap
/// ground best. Either change alone lets it out here (measured), so this guards against both reverted.
#[test]
fn the_oracle_leaves_a_cheap_patch_instead_of_circling_on_it() {
    let config = config();
    let settings = GeneratorSettings::for_robot(&config);
    let layouts = vec![generate(7, 29, &settings).expect("layout").world];
    let plan = RunPlan {
        methods: &[EvalMethod::Oracle],
        model: None,
        threads: 1,
        time_limit_s: None,
        seed: 7,
    };
    let runs = run_layouts(&config, &layouts, &plan, &|_| {}).expect("runs");
    let run = &runs[0];
    assert!(run.success, "{:.1} m short", run.closest_to_goal_m);
    assert_eq!(run.collisions, 0);
}

#[test]
fn generated_layouts_load_back_and_keep_start_and_goal_clear() {
    let config = config();
    let settings = GeneratorSettings::for_robot(&config);
    let dir = tempfile::tempdir().expect("tmp");
    for i in 1..=40 {
        let layout = generate(7, i, &settings).expect("layout");
        let w = &layout.world;
        let goal = w.goal.expect("goal");
        let straight = (goal.x - w.start.x).hypot(goal.y - w.start.y);
        assert!((8.0..=25.0).contains(&straight), "{}: {straight}", w.name);
        // Nothing within the robot's disk of the start or the goal, by the shapes' own geometry.
        for (x, y) in [(w.start.x, w.start.y), (goal.x, goal.y)] {
            let clear = terrapn_evaluation::layouts::way::clearance(&w.obstacles, x, y);
            assert!(clear >= settings.robot_radius, "{}: {clear}", w.name);
        }
        assert!(
            layout.way_m >= straight - goal.tolerance - 0.2,
            "{}: way {}",
            w.name,
            layout.way_m
        );
        // Written and loaded back as a scenario file, with every check a hand-written one gets.
        let path = dir.path().join(format!("{}.toml", w.name));
        std::fs::write(&path, w.to_toml().expect("toml")).expect("write");
        let back = WorldConfig::load(&path, &config.surfaces).expect("loads back");
        assert_eq!(back.obstacles.len(), w.obstacles.len());
        assert_eq!(back.regions.len(), w.regions.len());
        assert_eq!(
            generate(7, i, &settings).expect("again").world.to_toml().ok(),
            w.to_toml().ok()
        );
    }
}
