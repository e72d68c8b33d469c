use std::path::PathBuf;
use terrapn_core::config::ConfigError;

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("texture {path}: {error}")]
    Texture { path: PathBuf, error: image::ImageError },
    #[error("texture folder {dir}: {reason}")]
    TextureFolder { dir: PathBuf, reason: String },
}
