//! tf2_msgs/TFMessage: what `/tf_static` carries, each transform a parent frame, a child frame and
//! the child's pose in the parent (translation in metres, rotation as a unit quaternion x, y, z, w).

use super::cdr::{CdrError, CdrReader, CdrWriter};
use super::messages::{header, read_header};

/// One geometry_msgs/TransformStamped: `child`'s pose in `parent`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTransform {
    pub t: f64,
    pub parent: String,
    pub child: String,
    pub translation: [f64; 3],
    /// x, y, z, w (ROS's order).
    pub rotation: [f64; 4],
}

/// The least bytes one TransformStamped takes on the wire (two empty strings, seven f64): a count
/// that could not fit in what is left is refused before anything is allocated.
const MIN_TRANSFORM_BYTES: usize = 8 + 5 + 5 + 7 * 8;

pub fn read_tf_message(bytes: &[u8]) -> Result<Vec<FrameTransform>, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let n = r.count(MIN_TRANSFORM_BYTES)?;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let (t, parent) = read_header(&mut r)?;
        let child = r.string()?;
        let translation = r.f64s::<3>()?;
        let rotation = r.f64s::<4>()?;
        out.push(FrameTransform {
            t,
            parent,
            child,
            translation,
            rotation,
        });
    }
    Ok(out)
}

/// A TFMessage of `transforms`: what a robot_state_publisher would send (the tests' peers use it).
pub fn tf_message(transforms: &[FrameTransform]) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.u32(u32::try_from(transforms.len()).unwrap_or(u32::MAX));
    for x in transforms {
        header(&mut w, x.t, &x.parent);
        w.string(&x.child);
        w.f64s(&x.translation);
        w.f64s(&x.rotation);
    }
    w.finish()
}
