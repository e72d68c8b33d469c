//! Zenoh session files, loaded the same way on both sides: the json5 file, then an optional
//! endpoint override (`--listen` on the trainer, `--connect` on the robot).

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
        config
            .insert_json5(key, &format!("[\"{ep}\"]"))
            .map_err(|e| err(format!("{key} = {ep}: {e}")))?;
    }
    Ok(config)
}
