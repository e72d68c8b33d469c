//! The robot's runtime over a recorded log: the replay source in, the commands kept and compared
//! with the recorded ones. The behaviour is the log's (a drive to its goal), or the one asked for.

use super::replay::{compare, CommandLog, Comparison, ReplaySource};
use crate::link::Link;
use std::path::Path;
use terrapn_core::config::ConfigSet;
use terrapn_core::geometry::Pose2;
use terrapn_robot::Method;
use terrapn_robot::ModelSource;
use terrapn_robot::{GoalTarget, GroundSource, LoopParts, LoopStats, NoObserver, RunEnd, RunIo, Stack};

pub struct ReplayOptions<'a> {
    pub log: &'a Path,
    /// `terrapn` or `dwa`; `None`: the log's own.
    pub method: Option<&'a str>,
    /// (x, y, tolerance) in the odometry frame; `None`: the log's own.
    pub goal: Option<[f64; 3]>,
    pub models: &'a dyn ModelSource,
    pub link: Option<&'a Link>,
    /// Play at the recorded pace (wall clock) rather than as fast as possible.
    pub paced: bool,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct ReplayOutcome {
    pub method: String,
    pub comparison: Comparison,
    pub stats: LoopStats,
    /// Messages skipped because they did not decode.
    pub undecodable: u64,
    /// The behaviour reached its goal (`true`) or the log ended first.
    pub finished: bool,
    /// Labelled samples handed to the link's spool (0 without `--connect`).
    pub samples_written: u64,
}

pub fn replay(config: &ConfigSet, opts: &ReplayOptions) -> anyhow::Result<ReplayOutcome> {
    let mut source = ReplaySource::open(opts.log, config.robot.track_width)?;
    if opts.paced {
        source = source.paced();
    }
    let info = source.info.clone();
    let method = opts
        .method
        .map(str::to_string)
        .or_else(|| info.as_ref().map(|i| i.method.clone()))
        .unwrap_or_else(|| "terrapn".into());
    let planner = match method.as_str() {
        "terrapn" => Method::Terrapn,
        "dwa" => Method::Dwa,
        "oracle" => anyhow::bail!(
            "{}: an oracle run planned on the simulator's true surfaces, which a log does not hold; replay it with --method terrapn or dwa",
            opts.log.display()
        ),
        other => anyhow::bail!("method `{other}`: terrapn or dwa"),
    };
    let goal = opts
        .goal
        .or_else(|| info.as_ref().and_then(|i| i.goal))
        .ok_or_else(|| {
            anyhow::anyhow!(
                "{}: the log names no goal: give one with --goal X,Y",
                opts.log.display()
            )
        })?;
    let start = info.as_ref().map_or([0.0; 3], |i| i.start);
    let target = GoalTarget {
        goal: (goal[0], goal[1]),
        tolerance: goal[2],
        start: Pose2::new(start[0], start[1], start[2]),
    };
    let parts = LoopParts::new(opts.models, GroundSource::for_method(planner)).with_uplink(opts.link);
    let Stack {
        control: mut lp,
        mut behaviour,
    } = Stack::to_goal(config, &target, parts)?;
    let mut commands = CommandLog::default();
    let end = terrapn_robot::run_loop(
        &mut lp,
        &mut behaviour,
        RunIo {
            source: &mut source,
            sink: &mut commands,
            observer: &mut NoObserver,
            stop: None,
        },
    )?;
    let mut samples_written = 0;
    if let (Some(r), Some(link)) = (lp.labeller_mut(), opts.link) {
        r.finish(link);
        samples_written = r.written;
    }
    Ok(ReplayOutcome {
        method,
        comparison: compare(&source.recorded, &commands.0),
        stats: lp.stats.clone(),
        undecodable: source.undecodable,
        finished: end == RunEnd::Finished,
        samples_written,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrapn_robot::FixedModel;

    fn replay_fixture(method: Option<&str>) -> anyhow::Result<ReplayOutcome> {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let config = ConfigSet::load(&root.join("config")).expect("config");
        let models = FixedModel(None);
        replay(
            &config,
            &ReplayOptions {
                log: &root.join("fixtures/ros2/dwa-scenario-3.mcap"),
                method,
                goal: None,
                models: &models,
                link: None,
                paced: false,
            },
        )
    }

    /// A checked-in recording (plain DWA on scenario 3, 8 s; `fixtures/ros2/README.md` says how it
    /// was made) replays through the runtime in every build, the simulator-free one included. Its
    /// commands are not compared: a planner change would change them without any fault of the replay
    /// (the simulator's record-and-replay test compares them on a fresh recording).
    #[test]
    fn a_checked_in_recording_drives_the_runtime_cycle_by_cycle() {
        let outcome = replay_fixture(None).expect("replay");
        assert_eq!(outcome.method, "dwa");
        assert_eq!(outcome.undecodable, 0);
        let c = &outcome.comparison;
        assert_eq!(c.recorded, 80);
        assert_eq!(c.replayed, 81, "every cycle, then the stop at the log's end");
        assert_eq!(c.max_dt, 0.0);
        // The replayed stamps keep every sensor fresh: the watchdog never stopped the robot.
        assert!(
            outcome.stats.watchdog_stops.is_empty(),
            "{:?}",
            outcome.stats.watchdog_stops
        );
        assert_eq!(outcome.stats.cycles, 80);
    }

    #[test]
    fn an_oracle_log_is_refused_with_the_reason() {
        let err = replay_fixture(Some("oracle")).expect_err("an oracle cannot be replayed");
        assert!(err.to_string().contains("true surfaces"), "{err}");
    }
}
