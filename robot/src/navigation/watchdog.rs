//! Stops the robot when a sensor it plans with goes stale, and says which.

use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Sensor {
    Camera,
    Lidar,
    Odometry,
}

impl std::fmt::Display for Sensor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Sensor::Camera => "camera",
            Sensor::Lidar => "lidar",
            Sensor::Odometry => "odometry",
        })
    }
}

/// Last message time of each sensor; stale after `max_age` seconds (or never seen).
#[derive(Debug, Clone)]
pub struct Watchdog {
    pub max_age: f64,
    last: [Option<f64>; 3],
    /// Sensors this loop does not plan with (plain DWA never looks at the camera) are never stale.
    ignored: [bool; 3],
}

impl Watchdog {
    pub fn new(max_age: f64) -> Self {
        Self {
            max_age,
            last: [None; 3],
            ignored: [false; 3],
        }
    }

    /// Stop watching `sensor`: the loop does not plan with it.
    pub fn ignore(&mut self, sensor: Sensor) {
        self.ignored[sensor as usize] = true;
    }

    pub fn saw(&mut self, sensor: Sensor, t: f64) {
        self.last[sensor as usize] = Some(t);
    }

    /// The sensors that are stale at `now` (empty: all fresh).
    pub fn stale(&self, now: f64) -> Vec<Sensor> {
        [Sensor::Camera, Sensor::Lidar, Sensor::Odometry]
            .into_iter()
            .filter(|s| !self.ignored[*s as usize])
            .filter(|s| self.last[*s as usize].is_none_or(|t| now - t > self.max_age))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sensor_is_stale_once_older_than_the_limit() {
        let mut w = Watchdog::new(0.3);
        assert_eq!(w.stale(0.0).len(), 3, "never seen is stale");
        for s in [Sensor::Camera, Sensor::Lidar, Sensor::Odometry] {
            w.saw(s, 1.0);
        }
        assert!(w.stale(1.29).is_empty());
        w.saw(Sensor::Camera, 1.2);
        w.saw(Sensor::Odometry, 1.2);
        assert_eq!(w.stale(1.31), vec![Sensor::Lidar]);
        // An ignored sensor is never stale, seen or not; the others still are.
        let mut w = Watchdog::new(0.3);
        w.ignore(Sensor::Camera);
        assert_eq!(w.stale(0.0), vec![Sensor::Lidar, Sensor::Odometry]);
    }
}
