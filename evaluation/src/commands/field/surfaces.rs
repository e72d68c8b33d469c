//! Each scenario surface's learned cost at a trial's start: the same patches every trial (rendered
//! once, like `surface-costs`: ground made only of that surface), scored with the weights the
//! trial starts on, so the figures move only with the weights.

use super::super::surface_costs::surface_patches;
use serde::Serialize;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_costnet::CostModel;

/// The constant speed (m/s) of the velocity history the patches are scored at: the planner's
/// cruising speed range.
pub const SCORED_SPEED: f32 = 0.4;

#[derive(Debug, Clone, Serialize)]
pub struct SurfaceAtStart {
    pub surface: String,
    pub trained: bool,
    /// Median cost (rad) of the surface's patches at [`SCORED_SPEED`].
    pub median_cost: f32,
    /// Share of its patches no novelty test flags (floor 0).
    pub familiar_share: f32,
    /// Share of its patches the felt-slip memory puts a floor on (> 0): whether what the robot felt
    /// reaches this surface at all, apart from what the network learned of it.
    pub felt_share: f32,
}

pub struct ScenarioSurfaces {
    /// (surface, trained, its patches).
    patches: Vec<(String, bool, Vec<Vec<u8>>)>,
}

impl ScenarioSurfaces {
    /// The scenario's surfaces (its default and every region's, each once), `views` patches each.
    pub fn render(config: &ConfigSet, world: &WorldConfig, views: usize) -> anyhow::Result<Self> {
        let mut names = vec![world.default_surface.clone()];
        for r in &world.regions {
            if !names.contains(&r.surface) {
                names.push(r.surface.clone());
            }
        }
        let patches = names
            .into_iter()
            .map(|name| {
                let trained = config
                    .surfaces
                    .surfaces
                    .iter()
                    .find(|s| s.name == name)
                    .is_some_and(|s| s.trained)
                    && !world.untrained.contains(&name);
                surface_patches(config, &name, views).map(|p| (name, trained, p))
            })
            .collect::<anyhow::Result<_>>()?;
        Ok(Self { patches })
    }

    pub fn score(&self, model: &CostModel) -> Vec<SurfaceAtStart> {
        let history = vec![[SCORED_SPEED, 0.0]; terrapn_costnet::VELOCITIES];
        self.patches
            .iter()
            .map(|(surface, trained, patches)| {
                let refs: Vec<&[u8]> = patches.iter().map(Vec::as_slice).collect();
                let features = model.features(&refs);
                let mut costs = model.costs(&features, &history);
                costs.sort_by(f32::total_cmp);
                let familiar = features.novelty_floor.iter().filter(|f| **f <= 0.0).count();
                let felt = features.felt_slip_floor.iter().filter(|f| **f > 0.0).count();
                SurfaceAtStart {
                    surface: surface.clone(),
                    trained: *trained,
                    median_cost: costs.get(costs.len() / 2).copied().unwrap_or(f32::NAN),
                    familiar_share: familiar as f32 / features.novelty_floor.len().max(1) as f32,
                    felt_share: felt as f32 / features.len().max(1) as f32,
                }
            })
            .collect()
    }
}
