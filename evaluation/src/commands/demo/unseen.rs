//! The main job's step 4: the final weights on a drive they never trained on.
//!
//! The held-out split keeps near-copies of training samples out of validation (whole blocks of
//! time, `offboard/src/training/split.rs`), but its samples still come from the drive the network
//! trained on, over ground it crossed minutes before or after. This step drives again, with another
//! seed, in the training world renamed: the world's name seeds the ground's look and road profile,
//! so the same surfaces and regions come with every photo tile and every bump new. The samples go
//! to a local file only (the link points at a port nobody listens on), are imported into a store of
//! their own and evaluated whole (`terrapn-trainer eval --all`). Until the split was fixed, the
//! held-out figures stood 0.15–0.26 above this one (`docs/training.md`).

use super::trainer;
use anyhow::Context;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_onboard::link::{start_link, LinkPaths};
use terrapn_onboard::sim_collect;
use terrapn_robot::CollectOptions;

/// The unseen drive's seed: the collection's plus one.
pub fn unseen_seed(collection_seed: u64) -> u64 {
    collection_seed.wrapping_add(1)
}

/// The folder (inside the report folder) the unseen drive's spool, samples and store go to.
pub const UNSEEN_DIR: &str = "unseen-drive";

/// Where the unseen drive is driven, and with what.
pub struct UnseenDrive<'a> {
    pub config: &'a ConfigSet,
    pub config_dir: &'a Path,
    /// The robot's provisioned folder (its link settings, and the keys the weights verify with) and
    /// its config as the main job loaded it.
    pub robot_dir: &'a Path,
    pub robot_config: &'a ConfigSet,
    pub allow_dev_key: bool,
    pub out: &'a Path,
    pub minutes: f64,
    /// The drive's seed ([`unseen_seed`] of the collection's).
    pub seed: u64,
}

/// The training world under another name: same surfaces, regions and obstacles, new ground.
pub fn renamed_training_world(config: &ConfigSet, config_dir: &Path) -> anyhow::Result<WorldConfig> {
    let mut world = WorldConfig::load(&ConfigSet::training_world(config_dir), &config.surfaces)?;
    world.name = format!("{}-unseen", world.name);
    Ok(world)
}

/// Drive, import, and `eval --all` the report folder's `weights.tpn` on it.
pub fn figures(d: &UnseenDrive) -> anyhow::Result<serde_json::Value> {
    let dir = d.out.join(UNSEEN_DIR);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let world = renamed_training_world(d.config, d.config_dir)?;
    let link = start_link(
        d.robot_config,
        d.robot_dir,
        &LinkPaths {
            spool: dir.join("spool"),
            weights_file: Some(dir.join("robot-weights.tpn")),
            connect: Some(format!("tcp/127.0.0.1:{}", trainer::free_port()?)),
            zenoh_config: None,
            allow_dev_key: d.allow_dev_key,
        },
        terrapn_protocol::PROTOCOL_VERSION,
    )?;
    let samples = dir.join("samples.bin");
    eprintln!(
        "[demo] driving {} simulated minutes again (seed {}) in `{}`: the final weights on ground they never saw ...",
        d.minutes, d.seed, world.name
    );
    let summary = sim_collect::run(
        d.config,
        &world,
        &link,
        &CollectOptions {
            samples_file: Some(samples.clone()),
            ..super::collection_drive(d.minutes, d.seed)
        },
        &Arc::new(AtomicBool::new(false)),
    );
    link.shutdown();
    summary?;
    let store = dir.join("store.sqlite");
    trainer::run_trainer(
        d.robot_dir,
        &[
            "import".as_ref(),
            "--file".as_ref(),
            samples.as_os_str(),
            "--store".as_ref(),
            store.as_os_str(),
        ],
    )?;
    trainer::eval_figures(d.robot_dir, &store, &d.out.join("weights.tpn"), true)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The renamed world must be new ground to the simulator (its look is seeded by the name) and
    /// the same world otherwise. Judged by the simulator's own renderer and surface map.
    #[test]
    fn the_renamed_world_has_the_same_surfaces_and_new_ground() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
        let config = ConfigSet::load(&dir).expect("config");
        let same = WorldConfig::load(&ConfigSet::training_world(&dir), &config.surfaces).expect("world");
        let renamed = renamed_training_world(&config, &dir).expect("renamed");
        assert_ne!(same.name, renamed.name);
        let opts = || terrapn_sim::SimOptions {
            seed: 0,
            render_camera: true,
            start: None,
            jitter_start: false,
        };
        let a = terrapn_sim::Simulator::new(&config, &same, opts()).expect("sim");
        let b = terrapn_sim::Simulator::new(&config, &renamed, opts()).expect("sim");
        for (x, y) in [(0.0, 0.0), (5.0, 3.0), (-4.0, 6.0), (8.0, -5.0)] {
            assert_eq!(
                a.world().surface_at(x, y),
                b.world().surface_at(x, y),
                "({x}, {y})"
            );
        }
        let (fa, fb) = (a.render_camera(), b.render_camera());
        let differ = fa.pixels().zip(fb.pixels()).filter(|(p, q)| p != q).count();
        assert!(
            differ > fa.pixels().count() / 2,
            "only {differ} pixels differ: the renamed world looks the same"
        );
    }
}
