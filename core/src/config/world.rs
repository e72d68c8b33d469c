use super::{load_toml, Check, ConfigError, SurfacesConfig, Validate};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A world or scenario file (`worlds/*.toml`, `scenarios/*.toml`): surface regions, obstacles, start
/// and (for scenarios) goal. Regions are painted in order over `default_surface`, later ones on top.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WorldConfig {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub default_surface: String,
    pub bounds: Bounds,
    /// Surfaces in this world that the network never trained on (checked against `surfaces.toml`).
    #[serde(default)]
    pub untrained: Vec<String>,
    pub start: StartConfig,
    #[serde(default)]
    pub start_jitter: StartJitter,
    pub goal: Option<GoalConfig>,
    #[serde(default, rename = "region")]
    pub regions: Vec<RegionConfig>,
    #[serde(default, rename = "obstacle")]
    pub obstacles: Vec<ObstacleConfig>,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    pub min_x: f64,
    pub min_y: f64,
    pub max_x: f64,
    pub max_y: f64,
}

impl Bounds {
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.min_x && x <= self.max_x && y >= self.min_y && y <= self.max_y
    }
    pub fn width(&self) -> f64 {
        self.max_x - self.min_x
    }
    pub fn height(&self) -> f64 {
        self.max_y - self.min_y
    }
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StartConfig {
    pub x: f64,
    pub y: f64,
    pub theta_deg: f64,
}

/// How much evaluation trials perturb the start pose.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StartJitter {
    pub xy: f64,
    pub theta_deg: f64,
}

#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GoalConfig {
    pub x: f64,
    pub y: f64,
    /// Success radius around the goal (m), judged on the true pose.
    pub tolerance: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RegionConfig {
    pub surface: String,
    /// Polygon vertices `[x, y]` in metres, either winding.
    pub polygon: Vec<[f64; 2]>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum ObstacleConfig {
    Circle {
        x: f64,
        y: f64,
        radius: f64,
        height: f64,
    },
    Box {
        x: f64,
        y: f64,
        length: f64,
        width: f64,
        #[serde(default)]
        yaw_deg: f64,
        height: f64,
    },
}

impl WorldConfig {
    /// The world as a TOML file `load` reads back (generated layouts are written this way).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        toml::to_string(self)
    }

    /// Load a world and check every surface name it uses against `surfaces`.
    pub fn load(file: &Path, surfaces: &SurfacesConfig) -> Result<Self, ConfigError> {
        let world: WorldConfig = load_toml(file)?;
        world.check_surfaces(&Check::new(file), surfaces)?;
        Ok(world)
    }

    /// Cross-file rule: every surface named here exists, and those listed as untrained are untrained.
    pub fn check_surfaces(&self, c: &Check, surfaces: &SurfacesConfig) -> Result<(), ConfigError> {
        let known = surfaces.names().join(", ");
        let allowed = format!("a surface of surfaces.toml ({known})");
        c.rule(
            "default_surface",
            &self.default_surface,
            surfaces.find(&self.default_surface).is_some(),
            &allowed,
        )?;
        for (i, r) in self.regions.iter().enumerate() {
            c.rule(
                &format!("region[{i}].surface"),
                &r.surface,
                surfaces.find(&r.surface).is_some(),
                &allowed,
            )?;
        }
        for (i, name) in self.untrained.iter().enumerate() {
            let found = surfaces.find(name);
            c.rule(&format!("untrained[{i}]"), name, found.is_some(), &allowed)?;
            c.rule(
                &format!("untrained[{i}]"),
                name,
                found.is_some_and(|(_, s)| !s.trained),
                "a surface with trained = false in surfaces.toml",
            )?;
        }
        Ok(())
    }
}

impl Validate for WorldConfig {
    fn validate(&self, c: &Check) -> Result<(), ConfigError> {
        let b = &self.bounds;
        c.rule(
            "bounds.max_x",
            b.max_x,
            b.max_x > b.min_x,
            format!("greater than min_x ({})", b.min_x),
        )?;
        c.rule(
            "bounds.max_y",
            b.max_y,
            b.max_y > b.min_y,
            format!("greater than min_y ({})", b.min_y),
        )?;
        c.range("bounds.max_x", b.width(), 1.0, 1000.0)
            .map_err(|_| c.fail("bounds", format!("{} m wide", b.width()), "1 to 1000 m per side"))?;
        c.range("bounds.max_y", b.height(), 1.0, 1000.0)
            .map_err(|_| c.fail("bounds", format!("{} m tall", b.height()), "1 to 1000 m per side"))?;
        let inside = format!(
            "inside bounds [{}, {}] × [{}, {}]",
            b.min_x, b.max_x, b.min_y, b.max_y
        );
        c.rule(
            "start",
            format!("({}, {})", self.start.x, self.start.y),
            b.contains(self.start.x, self.start.y),
            &inside,
        )?;
        c.range("start.theta_deg", self.start.theta_deg, -360.0, 360.0)?;
        c.range("start_jitter.xy", self.start_jitter.xy, 0.0, 5.0)?;
        c.range("start_jitter.theta_deg", self.start_jitter.theta_deg, 0.0, 180.0)?;
        if let Some(g) = &self.goal {
            c.rule(
                "goal",
                format!("({}, {})", g.x, g.y),
                b.contains(g.x, g.y),
                &inside,
            )?;
            c.range_open_low("goal.tolerance", g.tolerance, 0.0, 10.0)?;
        }
        for (i, r) in self.regions.iter().enumerate() {
            c.rule(
                &format!("region[{i}].polygon"),
                format!("{} vertices", r.polygon.len()),
                r.polygon.len() >= 3 && r.polygon.iter().all(|p| p[0].is_finite() && p[1].is_finite()),
                "at least 3 finite [x, y] vertices",
            )?;
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let key = |k: &str| format!("obstacle[{i}].{k}");
            match *o {
                ObstacleConfig::Circle { x, y, radius, height } => {
                    c.rule(&key("x"), format!("({x}, {y})"), b.contains(x, y), &inside)?;
                    c.range_open_low(&key("radius"), radius, 0.0, 100.0)?;
                    c.range_open_low(&key("height"), height, 0.0, 100.0)?;
                }
                ObstacleConfig::Box {
                    x,
                    y,
                    length,
                    width,
                    yaw_deg,
                    height,
                } => {
                    c.rule(&key("x"), format!("({x}, {y})"), b.contains(x, y), &inside)?;
                    c.range_open_low(&key("length"), length, 0.0, 1000.0)?;
                    c.range_open_low(&key("width"), width, 0.0, 1000.0)?;
                    c.range(&key("yaw_deg"), yaw_deg, -360.0, 360.0)?;
                    c.range_open_low(&key("height"), height, 0.0, 100.0)?;
                }
            }
        }
        Ok(())
    }
}
