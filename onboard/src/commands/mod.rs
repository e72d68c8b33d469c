//! One module per command.

#[cfg(feature = "sim")]
pub mod bench;
pub mod bench_costnet;
pub mod bench_protocol;
pub mod check_config;
#[cfg(feature = "sim")]
pub mod collect;
pub mod costmap;
#[cfg(feature = "sim")]
pub mod demo;
#[cfg(feature = "sim")]
pub mod drive;
pub mod labels;
pub mod replay;
pub mod replay_scans;
#[cfg(feature = "sim")]
pub mod sim_bench;
#[cfg(feature = "sim")]
pub mod sim_preview;
#[cfg(feature = "sim")]
pub mod sim_vibration;
#[cfg(feature = "sim")]
pub mod surface_costs;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use terrapn_core::config::ConfigSet;
use terrapn_costnet::CostModel;

/// A verified `.tpn` weights file as a cost model, checked against the configured trusted keys.
pub fn load_model(config: &ConfigSet, path: &Path) -> anyhow::Result<Arc<CostModel>> {
    let trusted = terrapn_protocol::TrustedKeys::from_hex(&config.link.trusted_keys)?;
    Ok(Arc::new(terrapn_costnet::weights_file::load(path, &trusted)?))
}

/// The worlds a config folder ships: the training world, then scenarios 1–5.
pub fn shipped_worlds(config_dir: &Path) -> Vec<PathBuf> {
    let mut v = vec![config_dir.join("worlds/training.toml")];
    v.extend((1..=5).map(|i| config_dir.join(format!("scenarios/scenario-{i}.toml"))));
    v
}

/// Thread CPU time in seconds: what "CPU time on one core" means, independent of other load.
pub fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; CLOCK_THREAD_CPUTIME_ID is always valid on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0.0;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

pub use terrapn_core::stats::median;
