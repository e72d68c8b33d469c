//! The doctor's row for the camera's mount: what `run` would take from `/tf_static`, or why it
//! would refuse to start, judged with the same lookup and checks as `run`'s.

use super::diagnose::Problem;
use super::heard::Heard;
use super::InputRow;
use crate::ros2::camera_mount::{self, Chain, TfListener};
use std::time::Duration;
use terrapn_core::config::{CameraConfig, Ros2Config};

/// The `tf_static` row (none when the mount is not read: `tf` is `None`) and the sentence on where
/// the mount comes from, for the camera named by the camera_info heard (else `frames.camera`).
pub fn judge(
    camera: &CameraConfig,
    ros2: &Ros2Config,
    tf: Option<&TfListener>,
    heard: &[Heard],
) -> (Option<InputRow>, String) {
    let Some(tf) = tf else {
        return (None, "the mount from camera.toml".into());
    };
    let frame = heard
        .iter()
        .find_map(|h| h.camera_info.as_ref())
        .map(|info| info.frame_id.clone())
        .filter(|f| !f.is_empty())
        .unwrap_or_else(|| ros2.frames.camera.clone());
    let (row, said) = mount_row(camera, ros2, tf, &frame);
    (Some(row), said)
}

/// The `tf_static` row and the sentence on where the mount comes from, for the camera whose
/// optical frame is `frame`.
fn mount_row(camera: &CameraConfig, ros2: &Ros2Config, tf: &TfListener, frame: &str) -> (InputRow, String) {
    let chain = Chain {
        topic: &ros2.topics.tf_static,
        base: &ros2.frames.base,
        camera: frame,
    };
    let mut row = InputRow {
        input: "tf_static",
        topic: chain.topic.to_string(),
        required: false,
        heard: tf.messages(),
        dds_type: None,
        type_hash: None,
        rate_hz: None,
        frame_id: None,
        stamp_offset_s: None,
        image: None,
        problems: Vec::new(),
    };
    let refused = |e: String| Problem {
        what: format!("tf_static: `run` would refuse it: {e}"),
        fix: "see above; or set tf_static_wait_s = 0 in ros2.toml to use camera.toml's mount".into(),
        blocks_driving: true,
    };
    // The listening is over: what was heard is all there is.
    let said = match tf.chain(&chain, Duration::ZERO) {
        Ok(None) => format!("the mount from camera.toml (nothing heard on {})", chain.topic),
        Ok(Some(pose)) => match camera_mount::apply(&pose, &chain, camera) {
            Ok((with, d)) => {
                row.frame_id = Some(frame.to_string());
                format!(
                    "the mount from {}: {}",
                    chain.name(),
                    camera_mount::describe(&with.mount, &d)
                )
            }
            Err(e) => {
                row.problems.push(refused(e.to_string()));
                "no mount: `run` would refuse to start".into()
            }
        },
        Err(e) => {
            row.problems.push(refused(e.to_string()));
            "no mount: `run` would refuse to start".into()
        }
    };
    (row, said)
}
