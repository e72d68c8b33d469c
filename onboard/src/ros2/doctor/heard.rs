//! What a bring-up check heard on one topic: how many messages, when, of which type, in which
//! frame, stamped how far from the robot's clock (the system's, or a simulator's `/clock`), and for
//! images their layout. Filled from Zenoh's thread, so each update is a short lock; bounded
//! whatever the publisher's rate.

use crate::ros2::names::type_of_key;
use crate::ros2msg::cdr::CdrError;
use crate::ros2msg::compressed::read_compressed_layout;
use crate::ros2msg::messages::{
    read_camera_info, read_clock, read_image_layout, read_stamp_and_frame, CameraInfo,
};

/// How an input's payload is laid out, for what can be read of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// A std_msgs/Header first.
    Header,
    /// A sensor_msgs/Image.
    Image,
    /// A sensor_msgs/CompressedImage (its format string and the codec's width and height).
    CompressedImage,
    /// A rosgraph_msgs/Clock: no header; its time is kept as `clock`.
    Clock,
    /// A sensor_msgs/CameraInfo, kept whole (the robot's camera model would come from it).
    CameraInfo,
}

/// At most this many stamp offsets are kept (the median of the newest is reported).
const MAX_OFFSETS: usize = 2048;

#[derive(Debug, Clone, Default)]
pub struct Heard {
    pub count: u64,
    /// Messages that arrived with the robot's clock known (what the rate is counted on).
    pub timed: u64,
    /// Arrival times (s, this machine's clock) of the first and the last message.
    pub first: Option<f64>,
    pub last: Option<f64>,
    /// The publisher's DDS type name and type hash, from the last sample's key.
    pub dds_type: Option<String>,
    pub type_hash: Option<String>,
    pub frame_id: Option<String>,
    /// Header stamp − arrival time (s), newest last.
    pub offsets: Vec<f64>,
    /// Messages whose header (or image layout) could not be read, and the first reason.
    pub undecodable: u64,
    pub first_error: Option<String>,
    /// An image's encoding (a compressed one's format string), width and height.
    pub image: Option<(String, u32, u32)>,
    /// The last time a clock input said.
    pub clock: Option<f64>,
    /// The last camera_info.
    pub camera_info: Option<CameraInfo>,
}

impl Heard {
    /// Take one sample that arrived at `arrival` (s, this machine's clock). `clock_now` is the
    /// robot's clock then (the arrival time, or a simulator's latest `/clock`; `None`: not known
    /// yet): header stamps are compared with it, and rates are counted on it, as the watchdog
    /// counts them (a clock's own rate on the arrival times).
    pub fn take(&mut self, key: &str, payload: &[u8], arrival: f64, clock_now: Option<f64>, layout: Layout) {
        self.count += 1;
        let at = match layout {
            Layout::Clock => Some(arrival),
            _ => clock_now,
        };
        if let Some(at) = at {
            self.timed += 1;
            self.first.get_or_insert(at);
            self.last = Some(at);
        }
        if let Some((ty, hash)) = type_of_key(key) {
            if self.dds_type.as_deref() != Some(ty) {
                self.dds_type = Some(ty.to_string());
            }
            if self.type_hash.as_deref() != Some(hash) {
                self.type_hash = Some(hash.to_string());
            }
        }
        if let Err(e) = self.read(payload, clock_now, layout) {
            self.undecodable += 1;
            self.first_error.get_or_insert(e.to_string());
        }
    }

    /// What can be read of one payload (a message that fails counts once, whatever failed).
    fn read(&mut self, payload: &[u8], clock_now: Option<f64>, layout: Layout) -> Result<(), CdrError> {
        match layout {
            Layout::Clock => {
                self.clock = Some(read_clock(payload)?);
                return Ok(());
            }
            Layout::CameraInfo => self.camera_info = Some(read_camera_info(payload)?),
            Layout::Image => self.image = Some(read_image_layout(payload)?),
            Layout::CompressedImage => self.image = Some(read_compressed_layout(payload)?),
            Layout::Header => {}
        }
        let (stamp, frame) = read_stamp_and_frame(payload)?;
        if let Some(now) = clock_now {
            if self.offsets.len() >= MAX_OFFSETS {
                self.offsets.remove(0);
            }
            self.offsets.push(stamp - now);
        }
        if self.frame_id.as_deref() != Some(frame.as_str()) {
            self.frame_id = Some(frame);
        }
        Ok(())
    }

    /// Messages per second of the robot's clock between the first and the last arrival (`None`
    /// below two messages).
    pub fn rate_hz(&self) -> Option<f64> {
        match (self.first, self.last) {
            (Some(a), Some(b)) if self.timed >= 2 && b > a => Some((self.timed - 1) as f64 / (b - a)),
            _ => None,
        }
    }

    /// The median stamp offset (s).
    pub fn stamp_offset(&self) -> Option<f64> {
        if self.offsets.is_empty() {
            return None;
        }
        let mut sorted = self.offsets.clone();
        sorted.sort_by(f64::total_cmp);
        Some(sorted[sorted.len() / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A std_msgs/Header-first payload by hand: encapsulation, sec, nanosec, frame id.
    fn header(sec: i32, nanosec: u32, frame: &str) -> Vec<u8> {
        let mut b = vec![0, 1, 0, 0];
        b.extend_from_slice(&sec.to_le_bytes());
        b.extend_from_slice(&nanosec.to_le_bytes());
        b.extend_from_slice(&(frame.len() as u32 + 1).to_le_bytes());
        b.extend_from_slice(frame.as_bytes());
        b.push(0);
        b
    }

    #[test]
    fn rate_offset_type_and_frame_come_from_what_arrived() {
        let mut h = Heard::default();
        let key = "0/odom/nav_msgs::msg::dds_::Odometry_/TypeHashNotSupported";
        // Five messages 0.1 s apart, each stamped 2.5 s behind its arrival.
        for k in 0..5 {
            let now = 100.0 + 0.1 * f64::from(k);
            let payload = header(97, 500_000_000 + k as u32 * 100_000_000, "odom");
            h.take(key, &payload, now, Some(now), Layout::Header);
        }
        assert_eq!(h.count, 5);
        assert!((h.rate_hz().expect("rate") - 10.0).abs() < 1e-9);
        assert!((h.stamp_offset().expect("offset") + 2.5).abs() < 1e-6);
        assert_eq!(h.dds_type.as_deref(), Some("nav_msgs::msg::dds_::Odometry_"));
        assert_eq!(h.type_hash.as_deref(), Some("TypeHashNotSupported"));
        assert_eq!(h.frame_id.as_deref(), Some("odom"));
        // Garbage is counted with its reason, not taken.
        h.take(key, &[1, 2, 3], 101.0, Some(101.0), Layout::Header);
        assert_eq!((h.count, h.undecodable), (6, 1));
        assert!(h.first_error.is_some());
    }

    #[test]
    fn a_clock_has_no_header_and_keeps_its_time() {
        let mut c = Heard::default();
        // rosgraph_msgs/Clock of 12.25 s: encapsulation, sec 12, nanosec 250 000 000.
        let mut payload = vec![0, 1, 0, 0];
        payload.extend_from_slice(&12i32.to_le_bytes());
        payload.extend_from_slice(&250_000_000u32.to_le_bytes());
        c.take(
            "0/clock/rosgraph_msgs::msg::dds_::Clock_/x",
            &payload,
            5.0,
            None,
            Layout::Clock,
        );
        assert_eq!((c.count, c.undecodable, c.clock), (1, 0, Some(12.25)));
        assert!(c.offsets.is_empty() && c.frame_id.is_none());
        // With the robot's clock unknown, a header's stamp gives no offset but its frame is kept.
        let mut h = Heard::default();
        h.take("0/odom/a/b", &header(1, 0, "odom"), 5.0, None, Layout::Header);
        assert!(h.offsets.is_empty());
        assert_eq!(h.frame_id.as_deref(), Some("odom"));
    }
}
