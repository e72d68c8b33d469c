//! Labels → samples: cut the centre-bottom patch of every frame (and, with `labels.toml:
//! far_patch_distances`, patches of farther ground), let the aligner label each once the
//! robot has driven over its ground, and hand labelled samples to the sample sink (the link's spool).
//!
//! Shared by data collection and by navigation runs that keep learning. It never waits for the
//! sink: while it is busy (the spool's compaction fsync), samples wait in a queue of
//! [`HAND_OVER_MAX`]; beyond that the oldest is lost and counted.

pub mod coverage;

use crate::labels::aligner::{Aligner, AlignerStats, PatchCandidate, VelocityHistory};
use crate::ports::SampleSink;
use std::collections::VecDeque;
use terrapn_core::config::ConfigSet;
use terrapn_core::geometry::CameraModel;
use terrapn_core::sensors::{CameraFrame, ImuSample, LidarOdometry, WheelOdometry};
use terrapn_protocol::Sample;

/// Speed bins of the coverage table (the trainer's `eval` bins the same way).
pub const SPEED_BINS: usize = 3;

/// Samples waiting for a busy spool; beyond this the oldest is lost (and counted).
pub const HAND_OVER_MAX: usize = 256;

/// The coverage table's row for samples that carry no surface name.
pub const UNNAMED_SURFACE: &str = "(unnamed)";

pub struct SampleRecorder {
    aligner: Aligner,
    n: u32,
    corner: (u32, u32),
    /// The ground at the patch centre, in the robot frame.
    pub patch_ground: (f64, f64),
    /// The far patches (`labels.toml: far_patch_distances`): top-left corner and ground point.
    far: Vec<((u32, u32), (f64, f64))>,
    latest_odom: Option<WheelOdometry>,
    hand_over: VecDeque<Sample>,
    robot_id: String,
    local: Option<std::fs::File>,
    pub written: u64,
    pub lost_busy_spool: u64,
    /// Labelled samples per surface (ground truth, when known) and speed bin.
    pub coverage: coverage::SurfaceSpeedCoverage,
}

impl SampleRecorder {
    pub fn new(
        config: &ConfigSet,
        camera: &CameraModel,
        local: Option<std::fs::File>,
    ) -> anyhow::Result<Self> {
        let n = config.perception.patch_size;
        let (u0, v0) = camera.center_bottom_patch(n);
        let patch_ground = camera
            .pixel_to_ground(
                f64::from(u0) + f64::from(n) / 2.0,
                f64::from(v0) + f64::from(n) / 2.0,
            )
            .ok_or_else(|| anyhow::anyhow!("the centre-bottom patch sees no ground: check camera.toml"))?;
        let far = config
            .labels
            .far_patch_distances
            .iter()
            .map(|&d| far_patch(camera, n, d))
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Self {
            aligner: Aligner::new(
                &config.labels,
                config.sensors.imu.rate_hz,
                VelocityHistory {
                    count: n as usize / 2,
                    period: 1.0 / config.navigation.control_rate_hz,
                },
            ),
            n,
            corner: (u0, v0),
            patch_ground,
            far,
            latest_odom: None,
            hand_over: VecDeque::new(),
            robot_id: config.link.robot_id.clone(),
            local,
            written: 0,
            lost_busy_spool: 0,
            coverage: coverage::SurfaceSpeedCoverage::new(config.robot.v_max, SPEED_BINS),
        })
    }

    pub fn push_imu(&mut self, s: ImuSample) {
        self.aligner.push_imu(s);
    }
    pub fn push_odom(&mut self, o: WheelOdometry) {
        self.latest_odom = Some(o);
        self.aligner.push_odom(o);
    }
    pub fn push_lidar(&mut self, l: LidarOdometry) {
        self.aligner.push_lidar(l);
    }

    /// Offer a frame's centre-bottom patch and its far patches; `surface_at` names the ground truth
    /// surface at a ground point of the robot frame (diagnostics only; `None` on a real robot).
    pub fn add_frame(&mut self, frame: &CameraFrame, surface_at: &dyn Fn(f64, f64) -> Option<String>) {
        let Some(o) = self.latest_odom else { return };
        let odom_pose = self.aligner.odom_pose_at(frame.t).unwrap_or(o.pose);
        // By index: the aligner is borrowed mutably inside, and a frame at 10 Hz needs no new Vec.
        for i in 0..=self.far.len() {
            let ((u0, v0), ground) = if i == 0 {
                (self.corner, self.patch_ground)
            } else {
                self.far[i - 1]
            };
            let surface = surface_at(ground.0, ground.1);
            let patch = image::imageops::crop_imm(&frame.image, u0, v0, self.n, self.n).to_image();
            self.aligner.add_patch(PatchCandidate {
                t: frame.t,
                patch_rgb: patch.into_raw(),
                ground: odom_pose.transform_point(ground.0, ground.1),
                surface,
            });
        }
    }

    /// Label what can be labelled by `now`, and hand it to the sink if it is free.
    pub fn poll(&mut self, now: f64, sink: &dyn SampleSink) {
        for labelled in self.aligner.poll(now) {
            let c = labelled.candidate;
            let sample = Sample {
                seq: 0,
                // The label's moment, not the frame's: a far patch's frame comes seconds before
                // the crossing, and the trainer's split must keep every view of one crossing (one
                // label window) on the same side.
                t: labelled.crossed_at,
                patch_size: self.n as u16,
                patch_rgb: c.patch_rgb,
                velocities: labelled.velocities,
                label: labelled.label,
                surface: c.surface,
            };
            // A robot without a surface name (no `--label-surface`) still wants its speed bins.
            let surface = sample.surface.as_deref().unwrap_or(UNNAMED_SURFACE);
            self.coverage.add(surface, sample.speed());
            self.hand_over.push_back(sample);
            if self.hand_over.len() > HAND_OVER_MAX {
                self.hand_over.pop_front();
                self.lost_busy_spool += 1;
            }
        }
        self.flush(sink, false);
    }

    /// Hand over everything queued, waiting for a busy sink: for the end of a run.
    pub fn finish(&mut self, sink: &dyn SampleSink) {
        self.flush(sink, true);
    }

    /// Hand the queue to the sink; each sample it takes (numbered) is counted and, with a local
    /// file, appended there under the same seq.
    fn flush(&mut self, sink: &dyn SampleSink, wait: bool) {
        let (local, robot_id, written) = (&mut self.local, &self.robot_id, &mut self.written);
        // The local copy carries the spool's epoch, so importing it into a store that also got the
        // samples over the link stores each sample once.
        let epoch = if local.is_some() { sink.epoch() } else { 0 };
        sink.append(&mut self.hand_over, wait, &mut |sample| {
            *written += 1;
            if let Some(file) = local.as_mut() {
                if let Err(e) = write_local(file, robot_id, epoch, sample) {
                    tracing::error!("local samples file: {e:#}");
                }
            }
        });
    }

    pub fn stats(&self) -> AlignerStats {
        self.aligner.stats
    }
}

/// The n×n patch centred on the ground `distance` m straight ahead: its top-left corner and the
/// ground point it is labelled by. An error names the key when the camera does not see that ground.
fn far_patch(camera: &CameraModel, n: u32, distance: f64) -> anyhow::Result<((u32, u32), (f64, f64))> {
    let not_seen = || {
        anyhow::anyhow!(
            "labels.toml: far_patch_distances: ground {distance} m ahead is not in the camera's image (camera.toml)"
        )
    };
    let (u, v) = camera.ground_to_pixel(distance, 0.0).ok_or_else(not_seen)?;
    let half = f64::from(n) / 2.0;
    let (w, h) = (f64::from(camera.width), f64::from(camera.height));
    if u - half < 0.0 || v - half < 0.0 || u + half > w || v + half > h {
        return Err(not_seen());
    }
    Ok((
        ((u - half).round() as u32, (v - half).round() as u32),
        (distance, 0.0),
    ))
}

/// Append one sample to a local file as a length-prefixed (u32 LE) wire `SampleBatch` of one: the same
/// bytes the link would send, so the trainer decodes them with the same checks.
pub fn write_local(
    file: &mut std::fs::File,
    robot_id: &str,
    epoch: u64,
    sample: &Sample,
) -> anyhow::Result<()> {
    use std::io::Write;
    let batch = terrapn_protocol::SampleBatch {
        robot_id: robot_id.into(),
        epoch,
        floor_seq: 1,
        samples: vec![sample.clone()],
    };
    let bytes = terrapn_protocol::encode(&batch)?;
    file.write_all(&(bytes.len() as u32).to_le_bytes())?;
    file.write_all(&bytes)?;
    Ok(())
}
