//! One module per command of `terrapn-eval`.

pub mod bench;
pub mod bench_costnet;
pub mod bench_protocol;
pub mod costmap;
pub mod demo;
pub mod drive;
pub mod field;
pub mod label_bound;
pub mod labels;
pub mod layouts;
pub mod novelty;
pub mod novelty_patches;
pub mod reliability;
pub mod replay_scans;
pub mod sim_bench;
pub mod sim_preview;
pub mod sim_vibration;
pub mod surface_costs;

pub use terrapn_core::stats::median;

/// Thread CPU time in seconds: what "CPU time on one core" means, independent of other load.
pub fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; CLOCK_THREAD_CPUTIME_ID is always valid on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return 0.0;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}
