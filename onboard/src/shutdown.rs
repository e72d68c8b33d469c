//! Stopping a run from outside: SIGINT or SIGTERM sets a flag the scheduler reads between cycles, so
//! the robot finishes its cycle, commands a stop, drains its spool and reports.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Set `flag` on the first SIGINT or SIGTERM. The handlers are in place when this returns.
pub fn stop_on_signal(flag: Arc<AtomicBool>) -> std::io::Result<()> {
    use tokio::signal::unix::{signal, SignalKind};
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let (mut term, mut int) = {
        let _entered = runtime.enter();
        (signal(SignalKind::terminate())?, signal(SignalKind::interrupt())?)
    };
    std::thread::Builder::new()
        .name("terrapn-signals".into())
        .spawn(move || {
            runtime.block_on(async {
                tokio::select! { _ = term.recv() => {}, _ = int.recv() => {} }
            });
            tracing::info!("stop requested: finishing the cycle, then stopping the robot");
            flag.store(true, Ordering::Relaxed);
        })?;
    Ok(())
}
