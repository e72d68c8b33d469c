//! `stats` (per-robot figures of a store) and `import` (a local samples file into a store).

use super::existing;
use crate::cli::{ImportArgs, StatsArgs};
use anyhow::Context;
use terrapn_offboard::store::Store;

pub fn stats(args: &StatsArgs) -> anyhow::Result<()> {
    let stats = Store::open(existing(&args.store)?)?.stats()?;
    if args.json {
        let map: serde_json::Map<String, serde_json::Value> = stats
            .iter()
            .map(|(id, s)| (id.clone(), serde_json::to_value(s).unwrap_or_default()))
            .collect();
        println!("{}", serde_json::Value::Object(map));
        return Ok(());
    }
    for (id, s) in stats {
        println!(
            "{id}: {} samples in {} epochs, {} missing, {} duplicates",
            s.count,
            s.epochs.len(),
            s.missing,
            s.duplicates
        );
        for e in &s.epochs {
            println!(
                "  epoch {}: {} samples, seq {}..={}, {} missing, contiguous {}",
                e.epoch, e.count, e.min_seq, e.max_seq, e.missing, e.contiguous
            );
        }
    }
    Ok(())
}

/// Every whole record of the file; a bad record is reported and skipped, a truncated end stops it.
pub fn import(args: &ImportArgs) -> anyhow::Result<()> {
    let file = &args.file;
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let mut store = Store::open(&args.store)?;
    let read = terrapn_protocol::samples_file::read_samples_file(&bytes);
    let mut stored = 0u64;
    for batch in &read.batches {
        store.insert_batch(batch)?;
        stored += batch.samples.len() as u64;
    }
    for (at, e) in &read.bad {
        eprintln!("{}: record at byte {at}: {e}", file.display());
    }
    if let Some(at) = read.truncated_at {
        eprintln!("{}: truncated record at byte {at}: stopping", file.display());
    }
    println!(
        "imported {stored} samples ({} bad records) from {}",
        read.bad.len(),
        file.display()
    );
    Ok(())
}
