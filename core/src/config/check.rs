//! Range checks that turn a bad value into a [`ConfigError::Invalid`] naming file, key, value and range.

use super::ConfigError;
use std::fmt::Display;
use std::path::{Path, PathBuf};

/// Validation context for one file. Keys are given as dotted paths (`footprint.length`,
/// `surface[2].roughness_gd`) so the message points at the exact line to fix.
pub struct Check {
    file: PathBuf,
}

impl Check {
    pub fn new(file: &Path) -> Self {
        Self {
            file: file.to_path_buf(),
        }
    }

    pub fn file(&self) -> &Path {
        &self.file
    }

    /// A failed rule, reported as-is.
    pub fn fail(&self, key: &str, value: impl Display, allowed: impl Display) -> ConfigError {
        ConfigError::Invalid {
            file: self.file.clone(),
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.to_string(),
        }
    }

    /// `ok` must hold; otherwise report `allowed`.
    pub fn rule(
        &self,
        key: &str,
        value: impl Display,
        ok: bool,
        allowed: impl Display,
    ) -> Result<(), ConfigError> {
        if ok {
            Ok(())
        } else {
            Err(self.fail(key, value, allowed))
        }
    }

    /// `min <= value <= max`. NaN never passes.
    pub fn range(&self, key: &str, value: f64, min: f64, max: f64) -> Result<(), ConfigError> {
        let ok = value >= min && value <= max;
        self.rule(key, value, ok, format!("[{min}, {max}]"))
    }

    /// `min < value <= max`: for quantities that must be strictly positive.
    pub fn range_open_low(&self, key: &str, value: f64, min: f64, max: f64) -> Result<(), ConfigError> {
        let ok = value > min && value <= max;
        self.rule(key, value, ok, format!("({min}, {max}]"))
    }

    /// Integer `min <= value <= max`.
    pub fn int_range(&self, key: &str, value: i64, min: i64, max: i64) -> Result<(), ConfigError> {
        self.rule(
            key,
            value,
            (min..=max).contains(&value),
            format!("integers in [{min}, {max}]"),
        )
    }
}
