//! Zenoh session files, loaded the same way on both sides: the json5 file, then an optional
//! endpoint override (`--listen` on the trainer, `--connect` on the robot), and a bound on what a
//! peer can make the session reassemble.

use std::path::Path;

#[derive(Debug, thiserror::Error)]
#[error("{file}: {reason}")]
pub struct SessionConfigError {
    pub file: String,
    pub reason: String,
}

/// Read `file` and, when given, replace the endpoint list at `key` (`listen/endpoints` or
/// `connect/endpoints`) with `endpoint`.
pub fn zenoh_config(
    file: &Path,
    key: &str,
    endpoint: Option<&str>,
) -> Result<zenoh::Config, SessionConfigError> {
    let err = |reason: String| SessionConfigError {
        file: file.display().to_string(),
        reason,
    };
    let mut config = zenoh::Config::from_file(file).map_err(|e| err(e.to_string()))?;
    if let Some(ep) = endpoint {
        // A JSON string, escaped: the endpoint is data, never spliced into the config's syntax.
        let list = serde_json::to_string(&[ep]).map_err(|e| err(format!("{key} = {ep}: {e}")))?;
        config
            .insert_json5(key, &list)
            .map_err(|e| err(format!("{key} = {ep}: {e}")))?;
    }
    bound_message_size(&mut config).map_err(err)?;
    Ok(config)
}

/// Where Zenoh keeps its reassembly bound.
const MAX_MESSAGE_KEY: &str = "transport/link/rx/max_message_size";

/// Cap reassembly at the protocol's largest message (the file may set less): Zenoh's default lets
/// any peer make the session buffer 1 GiB of fragments, before the per-kind limits ever apply.
fn bound_message_size(config: &mut zenoh::Config) -> Result<(), String> {
    let max = crate::wire::max_message_len();
    let current = config
        .get_json(MAX_MESSAGE_KEY)
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
        .unwrap_or(usize::MAX);
    if current > max {
        config
            .insert_json5(MAX_MESSAGE_KEY, &max.to_string())
            .map_err(|e| format!("{MAX_MESSAGE_KEY}: {e}"))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn robot_file() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/zenoh/robot.json5")
    }

    fn mode(config: &zenoh::Config) -> String {
        config.get_json("mode").unwrap_or_default()
    }

    #[test]
    fn an_endpoint_is_data_and_cannot_rewrite_the_session_file() {
        let plain = zenoh_config(&robot_file(), "connect/endpoints", None).expect("load");
        // Spliced into `["{ep}"]`, this became a list of two endpoints, the second the attacker's.
        let hostile = r#"tcp/127.0.0.1:7447", "tcp/203.0.113.9:7447"#;
        match zenoh_config(&robot_file(), "connect/endpoints", Some(hostile)) {
            // Refused as an endpoint, or kept whole as one: never a second endpoint.
            Err(e) => assert!(e.reason.contains("connect/endpoints"), "{e}"),
            Ok(config) => {
                let text = config.get_json("connect/endpoints").expect("endpoints");
                let endpoints: Vec<String> = serde_json::from_str(&text).expect("a list");
                assert_eq!(endpoints.len(), 1, "{endpoints:?}");
                assert_eq!(mode(&config), mode(&plain));
            }
        }
        let config =
            zenoh_config(&robot_file(), "connect/endpoints", Some("tcp/127.0.0.1:7999")).expect("ok");
        let endpoints = config.get_json("connect/endpoints").expect("endpoints");
        assert!(endpoints.contains("tcp/127.0.0.1:7999"), "{endpoints}");
    }

    #[test]
    fn reassembly_is_bounded_by_the_largest_protocol_message() {
        let config = zenoh_config(&robot_file(), "connect/endpoints", None).expect("load");
        let max: usize = config
            .get_json(MAX_MESSAGE_KEY)
            .expect("key")
            .trim()
            .parse()
            .expect("number");
        assert_eq!(
            max,
            crate::wire::Kind::Weights.max_len(),
            "64 MiB, not Zenoh's 1 GiB"
        );
    }
}
