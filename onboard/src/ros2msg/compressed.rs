//! sensor_msgs/CompressedImage, as image_transport's `compressed` plugin publishes it: a JPEG or a
//! PNG of the camera's frame, for robots whose camera driver publishes only compressed frames.
//!
//! The codec is told by the payload's magic bytes, not by `format`: image_transport writes there the
//! raw image's encoding before compression (`bgr8; jpeg compressed bgr8`), and a JPEG or PNG holds
//! its colours in its own order whatever that says. Untrusted bytes: the decoder is limited to the
//! camera model's size before it allocates, and everything it refuses is an error, never a panic.

use super::cdr::{CdrError, CdrReader, CdrWriter};
use super::messages::{header, read_header};
use image::{ImageFormat, ImageReader, Limits};
use std::io::Cursor;
use terrapn_core::sensors::CameraFrame;

/// The header's stamp, `format` and the compressed bytes of one message.
struct Compressed<'a> {
    t: f64,
    format: String,
    data: &'a [u8],
}

fn read(bytes: &[u8]) -> Result<Compressed<'_>, CdrError> {
    let mut r = CdrReader::new(bytes)?;
    let (t, _) = read_header(&mut r)?;
    let format = r.string()?;
    let data = r.bytes_seq()?;
    Ok(Compressed { t, format, data })
}

/// A decoder over `data` that accepts only JPEG and PNG, told by their magic bytes.
fn reader(data: &[u8]) -> Result<ImageReader<Cursor<&[u8]>>, CdrError> {
    let codec = image::guess_format(data).map_err(|e| CdrError::Image(e.to_string()))?;
    if !matches!(codec, ImageFormat::Jpeg | ImageFormat::Png) {
        return Err(CdrError::Image(format!(
            "{codec:?}; the robot reads JPEG or PNG (image_transport's `compressed`)"
        )));
    }
    Ok(ImageReader::with_format(Cursor::new(data), codec))
}

/// The camera frame of a sensor_msgs/CompressedImage, decoded to RGB. `max` (width, height) bounds
/// what the decoder may allocate: the camera model's size, which a frame must match anyway.
pub fn read_compressed_frame(bytes: &[u8], max: (u32, u32)) -> Result<CameraFrame, CdrError> {
    let message = read(bytes)?;
    let mut limits = Limits::default();
    limits.max_image_width = Some(max.0);
    limits.max_image_height = Some(max.1);
    // The decoded RGBA worst case of the largest frame allowed, and the decoder's own buffers.
    limits.max_alloc = Some(u64::from(max.0) * u64::from(max.1) * 8 + (1 << 20));
    let mut decoder = reader(message.data)?;
    decoder.limits(limits);
    let image = decoder
        .decode()
        .map_err(|e| CdrError::Image(e.to_string()))?
        .into_rgb8();
    Ok(CameraFrame { t: message.t, image })
}

/// A CompressedImage's `format`, width and height, read from the codec's header without decoding
/// the pixels (what a bring-up check reports).
pub fn read_compressed_layout(bytes: &[u8]) -> Result<(String, u32, u32), CdrError> {
    let message = read(bytes)?;
    let (width, height) = reader(message.data)?
        .into_dimensions()
        .map_err(|e| CdrError::Image(e.to_string()))?;
    Ok((message.format, width, height))
}

/// sensor_msgs/CompressedImage of already compressed `data` (a stand-in camera driver in tests).
pub fn compressed_image(t: f64, format: &str, data: &[u8], frame: &str) -> Vec<u8> {
    let mut w = CdrWriter::with_capacity(64 + data.len());
    header(&mut w, t, frame);
    w.string(format);
    w.bytes_seq(data);
    w.finish()
}
