//! The robot's fixed frames as `/tf_static` gives them: a tree of parent → child transforms, and
//! the pose of one frame in another along it, as tf2's `lookupTransform` finds it (up from each
//! frame to their common root, then back down).
//!
//! Bounded against a hostile or broken publisher: at most [`MAX_FRAMES`] frames are kept (a
//! newer transform of a known child replaces the older; new frames beyond the bound are dropped
//! and counted), and a walk up the tree stops at that many steps, so a loop in the "tree" is an
//! error, not a hang.

use crate::ros2msg::tf::FrameTransform;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use std::collections::HashMap;

/// More frames than any robot's URDF has (a Husky with its arm has about 60).
pub const MAX_FRAMES: usize = 1024;

/// The longest frame id kept (bytes): ROS names are at most 255, and a hostile publisher's
/// megabyte names must not fill the tree.
pub const MAX_FRAME_ID_BYTES: usize = 255;

/// How far from unit length a quaternion may be and still be taken (normalised): tf2 accepts
/// rounding in what a URDF's rpy produces, not a quaternion of zeros.
const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TfError {
    #[error(
        "no frame `{frame}` on /tf_static (it has {known}); publish the robot's URDF with \
         robot_state_publisher, or name the right frame in ros2.toml ([frames] base, or the \
         camera_info's frame_id)"
    )]
    UnknownFrame { frame: String, known: String },
    #[error(
        "`{from}` and `{to}` are not connected on /tf_static (their roots are `{from_root}` and \
         `{to_root}`); the camera's links must hang from the robot's in the URDF"
    )]
    NotConnected {
        from: String,
        to: String,
        from_root: String,
        to_root: String,
    },
    #[error("/tf_static has a loop through `{frame}`: a frame is its own ancestor")]
    Loop { frame: String },
    #[error("/tf_static: a frame id of {bytes} bytes (at most {MAX_FRAME_ID_BYTES})")]
    LongFrameId { bytes: usize },
    #[error("/tf_static: a message that is not a tf2_msgs/TFMessage ({reason})")]
    Undecodable { reason: String },
    #[error(
        "/tf_static {parent} → {child}: rotation {rotation:?} (x, y, z, w) is not a unit quaternion \
         and translation {translation:?} must be finite"
    )]
    BadTransform {
        parent: String,
        child: String,
        rotation: [f64; 4],
        translation: [f64; 3],
    },
}

/// Parent and pose of each child frame.
#[derive(Debug, Default)]
pub struct TfTree {
    parent_of: HashMap<String, (String, Isometry3<f64>)>,
    /// New frames dropped because the tree was full.
    pub dropped: u64,
}

/// The pose a transform gives, or why it cannot be one.
fn isometry(x: &FrameTransform) -> Result<Isometry3<f64>, TfError> {
    let [qx, qy, qz, qw] = x.rotation;
    let q = Quaternion::new(qw, qx, qy, qz);
    let finite = x.rotation.iter().chain(&x.translation).all(|v| v.is_finite());
    if !finite || (q.norm() - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(TfError::BadTransform {
            parent: x.parent.clone(),
            child: x.child.clone(),
            rotation: x.rotation,
            translation: x.translation,
        });
    }
    let [tx, ty, tz] = x.translation;
    Ok(Isometry3::from_parts(
        Translation3::new(tx, ty, tz),
        UnitQuaternion::from_quaternion(q),
    ))
}

impl TfTree {
    /// Take one transform (a later one of the same child replaces it); a malformed one is an error
    /// and changes nothing.
    pub fn insert(&mut self, x: &FrameTransform) -> Result<(), TfError> {
        let bytes = x.parent.len().max(x.child.len());
        if bytes > MAX_FRAME_ID_BYTES {
            return Err(TfError::LongFrameId { bytes });
        }
        let pose = isometry(x)?;
        if !self.parent_of.contains_key(&x.child) && self.parent_of.len() >= MAX_FRAMES {
            self.dropped += 1;
            return Ok(());
        }
        self.parent_of.insert(x.child.clone(), (x.parent.clone(), pose));
        Ok(())
    }

    pub fn is_empty(&self) -> bool {
        self.parent_of.is_empty()
    }

    /// Whether `frame` is in the tree, as a child or as a parent.
    pub fn knows(&self, frame: &str) -> bool {
        self.parent_of.contains_key(frame) || self.parent_of.values().any(|(p, _)| p == frame)
    }

    /// `frame`'s pose in its root frame, and that root.
    fn to_root(&self, frame: &str) -> Result<(String, Isometry3<f64>), TfError> {
        let mut pose = Isometry3::identity();
        let mut at = frame;
        for _ in 0..=MAX_FRAMES {
            match self.parent_of.get(at) {
                None => return Ok((at.to_string(), pose)),
                Some((parent, parent_from_child)) => {
                    pose = parent_from_child * pose;
                    at = parent;
                }
            }
        }
        Err(TfError::Loop {
            frame: frame.to_string(),
        })
    }

    /// The pose of `child` in `parent` (`parent_from_child`: a point in `child`'s frame, mapped to
    /// `parent`'s).
    pub fn lookup(&self, parent: &str, child: &str) -> Result<Isometry3<f64>, TfError> {
        for frame in [parent, child] {
            if !self.knows(frame) {
                let mut known: Vec<&str> = self
                    .parent_of
                    .iter()
                    .flat_map(|(child, (parent, _))| [child.as_str(), parent.as_str()])
                    .collect();
                known.sort_unstable();
                known.dedup();
                known.truncate(12);
                return Err(TfError::UnknownFrame {
                    frame: frame.to_string(),
                    known: if known.is_empty() {
                        "no frames".into()
                    } else {
                        format!("frames {}", known.join(", "))
                    },
                });
            }
        }
        let (parent_root, root_from_parent) = self.to_root(parent)?;
        let (child_root, root_from_child) = self.to_root(child)?;
        if parent_root != child_root {
            return Err(TfError::NotConnected {
                from: parent.to_string(),
                to: child.to_string(),
                from_root: parent_root,
                to_root: child_root,
            });
        }
        Ok(root_from_parent.inverse() * root_from_child)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Point3, Vector3};

    fn tf(parent: &str, child: &str, t: [f64; 3], rpy_deg: [f64; 3]) -> FrameTransform {
        let [r, p, y] = rpy_deg.map(f64::to_radians);
        let q = UnitQuaternion::from_euler_angles(r, p, y);
        FrameTransform {
            t: 0.0,
            parent: parent.into(),
            child: child.into(),
            translation: t,
            rotation: [q.i, q.j, q.k, q.w],
        }
    }

    /// base_footprint → base_link (0.1 m up) → mast (0.2 m ahead, turned 90° left) → camera (0.5 m
    /// along the mast's x, which is the robot's y): by hand the camera sits at (0.2, 0.5, 0.1) in
    /// base_footprint and its x axis points along the robot's y. From the camera back to base_link
    /// is the inverse; a sibling branch (an IMU under base_link) is reached through their parent.
    #[test]
    fn a_chain_is_composed_as_derived_by_hand() {
        let mut tree = TfTree::default();
        for x in [
            tf("base_footprint", "base_link", [0.0, 0.0, 0.1], [0.0; 3]),
            tf("base_link", "mast", [0.2, 0.0, 0.0], [0.0, 0.0, 90.0]),
            tf("mast", "camera", [0.5, 0.0, 0.0], [0.0; 3]),
            tf("base_link", "imu", [-0.1, 0.0, 0.05], [0.0; 3]),
        ] {
            tree.insert(&x).expect("insert");
        }
        let cam = tree.lookup("base_footprint", "camera").expect("chain");
        let at = cam * Point3::origin();
        assert!((at.coords - Vector3::new(0.2, 0.5, 0.1)).norm() < 1e-12, "{at}");
        let x_axis = cam * Vector3::x();
        assert!((x_axis - Vector3::y()).norm() < 1e-12, "{x_axis}");
        let back = tree.lookup("camera", "base_footprint").expect("inverse");
        assert!((back * cam).translation.vector.norm() < 1e-12);
        // The IMU seen from the camera: IMU at (−0.1, 0, 0.15) in base_footprint; in the camera's
        // frame (x along robot y, y along robot −x) that is x = 0 − 0.5, y = −(−0.1 − 0.2).
        let imu = tree.lookup("camera", "imu").expect("sibling") * Point3::origin();
        assert!(
            (imu.coords - Vector3::new(-0.5, 0.3, 0.05)).norm() < 1e-12,
            "{imu}"
        );
    }

    #[test]
    fn missing_frames_loops_and_bad_quaternions_are_named() {
        let mut tree = TfTree::default();
        tree.insert(&tf("base_link", "camera_link", [0.0; 3], [0.0; 3]))
            .expect("insert");
        tree.insert(&tf("odom_wrong", "lonely", [0.0; 3], [0.0; 3]))
            .expect("insert");
        let e = tree.lookup("base_link", "camera_optical").expect_err("missing");
        assert!(
            matches!(&e, TfError::UnknownFrame { frame, known } if frame == "camera_optical" && known.contains("camera_link")),
            "{e}"
        );
        let e = tree.lookup("base_link", "lonely").expect_err("apart");
        assert!(matches!(e, TfError::NotConnected { .. }), "{e}");
        tree.insert(&tf("camera_link", "base_link", [0.0; 3], [0.0; 3]))
            .expect("insert");
        let e = tree.lookup("base_link", "camera_link").expect_err("loop");
        assert!(matches!(e, TfError::Loop { .. }), "{e}");
        let mut zero = tf("base_link", "x", [0.0; 3], [0.0; 3]);
        zero.rotation = [0.0; 4];
        assert!(matches!(tree.insert(&zero), Err(TfError::BadTransform { .. })));
        let mut nan = tf("base_link", "x", [0.0; 3], [0.0; 3]);
        nan.translation[1] = f64::NAN;
        assert!(tree.insert(&nan).is_err());
        let long = tf(&"b".repeat(MAX_FRAME_ID_BYTES + 1), "x", [0.0; 3], [0.0; 3]);
        assert!(matches!(tree.insert(&long), Err(TfError::LongFrameId { .. })));
        // A root is named among the frames it knows (the fix may be to name it in [frames] base).
        let e = TfTree::default().lookup("base_link", "x").expect_err("empty");
        assert!(e.to_string().contains("no frames"), "{e}");
        let e = tree
            .lookup("base_footprint", "camera_link")
            .expect_err("missing root");
        assert!(e.to_string().contains("odom_wrong"), "{e}");
    }

    #[test]
    fn the_tree_keeps_at_most_max_frames_and_replaces_a_known_child() {
        let mut tree = TfTree::default();
        for i in 0..MAX_FRAMES + 10 {
            tree.insert(&tf("root", &format!("f{i}"), [0.0; 3], [0.0; 3]))
                .expect("insert");
        }
        assert_eq!(tree.parent_of.len(), MAX_FRAMES);
        assert_eq!(tree.dropped, 10);
        // A newer pose of a known child still lands.
        tree.insert(&tf("root", "f0", [1.0, 0.0, 0.0], [0.0; 3]))
            .expect("insert");
        let x = tree.lookup("root", "f0").expect("f0").translation.vector.x;
        assert_eq!(x, 1.0);
    }
}
