//! Where the cost model comes from: fixed weights, or whatever the link applied last. The loop takes
//! one snapshot per cycle, so a hot swap lands between two frames, never inside one.

use std::path::Path;
use std::sync::Arc;
use terrapn_core::config::ConfigSet;
use terrapn_costnet::CostModel;

pub trait ModelSource {
    fn current(&self) -> Option<Arc<CostModel>>;
}

/// Weights loaded once (`--weights`), or none.
pub struct FixedModel(pub Option<Arc<CostModel>>);

impl ModelSource for FixedModel {
    fn current(&self) -> Option<Arc<CostModel>> {
        self.0.clone()
    }
}

impl ModelSource for crate::link::weights::WeightsSlot {
    fn current(&self) -> Option<Arc<CostModel>> {
        crate::link::weights::WeightsSlot::current(self).map(|w| w.model.clone())
    }
}

/// A `.tpn` weights file as a cost model, its signature checked against the configured trusted keys
/// (`link.trusted_keys`), its fleet, target and expiry against this robot's: weights from a file
/// are as untrusted as weights from the network.
pub fn load_verified(config: &ConfigSet, path: &Path) -> anyhow::Result<Arc<CostModel>> {
    let trusted = terrapn_protocol::TrustedKeys::from_hex(&config.link.trusted_keys)?;
    let policy = terrapn_protocol::WeightsPolicy::robot(&config.link.fleet_id, &config.link.robot_id, 0);
    Ok(Arc::new(terrapn_costnet::weights_file::load(
        path, &trusted, &policy,
    )?))
}

/// Fixed weights (`--weights`) beside a link: a file older than what this robot has already applied
/// (the link's persisted high-water mark) would be the rollback the link refuses from the network,
/// so it is refused too, and counted as `older`.
pub fn refuse_rollback(model: &CostModel, path: &Path, link: &crate::link::Link) -> anyhow::Result<()> {
    crate::link::weights::check_pinned(model.version, &link.weights, &link.stats)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}
