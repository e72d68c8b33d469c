use super::{
    CameraConfig, Check, ConfigError, LabelsConfig, LinkConfig, NavigationConfig, PerceptionConfig,
    RobotConfig, SensorsConfig, SimConfig, SurfacesConfig, TrainerConfig,
};
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// A config struct that knows its own allowed ranges.
pub trait Validate {
    fn validate(&self, check: &Check) -> Result<(), ConfigError>;
}

/// Parse TOML text that claims to come from `file`, then validate it.
pub fn parse_toml<T: DeserializeOwned + Validate>(text: &str, file: &Path) -> Result<T, ConfigError> {
    let value: T = toml::from_str(text).map_err(|e| ConfigError::Parse {
        file: file.to_path_buf(),
        message: e.to_string().trim_end().replace('\n', " | "),
    })?;
    value.validate(&Check::new(file))?;
    Ok(value)
}

/// Read, parse and validate one TOML file.
pub fn load_toml<T: DeserializeOwned + Validate>(file: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(file).map_err(|error| ConfigError::Io {
        file: file.to_path_buf(),
        error,
    })?;
    parse_toml(&text, file)
}

/// Every file of a config folder that all commands need. Worlds and scenarios are loaded on demand,
/// since a command uses one at a time.
#[derive(Debug, Clone)]
pub struct ConfigSet {
    pub dir: PathBuf,
    pub robot: RobotConfig,
    pub camera: CameraConfig,
    pub sensors: SensorsConfig,
    pub surfaces: SurfacesConfig,
    pub navigation: NavigationConfig,
    pub perception: PerceptionConfig,
    pub trainer: TrainerConfig,
    pub sim: SimConfig,
    pub link: LinkConfig,
    pub labels: LabelsConfig,
}

impl ConfigSet {
    pub fn load(dir: &Path) -> Result<Self, ConfigError> {
        let set = Self {
            dir: dir.to_path_buf(),
            robot: load_toml(&dir.join("robot.toml"))?,
            camera: load_toml(&dir.join("camera.toml"))?,
            sensors: load_toml(&dir.join("sensors.toml"))?,
            surfaces: load_toml(&dir.join("surfaces.toml"))?,
            navigation: load_toml(&dir.join("navigation.toml"))?,
            perception: load_toml(&dir.join("perception.toml"))?,
            trainer: load_toml(&dir.join("trainer.toml"))?,
            sim: load_toml(&dir.join("sim.toml"))?,
            link: load_toml(&dir.join("link.toml"))?,
            labels: load_toml(&dir.join("labels.toml"))?,
        };
        set.check_consistency()?;
        Ok(set)
    }

    /// The world a config folder trains in: `<dir>/worlds/training.toml`, so that a copied or
    /// relocated config folder brings its own world, whatever the working directory.
    pub fn training_world(dir: &Path) -> PathBuf {
        dir.join("worlds/training.toml")
    }

    /// The worlds a config folder ships: the training world, then scenarios 1–5.
    pub fn shipped_worlds(dir: &Path) -> Vec<PathBuf> {
        let mut v = vec![Self::training_world(dir)];
        v.extend((1..=5).map(|i| dir.join(format!("scenarios/scenario-{i}.toml"))));
        v
    }

    /// Rules that span two files.
    fn check_consistency(&self) -> Result<(), ConfigError> {
        let n = self.perception.patch_size;
        let check = Check::new(&self.dir.join("perception.toml"));
        let smallest_side = self.camera.width.min(self.camera.height);
        check.rule(
            "patch_size",
            n,
            n <= smallest_side,
            format!("at most the image's smaller side ({smallest_side} px, camera.toml)"),
        )?;
        // Unfamiliar ground must never be cheaper than ground the robot has not seen at all.
        let unknown = self.navigation.rolling_map.unknown_cost;
        let unfamiliar = self.trainer.appearance_unfamiliar_cost;
        Check::new(&self.dir.join("trainer.toml")).rule(
            "appearance_unfamiliar_cost",
            unfamiliar,
            (self.trainer.appearance_components == 0 && self.trainer.appearance_neighbours == 0)
                || unfamiliar >= unknown,
            format!("at least rolling_map.unknown_cost ({unknown} rad, navigation.toml)"),
        )
    }
}
