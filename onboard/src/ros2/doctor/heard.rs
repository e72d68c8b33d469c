//! What a bring-up check heard on one topic: how many messages, when, of which type, in which
//! frame, stamped how far from this machine's clock, and for images their layout. Filled from
//! Zenoh's thread, so each update is a short lock; bounded whatever the publisher's rate.

use crate::ros2::names::type_of_key;
use crate::ros2msg::messages::{read_image_layout, read_stamp_and_frame};

/// At most this many stamp offsets are kept (the median of the newest is reported).
const MAX_OFFSETS: usize = 2048;

#[derive(Debug, Clone, Default)]
pub struct Heard {
    pub count: u64,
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
    /// An image's encoding, width and height.
    pub image: Option<(String, u32, u32)>,
}

impl Heard {
    /// Take one sample that arrived at `now` (s), an image if `is_image`.
    pub fn take(&mut self, key: &str, payload: &[u8], now: f64, is_image: bool) {
        self.count += 1;
        self.first.get_or_insert(now);
        self.last = Some(now);
        if let Some((ty, hash)) = type_of_key(key) {
            if self.dds_type.as_deref() != Some(ty) {
                self.dds_type = Some(ty.to_string());
            }
            if self.type_hash.as_deref() != Some(hash) {
                self.type_hash = Some(hash.to_string());
            }
        }
        match read_stamp_and_frame(payload) {
            Ok((stamp, frame)) => {
                if self.offsets.len() >= MAX_OFFSETS {
                    self.offsets.remove(0);
                }
                self.offsets.push(stamp - now);
                if self.frame_id.as_deref() != Some(frame.as_str()) {
                    self.frame_id = Some(frame);
                }
            }
            Err(e) => self.failed(e.to_string()),
        }
        if is_image {
            match read_image_layout(payload) {
                Ok(layout) => self.image = Some(layout),
                Err(e) => self.failed(e.to_string()),
            }
        }
    }

    fn failed(&mut self, why: String) {
        self.undecodable += 1;
        self.first_error.get_or_insert(why);
    }

    /// Messages per second between the first and the last arrival (`None` below two messages).
    pub fn rate_hz(&self) -> Option<f64> {
        match (self.first, self.last) {
            (Some(a), Some(b)) if self.count >= 2 && b > a => Some((self.count - 1) as f64 / (b - a)),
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
            h.take(
                key,
                &header(97, 500_000_000 + k as u32 * 100_000_000, "odom"),
                now,
                false,
            );
        }
        assert_eq!(h.count, 5);
        assert!((h.rate_hz().expect("rate") - 10.0).abs() < 1e-9);
        assert!((h.stamp_offset().expect("offset") + 2.5).abs() < 1e-6);
        assert_eq!(h.dds_type.as_deref(), Some("nav_msgs::msg::dds_::Odometry_"));
        assert_eq!(h.type_hash.as_deref(), Some("TypeHashNotSupported"));
        assert_eq!(h.frame_id.as_deref(), Some("odom"));
        // Garbage is counted with its reason, not taken.
        h.take(key, &[1, 2, 3], 101.0, false);
        assert_eq!((h.count, h.undecodable), (6, 1));
        assert!(h.first_error.is_some());
    }
}
