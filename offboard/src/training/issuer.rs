//! Signing what the trainer publishes: every set of weights leaves stamped with the fleet it is
//! for, its target (the whole fleet, or one robot) and an expiry, inside the signature, so a robot
//! can refuse another fleet's weights, weights meant for another robot, and stale replays.

use std::path::Path;
use std::time::Duration;
use terrapn_core::config::ConfigSet;
use terrapn_protocol::{SignedWeights, WeightsBody, WeightsSigner};

pub struct WeightsIssuer {
    signer: WeightsSigner,
    fleet_id: String,
    valid_for: Duration,
}

impl WeightsIssuer {
    pub fn new(signer: WeightsSigner, fleet_id: &str, valid_for: Duration) -> Self {
        Self {
            signer,
            fleet_id: fleet_id.into(),
            valid_for,
        }
    }

    /// The configured signing key (`link.toml` `signing_key`), fleet (`fleet_id`) and validity
    /// (`trainer.toml` `weights_valid_days`). Warns when the key is the development key.
    pub fn from_config(config_dir: &Path, config: &ConfigSet) -> anyhow::Result<Self> {
        let signer = WeightsSigner::from_file(&config.link.signing_key_path(config_dir)?)?;
        if signer.public_hex() == terrapn_protocol::signing::DEV_TRAINER_PUBLIC_KEY {
            tracing::warn!(
                "signing with the DEVELOPMENT key (its secret is in the repository): any robot trusting \
                 it applies weights anyone can sign. Make a fleet with `terrapn-trainer provision`"
            );
        }
        Ok(Self::new(
            signer,
            &config.link.fleet_id,
            Duration::from_secs_f64(config.trainer.weights_valid_days * 86_400.0),
        ))
    }

    /// Stamp `body` (fleet, `target` robot or the whole fleet, expiry from now) and sign it.
    pub fn sign(&self, mut body: WeightsBody, target: Option<&str>) -> Result<SignedWeights, String> {
        body.fleet_id = self.fleet_id.clone();
        body.target_robot = target.map(str::to_string);
        body.not_after_unix_ms = terrapn_protocol::wire::now_unix_ms()
            .saturating_add(u64::try_from(self.valid_for.as_millis()).unwrap_or(u64::MAX));
        self.signer.sign(&body)
    }

    pub fn public_hex(&self) -> String {
        self.signer.public_hex()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_protocol::examples::weights_body;
    use terrapn_protocol::{check_weights, TrustedKeys, WeightsPolicy};

    #[test]
    fn the_stamp_is_inside_the_signature() {
        let issuer = WeightsIssuer::new(WeightsSigner::generate(), "site-a", Duration::from_secs(3600));
        let trusted = TrustedKeys::from_hex(&[issuer.public_hex()]).expect("key");
        let signed = issuer.sign(weights_body(4, 10), Some("r2")).expect("sign");
        let body = trusted.verify(&signed).expect("verify");
        let now = terrapn_protocol::wire::now_unix_ms();
        assert_eq!(body.fleet_id, "site-a");
        assert_eq!(body.target_robot.as_deref(), Some("r2"));
        assert!((now + 3_590_000..=now + 3_600_000).contains(&body.not_after_unix_ms));
        check_weights(&body, &WeightsPolicy::robot("site-a", "r2", 0)).expect("for r2 of site-a");
        assert_eq!(
            check_weights(&body, &WeightsPolicy::robot("site-a", "r1", 0)).map_err(|e| e.label()),
            Err("wrong_target")
        );
    }
}
