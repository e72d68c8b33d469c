//! The camera's intrinsics from the graph: a ROS robot publishes them on `camera_info`, and a
//! camera.toml that disagrees with them puts every patch on the wrong ground without a word. At
//! start `run` waits a little for one `camera_info`; heard, its image size and K replace
//! camera.toml's, and the robot says once how far they were apart. The mount comes from
//! `/tf_static` ([`super::camera_mount`]).
//!
//! Patches are cut from the raw image with a pinhole model, so a camera with lens distortion is
//! refused with the fix (publish the rectified image), as is one with no focal length.

use super::camera_mount::MountSource;
use super::graph::Qos;
use super::node::{Ros2Error, Ros2Node, Topic};
use crate::ros2msg::messages::{read_camera_info, CameraInfo};
use crate::ros2msg::schema;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use terrapn_core::config::{CameraConfig, Ros2Config};

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CameraInfoError {
    #[error(
        "{topic}: fx = {fx}, fy = {fy}: the camera is not calibrated (zero focal length); calibrate it \
         (camera_calibration's cameracalibrator), or set camera_info_wait_s = 0 in ros2.toml to use camera.toml"
    )]
    NoFocalLength { topic: String, fx: f64, fy: f64 },
    #[error(
        "{topic}: distortion model `{model}` with D = {d:?}: the robot cuts patches with a pinhole model \
         and would put them on the wrong ground; point topics.camera at the rectified image (image_proc's \
         image_rect_color) and set camera_info_rectified = true in ros2.toml (the intrinsics then come \
         from P)"
    )]
    Distorted {
        topic: String,
        model: String,
        d: Vec<f64>,
    },
    #[error(
        "{topic}: binning {binning:?}, region of interest {roi:?}: the images are not the calibrated \
         size; turn binning and the ROI off in the camera driver"
    )]
    Binned {
        topic: String,
        binning: (u32, u32),
        roi: [u32; 4],
    },
    #[error("{topic}: image size {width}×{height}: a camera_info must give the image's size")]
    NoSize { topic: String, width: u32, height: u32 },
}

/// Where the camera model came from, reported at the end of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CameraSource {
    /// `camera_info` (the graph's topic) or `camera.toml`.
    pub from: String,
    /// The camera's optical frame: camera_info's `frame_id`, else ros2.toml's `frames.camera`.
    pub frame_id: String,
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// The mount, and where it came from.
    pub mount: MountSource,
}

impl CameraSource {
    /// `c`'s intrinsics from `from`, its mount camera.toml's (see [`super::camera_mount`]).
    pub fn of(from: &str, frame_id: &str, c: &CameraConfig) -> Self {
        Self {
            from: from.into(),
            frame_id: frame_id.into(),
            width: c.width,
            height: c.height,
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            mount: MountSource::of("camera.toml", &c.mount, &c.mount),
        }
    }
}

/// camera.toml's camera with `info`'s size and intrinsics (K, or P for a rectified image), and a
/// line per value that changed.
pub fn apply(
    info: &CameraInfo,
    topic: &str,
    toml: &CameraConfig,
    ros2: &Ros2Config,
) -> Result<(CameraConfig, Vec<String>), CameraInfoError> {
    let (fx, fy, cx, cy) = if ros2.camera_info_rectified {
        (info.p[0], info.p[5], info.p[2], info.p[6])
    } else {
        (info.k[0], info.k[4], info.k[2], info.k[5])
    };
    if !(fx.is_finite() && fy.is_finite() && fx > 0.0 && fy > 0.0 && cx.is_finite() && cy.is_finite()) {
        return Err(CameraInfoError::NoFocalLength {
            topic: topic.into(),
            fx,
            fy,
        });
    }
    if info.width == 0 || info.height == 0 {
        return Err(CameraInfoError::NoSize {
            topic: topic.into(),
            width: info.width,
            height: info.height,
        });
    }
    if info.binning.0 > 1 || info.binning.1 > 1 || info.roi[2] != 0 || info.roi[3] != 0 {
        return Err(CameraInfoError::Binned {
            topic: topic.into(),
            binning: info.binning,
            roi: info.roi,
        });
    }
    if !ros2.camera_info_rectified && info.d.iter().any(|&c| c != 0.0) {
        return Err(CameraInfoError::Distorted {
            topic: topic.into(),
            model: info.distortion_model.clone(),
            d: info.d.clone(),
        });
    }
    let mut camera = toml.clone();
    (camera.width, camera.height) = (info.width, info.height);
    (camera.fx, camera.fy, camera.cx, camera.cy) = (fx, fy, cx, cy);
    let mut changed = Vec::new();
    if (toml.width, toml.height) != (info.width, info.height) {
        changed.push(format!(
            "size {}×{} (camera.toml {}×{})",
            info.width, info.height, toml.width, toml.height
        ));
    }
    for (name, graph, file) in [
        ("fx", fx, toml.fx),
        ("fy", fy, toml.fy),
        ("cx", cx, toml.cx),
        ("cy", cy, toml.cy),
    ] {
        if (graph - file).abs() > 1e-6 {
            changed.push(format!(
                "{name} {graph} px (camera.toml {file}, {:+.1} px)",
                graph - file
            ));
        }
    }
    Ok((camera, changed))
}

/// The first `camera_info` heard on `topic` within `wait` (`None`: none came).
pub fn wait_for(node: &Ros2Node, topic: &str, wait: Duration) -> Result<Option<CameraInfo>, Ros2Error> {
    let slot: Arc<Mutex<Option<CameraInfo>>> = Arc::default();
    let into = slot.clone();
    node.subscribe(
        &Topic {
            name: topic,
            ty: &schema::CAMERA_INFO,
            qos: Qos::SENSOR_DATA,
        },
        move |bytes| {
            if let (Ok(info), Ok(mut s)) = (read_camera_info(bytes), into.lock()) {
                s.get_or_insert(info);
            }
        },
    )?;
    let deadline = Instant::now() + wait;
    loop {
        if let Some(info) = slot.lock().ok().and_then(|s| s.clone()) {
            return Ok(Some(info));
        }
        if Instant::now() >= deadline {
            return Ok(None);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_core::config::ConfigSet;

    fn dir() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config")
    }

    fn toml() -> CameraConfig {
        ConfigSet::load(&dir()).expect("config").camera
    }

    fn ros2(rectified: bool) -> Ros2Config {
        let mut r = Ros2Config::load(&dir()).expect("ros2.toml");
        r.camera_info_rectified = rectified;
        r
    }

    fn info(k: [f64; 9], d: Vec<f64>) -> CameraInfo {
        CameraInfo {
            t: 0.0,
            frame_id: "camera".into(),
            width: 640,
            height: 480,
            distortion_model: "plumb_bob".into(),
            d,
            k,
            // The rectified image's projection: other intrinsics than K, to tell them apart.
            p: [380.0, 0.0, 318.0, 0.0, 0.0, 385.0, 242.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning: (0, 0),
            roi: [0; 4],
        }
    }

    #[test]
    fn the_graphs_intrinsics_replace_camera_toml_and_the_differences_are_named() {
        let file = toml();
        let k = [400.0, 0.0, 321.5, 0.0, 410.0, 239.5, 0.0, 0.0, 1.0];
        let (camera, changed) =
            apply(&info(k, vec![0.0; 5]), "/camera/camera_info", &file, &ros2(false)).expect("apply");
        assert_eq!(
            (camera.fx, camera.fy, camera.cx, camera.cy),
            (400.0, 410.0, 321.5, 239.5)
        );
        assert_eq!(camera.mount.z, file.mount.z, "the mount stays camera.toml's");
        // camera.toml: fx = fy = 460, cx = 320, cy = 240: all four differ.
        assert_eq!(changed.len(), 4, "{changed:?}");
        assert!(
            changed[0].contains("fx 400") && changed[0].contains("-60.0 px"),
            "{changed:?}"
        );
        // The same values as camera.toml: nothing to say.
        let same = [file.fx, 0.0, file.cx, 0.0, file.fy, file.cy, 0.0, 0.0, 1.0];
        assert!(apply(&info(same, vec![]), "t", &file, &ros2(false))
            .expect("apply")
            .1
            .is_empty());
    }

    #[test]
    fn a_distorted_or_uncalibrated_camera_is_refused_with_the_fix() {
        let file = toml();
        let k = [400.0, 0.0, 320.0, 0.0, 400.0, 240.0, 0.0, 0.0, 1.0];
        let e =
            apply(&info(k, vec![0.1, 0.0, 0.0, 0.0, 0.0]), "/c", &file, &ros2(false)).expect_err("distorted");
        assert!(
            e.to_string().contains("plumb_bob") && e.to_string().contains("image_rect_color"),
            "{e}"
        );
        assert!(e.to_string().contains("camera_info_rectified = true"), "{e}");
        let zero = [0.0, 0.0, 320.0, 0.0, 0.0, 240.0, 0.0, 0.0, 1.0];
        let e = apply(&info(zero, vec![]), "/c", &file, &ros2(false)).expect_err("uncalibrated");
        assert!(matches!(e, CameraInfoError::NoFocalLength { .. }), "{e}");
        let mut binned = info(k, vec![]);
        binned.binning = (2, 2);
        let e = apply(&binned, "/c", &file, &ros2(false)).expect_err("binned");
        assert!(matches!(e, CameraInfoError::Binned { .. }), "{e}");
    }

    #[test]
    fn a_rectified_image_takes_p_and_ignores_the_raw_distortion() {
        let k = [400.0, 0.0, 320.0, 0.0, 400.0, 240.0, 0.0, 0.0, 1.0];
        let distorted = info(k, vec![0.1, -0.02, 0.0, 0.0, 0.0]);
        let (camera, _) = apply(&distorted, "/c", &toml(), &ros2(true)).expect("rectified");
        // info()'s P, not its K.
        assert_eq!(
            (camera.fx, camera.fy, camera.cx, camera.cy),
            (380.0, 385.0, 318.0, 242.0)
        );
    }
}
