//! `layouts`: N generated layouts, each driven once by each method; the layout files, a JSON of
//! every run, a journal of the runs as they end (`--resume` picks a killed run up), a picture of
//! every failure, and the summary table. A failure is replayed with
//! `terrapn-eval run --scenario OUT/layouts/layout-NNNN.toml --method M --time-limit T`.

use crate::cli::LayoutsArgs;
use crate::commands::drive::{default_threads, load_model};
use anyhow::Context;
use std::path::Path;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_evaluation::layouts::journal::{read_journal, Journal, JournalKey};
use terrapn_evaluation::layouts::runs::{run_layouts_resuming, summarise, LayoutRun, MethodSummary, RunPlan};
use terrapn_evaluation::layouts::{generate, GeneratorSettings};
use terrapn_evaluation::trial::EvalMethod;

pub fn run(config_dir: &Path, args: LayoutsArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let methods = parse_methods(&args.methods)?;
    if methods.contains(&EvalMethod::Terrapn) && args.weights.is_none() {
        anyhow::bail!("--methods has terrapn: give its --weights (e.g. a main job's weights.tpn)");
    }
    let model = load_model(&config, args.weights.as_deref())?;
    let layouts_dir = args.out.join("layouts");
    std::fs::create_dir_all(&layouts_dir).with_context(|| format!("creating {}", layouts_dir.display()))?;
    // The journal first: a resume refused for other settings leaves the old layout files alone.
    let (journal, resumed) = open_journal(&config, &args)?;
    let layouts = write_layouts(&config, &args, &layouts_dir)?;
    let started = std::time::Instant::now();
    let kept = resumed
        .iter()
        .filter(|r| r.belongs_to(layouts.len(), &methods))
        .count();
    let done = std::sync::atomic::AtomicUsize::new(kept);
    let total = layouts.len() * methods.len();
    let journal_failed = std::sync::atomic::AtomicBool::new(false);
    let progress = |r: &LayoutRun| {
        // After one failed write the journal stops: a half-written line must not swallow the next.
        // The runs stay in memory for layouts.json; only a resume would miss them.
        if !journal_failed.load(std::sync::atomic::Ordering::Relaxed) {
            if let Err(e) = journal.record(r) {
                journal_failed.store(true, std::sync::atomic::Ordering::Relaxed);
                tracing::warn!("{e}: runs from here on are not journaled");
            }
        }
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        let verdict = match (r.success, r.collisions, r.stuck) {
            (true, 0, _) => "arrived".to_string(),
            (true, c, _) => format!("arrived, {c} collisions"),
            (false, c, stuck) => format!(
                "FAILED ({c} collisions, stuck {stuck}, {:.1} m short)",
                r.closest_to_goal_m
            ),
        };
        eprintln!(
            "[{k}/{total}, {:.0} s] {} {}: {verdict} in {:.1} s",
            started.elapsed().as_secs_f64(),
            layouts[r.layout].name,
            r.method.name(),
            r.time_s
        );
    };
    let plan = RunPlan {
        methods: &methods,
        model,
        threads: args.threads.unwrap_or_else(default_threads),
        time_limit_s: args.time_limit,
        seed: args.seed,
    };
    let runs = run_layouts_resuming(&config, &layouts, &plan, resumed, &progress)?;
    write_failures(&config, &layouts, &runs, &args.out)?;
    let summaries: Vec<MethodSummary> = methods.iter().map(|&m| summarise(m, &runs)).collect();
    let report = serde_json::json!({
        "count": args.count,
        "seed": args.seed,
        "summary": summaries,
        "runs": runs,
        "wall_s": started.elapsed().as_secs_f64(),
    });
    let json_path = args.out.join("layouts.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", json_path.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summaries)?);
    } else {
        print_table(&summaries);
        println!(
            "runs: {}; failures' layouts and pictures: {}",
            json_path.display(),
            args.out.join("failures").display()
        );
    }
    Ok(())
}

/// `OUT/runs.jsonl`, started over (the previous one kept as `runs.jsonl.old`, in case `--resume`
/// was forgotten), or with `--resume` holding the runs it already had.
fn open_journal(config: &ConfigSet, args: &LayoutsArgs) -> anyhow::Result<(Journal, Vec<LayoutRun>)> {
    let path = args.out.join("runs.jsonl");
    let key = JournalKey::new(config, args.seed, args.time_limit, args.weights.as_deref())?;
    if !args.resume && path.exists() {
        let old = args.out.join("runs.jsonl.old");
        std::fs::rename(&path, &old)
            .with_context(|| format!("keeping {} as {}", path.display(), old.display()))?;
        eprintln!("starting over: the previous journal is now {}", old.display());
    }
    let resumed = if args.resume {
        let journaled = read_journal(&path, &key)?;
        eprintln!(
            "resuming: {} runs kept from {}{}",
            journaled.runs.len(),
            path.display(),
            if journaled.damaged_lines > 0 {
                format!(" ({} damaged lines dropped)", journaled.damaged_lines)
            } else {
                String::new()
            }
        );
        journaled.runs
    } else {
        Vec::new()
    };
    Ok((Journal::start(&path, &key, &resumed)?, resumed))
}

fn parse_methods(list: &str) -> anyhow::Result<Vec<EvalMethod>> {
    let methods: Vec<EvalMethod> = list
        .split(',')
        .map(|m| {
            m.trim()
                .parse::<EvalMethod>()
                .map_err(|e| anyhow::anyhow!("--methods: {e}"))
        })
        .collect::<anyhow::Result<_>>()?;
    if methods.is_empty() {
        anyhow::bail!("--methods: name at least one of oracle, dwa, terrapn");
    }
    // A method named twice would be driven twice per layout, and a resume would keep one of them.
    let mut unique = Vec::new();
    for m in methods {
        if !unique.contains(&m) {
            unique.push(m);
        }
    }
    Ok(unique)
}

/// Generate the layouts and write each as `layout-NNNN.toml` (loadable by `run` and `eval`).
fn write_layouts(config: &ConfigSet, args: &LayoutsArgs, dir: &Path) -> anyhow::Result<Vec<WorldConfig>> {
    let settings = GeneratorSettings::for_robot(config);
    let mut layouts = Vec::new();
    for index in 1..=args.count {
        let layout = generate(args.seed, index, &settings)?;
        let path = dir.join(format!("{}.toml", layout.world.name));
        std::fs::write(&path, layout.world.to_toml()?)
            .with_context(|| format!("writing {}", path.display()))?;
        layouts.push(layout.world);
    }
    eprintln!("{} layouts written to {}", layouts.len(), dir.display());
    Ok(layouts)
}

/// A picture of each failed run (`failures/<layout>-<method>.png`), with the layout's file beside it.
fn write_failures(
    config: &ConfigSet,
    layouts: &[WorldConfig],
    runs: &[LayoutRun],
    out: &Path,
) -> anyhow::Result<()> {
    let dir = out.join("failures");
    for r in runs.iter().filter(|r| !r.success || r.collisions > 0) {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let world = &layouts[r.layout];
        let picture = terrapn_evaluation::pictures::trajectories(
            config,
            world,
            &[(r.method.name().to_string(), r.path.clone())],
        )?;
        let png = dir.join(format!("{}-{}.png", world.name, r.method.name()));
        picture
            .save(&png)
            .with_context(|| format!("writing {}", png.display()))?;
        std::fs::write(dir.join(format!("{}.toml", world.name)), world.to_toml()?)?;
    }
    Ok(())
}

fn print_table(summaries: &[MethodSummary]) {
    println!("method   layouts  success  with collisions  stuck  median time to goal");
    for s in summaries {
        println!(
            "{:<8} {:>7}  {:>6.1}%  {:>15}  {:>5}  {}",
            s.method.name(),
            s.layouts,
            100.0 * s.success_rate,
            s.runs_with_collisions,
            s.stuck,
            s.median_time_to_goal_s
                .map_or("-".into(), |t| format!("{t:.1} s"))
        );
    }
}
