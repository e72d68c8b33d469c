//! ROS 2 over Zenoh, in rmw_zenoh's wire format, without a ROS install: the robot joins a ROS 2
//! graph as a node, reads its sensors from the usual topics and publishes its commands and cost
//! maps, so a robot running ROS 2 Jazzy or Humble with `RMW_IMPLEMENTATION=rmw_zenoh_cpp` needs no
//! bridge. The reference is ros2/rmw_zenoh's `docs/design.md` and its sources (see [`graph`]).
//!
//! - [`names`]: topic → key (`<domain>/<topic>/<DDS type>/<type hash>`).
//! - [`attachment`]: the sequence number, timestamp and GID every sample carries.
//! - [`graph`]: liveliness tokens, so ROS 2 tools see the node and its topics.
//! - [`node`]: the session, publishers and subscriptions.
//! - [`source`]: the graph's sensor topics as the runtime's sensor source.
//! - [`camera_info`]: the camera's size and intrinsics from the graph, over camera.toml's.
//! - [`camera_mount`], [`tf_tree`]: the camera's mount from `/tf_static`, over camera.toml's.
//! - [`outputs`]: `cmd_vel`, the terrain OccupancyGrid and the camera cost image.
//! - [`drive`]: the runtime going to a goal on the graph, or watching a person drive it.
//! - [`collect`]: the collection's maneuvers inside the operator's area.
//! - [`doctor`]: a bring-up check of every input, each problem with its fix.
//!
//! Messages are CDR ([`crate::ros2msg`]), checked against the Python `rosbags` package; the
//! attachment against eclipse-zenoh's own serializer.

pub mod attachment;
pub mod camera_info;
pub mod camera_mount;
pub mod collect;
pub mod doctor;
pub mod drive;
pub mod graph;
pub mod names;
pub mod node;
pub mod outputs;
pub mod source;
pub mod tf_tree;

pub use drive::{drive, needs_camera, DriveMode, DriveOptions, DriveOutcome};
pub use node::{Ros2Error, Ros2Node};
