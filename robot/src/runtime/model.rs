//! Weights from a file, as untrusted as weights from the network. (Where the loop's model comes
//! from each cycle is a port: [`crate::ports::ModelSource`].)

use std::path::Path;
use std::sync::Arc;
use terrapn_core::config::ConfigSet;
use terrapn_costnet::CostModel;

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
