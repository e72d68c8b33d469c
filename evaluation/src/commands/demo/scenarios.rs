//! The main job's step 3: every scenario driven by TerraPN, plain DWA and the oracle, with the
//! scenario's start frame beside its cost map (the paper's Fig. 5).

use super::super::drive::{default_threads, trials_with_paths, TrialPlan};
use std::path::Path;
use std::sync::Arc;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_costnet::CostModel;
use terrapn_evaluation::metrics::{summarise, PathPoint};
use terrapn_evaluation::report::Results;
use terrapn_evaluation::trial::EvalMethod;
use terrapn_robot::{picture, CostMapper, Sampling};
use terrapn_sim::{SimOptions, Simulator};

/// One trial's true path, with the method that drove it.
pub type MethodPath = (String, Vec<PathPoint>);

/// Each scenario's number and the true paths driven there.
pub type ScenarioPaths = Vec<(u32, Vec<MethodPath>)>;

/// The methods the main job compares, in the table's order.
pub const METHODS: [EvalMethod; 3] = [EvalMethod::Terrapn, EvalMethod::Dwa, EvalMethod::Oracle];

/// What the scenarios are driven with.
pub struct ScenarioRuns<'a> {
    pub config: &'a ConfigSet,
    pub config_dir: &'a Path,
    pub scenarios: &'a [u32],
    pub model: Option<Arc<CostModel>>,
    pub trials: usize,
    pub time_limit_s: f64,
    /// Where the cost-map pictures go.
    pub out: &'a Path,
    /// Record every trial here (`<world>-<method>-<i>.mcap`).
    pub record_dir: Option<&'a Path>,
}

/// The results table and each scenario's paths.
pub fn drive(runs: &ScenarioRuns) -> anyhow::Result<(Results, ScenarioPaths)> {
    let mut results = Results::new();
    let mut paths_by_scenario = Vec::new();
    for &n in runs.scenarios {
        let file = runs.config_dir.join(format!("scenarios/scenario-{n}.toml"));
        let world = WorldConfig::load(&file, &runs.config.surfaces)?;
        let mut paths = Vec::new();
        for method in METHODS {
            let plan = TrialPlan {
                method,
                model: runs.model.clone(),
                count: runs.trials,
                seed: 100,
                time_limit_s: runs.time_limit_s,
                threads: default_threads(),
                record_dir: runs.record_dir.map(Path::to_path_buf),
            };
            let trials = runs.trials;
            let done = trials_with_paths(runs.config, &world, &plan, &|i, m| {
                eprintln!(
                    "[demo] scenario {n} {:<7} trial {}/{trials}: {} ({:.1} s, {:.1} m)",
                    method.name(),
                    i + 1,
                    if m.success { "goal" } else { "failed" },
                    m.time_s,
                    m.traj_length_m
                );
            })?;
            let metrics: Vec<_> = done.iter().map(|(m, _)| m.clone()).collect();
            results
                .entry(n.to_string())
                .or_default()
                .insert(method.name().to_string(), summarise(&metrics));
            paths.extend(done.into_iter().map(|(_, p)| (method.name().to_string(), p)));
        }
        paths_by_scenario.push((n, paths));
        start_frame_picture(runs, n, &world)?;
    }
    Ok((results, paths_by_scenario))
}

/// Fig. 5: the scenario's start frame beside its cost map.
fn start_frame_picture(runs: &ScenarioRuns, n: u32, world: &WorldConfig) -> anyhow::Result<()> {
    let sim = Simulator::new(runs.config, world, SimOptions::default())?;
    let frame = sim.render_camera();
    let mapper = CostMapper::from_config(&runs.config.perception);
    let map = mapper.build(
        &frame,
        Sampling::NonUniform,
        runs.model.clone(),
        &[[0.4, 0.0]; 25],
    );
    let caption = format!("scenario {n}, weights v{}", map.model_version());
    picture::side_by_side(&frame, &picture::overlay(&frame, &map, &caption))
        .save(runs.out.join(format!("costmap-scenario-{n}.png")))?;
    Ok(())
}
