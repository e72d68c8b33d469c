//! An MCAP file written on its own thread: the control loop hands each encoded message over a
//! bounded queue and never waits for the disk on a wall clock. When the queue is full, a wall-clock
//! run drops the message and counts it; a run on a virtual clock (the simulator as fast as it goes,
//! a replay) waits, since no deadline is at stake and a recording with holes would not replay.
//! A write error (a full disk) ends the writing, not the run: it is reported by [`McapLog::finish`].

use super::topics;
use crate::ros2msg::{schema, MessageType};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, SyncSender, TrySendError};
use std::thread::JoinHandle;

/// Messages waiting for the writer: with camera frames (0.9 MB each) at most ~60 MB.
pub const QUEUE_MESSAGES: usize = 64;

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("recording {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("recording {path}: {message}")]
    Mcap { path: PathBuf, message: String },
    #[error("recording {path}: the writer thread stopped")]
    WriterGone { path: PathBuf },
}

/// The log's channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Channel {
    Imu,
    WheelOdometry,
    LidarOdometry,
    Scan,
    Camera,
    Goal,
    CmdVel,
    CostmapImage,
    Cycle,
    Run,
}

impl Channel {
    const ALL: [Channel; 10] = [
        Channel::Imu,
        Channel::WheelOdometry,
        Channel::LidarOdometry,
        Channel::Scan,
        Channel::Camera,
        Channel::Goal,
        Channel::CmdVel,
        Channel::CostmapImage,
        Channel::Cycle,
        Channel::Run,
    ];

    /// Topic, and either a ROS 2 type (CDR) or a JSON schema.
    fn spec(self) -> (&'static str, Encoding) {
        match self {
            Channel::Imu => (topics::IMU, Encoding::Ros2(schema::IMU)),
            Channel::WheelOdometry => (topics::WHEEL_ODOMETRY, Encoding::Ros2(schema::ODOMETRY)),
            Channel::LidarOdometry => (topics::LIDAR_ODOMETRY, Encoding::Ros2(schema::ODOMETRY)),
            Channel::Scan => (topics::SCAN, Encoding::Ros2(schema::LASER_SCAN)),
            Channel::Camera => (topics::CAMERA, Encoding::Ros2(schema::IMAGE)),
            Channel::Goal => (topics::GOAL, Encoding::Ros2(schema::POSE_STAMPED)),
            Channel::CmdVel => (topics::CMD_VEL, Encoding::Ros2(schema::TWIST)),
            Channel::CostmapImage => (topics::COSTMAP_IMAGE, Encoding::Ros2(schema::IMAGE)),
            Channel::Cycle => (
                topics::CYCLE,
                Encoding::Json("terrapn/Cycle", super::cycle_record::SCHEMA),
            ),
            Channel::Run => (
                topics::RUN,
                Encoding::Json("terrapn/Run", super::run_info::SCHEMA),
            ),
        }
    }
}

enum Encoding {
    Ros2(MessageType),
    Json(&'static str, &'static str),
}

enum Entry {
    Message {
        channel: Channel,
        log_time_ns: u64,
        data: Vec<u8>,
    },
    Metadata {
        name: String,
        values: BTreeMap<String, String>,
    },
}

/// What the writer did.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct LogSummary {
    pub messages: u64,
    /// Messages dropped because the queue was full on a wall clock.
    pub dropped: u64,
}

pub struct McapLog {
    path: PathBuf,
    tx: Option<SyncSender<Entry>>,
    writer: Option<JoinHandle<Result<u64, RecordError>>>,
    wait_when_full: bool,
    dropped: u64,
}

impl McapLog {
    /// Create `path` (a `ros2`-profile MCAP file) and start its writer. `wait_when_full`: the run's
    /// clock is virtual, so a full queue waits instead of dropping.
    pub fn create(path: &Path, wait_when_full: bool) -> Result<Self, RecordError> {
        let file = std::fs::File::create(path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let (tx, rx) = sync_channel::<Entry>(QUEUE_MESSAGES);
        let owned = path.to_path_buf();
        let writer = std::thread::Builder::new()
            .name("terrapn-record".into())
            .spawn(move || write_all(BufWriter::new(file), &owned, rx))
            .map_err(|source| RecordError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            tx: Some(tx),
            writer: Some(writer),
            wait_when_full,
            dropped: 0,
        })
    }

    /// Queue one message stamped `t` seconds on the robot's clock.
    pub fn push(&mut self, channel: Channel, t: f64, data: Vec<u8>) {
        let entry = Entry::Message {
            channel,
            log_time_ns: (t.max(0.0) * 1e9).round() as u64,
            data,
        };
        self.send(entry);
    }

    pub fn metadata(&mut self, name: &str, values: BTreeMap<String, String>) {
        self.send(Entry::Metadata {
            name: name.to_string(),
            values,
        });
    }

    fn send(&mut self, entry: Entry) {
        let Some(tx) = &self.tx else { return };
        let sent = if self.wait_when_full {
            tx.send(entry).is_ok()
        } else {
            match tx.try_send(entry) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) => {
                    self.dropped += 1;
                    return;
                }
                Err(TrySendError::Disconnected(_)) => false,
            }
        };
        if !sent {
            // The writer stopped on an error; `finish` reports it.
            self.tx = None;
        }
    }

    /// Close the file (its summary and index written) and say what was written.
    pub fn finish(mut self) -> Result<LogSummary, RecordError> {
        self.tx = None;
        let writer = self.writer.take().ok_or_else(|| RecordError::WriterGone {
            path: self.path.clone(),
        })?;
        let messages = writer.join().map_err(|_| RecordError::WriterGone {
            path: self.path.clone(),
        })??;
        Ok(LogSummary {
            messages,
            dropped: self.dropped,
        })
    }
}

fn write_all(
    out: BufWriter<std::fs::File>,
    path: &Path,
    rx: std::sync::mpsc::Receiver<Entry>,
) -> Result<u64, RecordError> {
    let mcap_err = |e: mcap::McapError| RecordError::Mcap {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let mut writer = mcap::WriteOptions::new()
        .compression(None)
        .profile("ros2")
        .library(concat!("terrapn-onboard ", env!("CARGO_PKG_VERSION")))
        .create(out)
        .map_err(mcap_err)?;
    let mut ids = BTreeMap::new();
    for channel in Channel::ALL {
        let (topic, encoding) = channel.spec();
        let (schema_id, message_encoding) = match encoding {
            Encoding::Ros2(t) => (writer.add_schema(t.name, "ros2msg", t.schema.as_bytes()), "cdr"),
            Encoding::Json(name, s) => (writer.add_schema(name, "jsonschema", s.as_bytes()), "json"),
        };
        let id = writer
            .add_channel(
                schema_id.map_err(mcap_err)?,
                topic,
                message_encoding,
                &BTreeMap::new(),
            )
            .map_err(mcap_err)?;
        ids.insert(channel, id);
    }
    let mut sequence = BTreeMap::<Channel, u32>::new();
    let mut messages = 0;
    for entry in rx {
        match entry {
            Entry::Message {
                channel,
                log_time_ns,
                data,
            } => {
                let seq = sequence.entry(channel).or_default();
                *seq += 1;
                let header = mcap::records::MessageHeader {
                    channel_id: ids[&channel],
                    sequence: *seq,
                    log_time: log_time_ns,
                    publish_time: log_time_ns,
                };
                writer.write_to_known_channel(&header, &data).map_err(mcap_err)?;
                messages += 1;
            }
            Entry::Metadata { name, values } => writer
                .write_metadata(&mcap::records::Metadata {
                    name,
                    metadata: values,
                })
                .map_err(mcap_err)?,
        }
    }
    writer.finish().map_err(mcap_err)?;
    Ok(messages)
}
