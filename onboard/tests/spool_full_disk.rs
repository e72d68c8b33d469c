//! A full disk, emulated with the process's file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored): a write
//! past the limit first writes what fits, then fails with EFBIG, which is what a disk filling up mid
//! record does. The spool must refuse the sample without corrupting itself, and lose nothing it had
//! stored once there is room again. Alone in its test binary: the limit is process-wide.

use std::path::Path;
use terrapn_onboard::link::spool::Spool;
use terrapn_protocol::examples::sample_batch;
use terrapn_protocol::Sample;

fn sample(i: u64) -> Sample {
    sample_batch("husky1", i, 1, 50).samples.remove(0)
}

/// Files this process writes may not grow past `bytes` (`None`: no limit but the hard one).
fn limit_file_size(bytes: Option<u64>) {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit/setrlimit write and read the struct we own.
    unsafe {
        assert_eq!(libc::getrlimit(libc::RLIMIT_FSIZE, &mut lim), 0);
        lim.rlim_cur = bytes.map_or(lim.rlim_max, |b| b as libc::rlim_t);
        assert_eq!(libc::setrlimit(libc::RLIMIT_FSIZE, &lim), 0);
    }
}

fn file_len(dir: &Path) -> u64 {
    std::fs::metadata(dir.join("samples.log")).expect("log").len()
}

#[test]
fn a_full_disk_refuses_appends_cleanly_and_loses_nothing_stored() {
    // SAFETY: ignoring a signal has no preconditions; the default would kill the test process.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    let tmp = tempfile::tempdir().expect("tmp");
    let dir = tmp.path();
    let mut spool = Spool::open(dir, 10_000, 1 << 30).expect("open");
    for i in 0..20 {
        spool.append(sample(i)).expect("append");
    }
    let record = spool.log_bytes() / 20;
    // Room for half a record: the next write is partial, then fails.
    limit_file_size(Some(spool.log_bytes() + record / 2));
    for i in 0..3 {
        let err = spool.append(sample(100 + i)).expect_err("the disk is full");
        assert!(err.is_transient(), "{err}");
        assert_eq!(
            file_len(dir),
            spool.log_bytes(),
            "the partial record is cut back off, so the index and the file agree"
        );
    }
    limit_file_size(None);
    assert_eq!(
        spool.append(sample(200)).expect("room again"),
        21,
        "the refused samples took no seq"
    );
    let seqs: Vec<u64> = spool
        .read_after(0, 100)
        .expect("read")
        .iter()
        .map(|s| s.seq)
        .collect();
    assert_eq!(seqs, (1..=21).collect::<Vec<_>>());
    drop(spool);
    let mut spool = Spool::open(dir, 10_000, 1 << 30).expect("reopen");
    assert_eq!(spool.pending(), 21);
    assert_eq!(spool.corrupt_skipped(), 0, "recovery found nothing to skip");
    assert_eq!(spool.read_after(0, 100).expect("read").len(), 21);
}
