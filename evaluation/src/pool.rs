//! Independent jobs over a few threads, results in job order: the trials of `eval` and the layout
//! runs share it. Each thread keeps its own per-thread state (a model source), made once.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Run `job(&mut state, i)` for i in 0..count over `threads` threads (each with `state()` of its
/// own), in job order; a job that never ran (a thread panicked) is an error.
pub fn run_indexed<S, T: Send>(
    count: usize,
    threads: usize,
    state: impl Fn() -> S + Sync,
    job: impl Fn(&mut S, usize) -> anyhow::Result<T> + Sync,
) -> anyhow::Result<Vec<T>> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<anyhow::Result<T>>>> = Mutex::new((0..count).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, count.max(1)) {
            s.spawn(|| {
                let mut own = state();
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= count {
                        break;
                    }
                    let r = job(&mut own, i);
                    if let Ok(mut all) = results.lock() {
                        all[i] = Some(r);
                    }
                }
            });
        }
    });
    results
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a worker thread panicked"))?
        .into_iter()
        .enumerate()
        .map(|(i, r)| r.unwrap_or_else(|| Err(anyhow::anyhow!("job {i} did not run"))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_job_runs_once_and_results_keep_their_order() {
        let out = run_indexed(
            50,
            3,
            || 0usize,
            |runs, i| {
                *runs += 1;
                Ok(i * i)
            },
        )
        .expect("runs");
        assert_eq!(out, (0..50).map(|i| i * i).collect::<Vec<_>>());
        let failed = run_indexed(
            4,
            2,
            || (),
            |_, i| if i == 2 { anyhow::bail!("no") } else { Ok(i) },
        );
        assert!(failed.is_err());
    }
}
