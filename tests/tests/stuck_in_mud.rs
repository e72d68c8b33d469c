//! The stuck robot teaches (issue 36): a robot held in mud never crosses the mud it is stuck on,
//! so without `labels.toml`'s stuck window it would label none of it. Here the simulated collection
//! drives in a world of mud (the training world with mud for its concrete, where it starts) and
//! must label the mud it stands on with what it felt: costs above every trained surface's.
//!
//! The cost is computed here independently of the trainer: c = sqrt(Σ_k W_k asinh(λ_k / s_k)²),
//! W = trainer.toml's `cost_weights`, s_k = the median |λ_k| of a collection on the trained
//! surfaces (the trainer's `label_scale_percentile = 50`). With the no-progress term, the cost the
//! robot would be taught is the larger of c calibrated (a line from the trained labels' P2 to P98
//! onto [0, π/2], clamped: the trainer's soft tails differ only beyond those ends) and the slip
//! term π/2 · clamp((ρ − from) / (full − from)), ρ = −d_error / max(v̄ · window, least travel).

use terrapn_core::config::ConfigSet;
use terrapn_protocol::Sample;
use terrapn_tests::harness::{collect_samples, config_copy, repo_root, serial};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn cost(label: [f32; 4], scale: [f64; 4], weights: [f64; 4]) -> f64 {
    (0..4)
        .map(|k| weights[k] * (f64::from(label[k]) / scale[k].max(1e-12)).asinh().powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The share of travel lost, by the slip term's definition (docs/training.md).
fn slip_ratio(s: &Sample, config: &ConfigSet) -> f64 {
    let commanded = (s.speed() * config.labels.odometry_window_s).max(config.labels.stuck_min_wheel_m);
    -f64::from(s.label[2]) / commanded
}

fn percentile(mut v: Vec<f64>, p: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((p / 100.0) * (v.len() - 1) as f64).round() as usize]
}

fn of_surface<'a>(samples: &'a [Sample], name: &'a str) -> impl Iterator<Item = &'a Sample> + 'a {
    samples.iter().filter(move |s| s.surface.as_deref() == Some(name))
}

#[test]
fn a_robot_stuck_in_mud_labels_the_mud_above_every_trained_surface() {
    let _serial = serial();
    let tmp = tempfile::tempdir().expect("tmp");
    let config = ConfigSet::load(&repo_root().join("config")).expect("config");
    let mud_world = config_copy(&[(
        "worlds/training.toml",
        "default_surface = \"concrete\"",
        "default_surface = \"mud\"",
    )]);
    let mud = collect_samples(mud_world.path(), 1.0, 1, tmp.path(), "mud");
    let trained = collect_samples(&repo_root().join("config"), 6.0, 1, tmp.path(), "trained");

    let scale: [f64; 4] =
        std::array::from_fn(|k| median(trained.iter().map(|s| f64::from(s.label[k].abs())).collect()));
    let weights = config.trainer.cost_weights;
    let mut highest_trained = (String::new(), 0.0f64);
    for s in config.surfaces.surfaces.iter().filter(|s| s.trained) {
        let costs: Vec<f64> = of_surface(&trained, &s.name)
            .map(|x| cost(x.label, scale, weights))
            .collect();
        if costs.len() >= 5 {
            let m = median(costs);
            if m > highest_trained.1 {
                highest_trained = (s.name.clone(), m);
            }
        }
    }
    assert!(highest_trained.1 > 0.0, "no trained surface was labelled");

    // By hand: one stuck episode labels the patches of the ground within stuck_radius of where the
    // robot stood, each frame giving one of the centre-bottom patch's ground. Driving at most
    // v_max, the robot takes at least 2 r / v_max seconds to pass a disc of diameter 2 r, so at
    // least that many frames (at the control rate) showed that disc before it got there.
    let r = config.labels.stuck_radius;
    let at_least = (2.0 * r / config.robot.v_max * config.navigation.control_rate_hz).floor() as usize;
    let felt: Vec<f64> = of_surface(&mud, "mud")
        .map(|x| cost(x.label, scale, weights))
        .filter(|c| *c > highest_trained.1)
        .collect();
    assert!(
        felt.len() >= at_least,
        "{} of {} mud samples cost more than {} (median {:.2}); at least {at_least} expected",
        felt.len(),
        of_surface(&mud, "mud").count(),
        highest_trained.0,
        highest_trained.1
    );

    // The no-progress term: the mud the robot could not leave is the costliest ground there is,
    // its median sample above the 90th percentile of every trained surface. Without the term
    // (measured 2026-12-23) the median mud sample cost 1.36 rad, below leaves' and grass's 90th
    // percentiles (1.37, 1.41); with it, π/2. The trained collection runs the whole 6 minutes
    // because its first 3 never reach grass, and leaves alone set too low a bar to tell.
    let raw_trained: Vec<f64> = trained.iter().map(|x| cost(x.label, scale, weights)).collect();
    let pct = config.trainer.calibration_percentiles;
    let (lo, hi) = (
        percentile(raw_trained.clone(), pct[0]),
        percentile(raw_trained, pct[1]),
    );
    let (from, full) = (config.trainer.slip_cost_from, config.trainer.slip_cost_full);
    let taught = |x: &Sample| {
        let calibrated =
            std::f64::consts::FRAC_PI_2 * ((cost(x.label, scale, weights) - lo) / (hi - lo)).clamp(0.0, 1.0);
        let slip =
            std::f64::consts::FRAC_PI_2 * ((slip_ratio(x, &config) - from) / (full - from)).clamp(0.0, 1.0);
        calibrated.max(slip)
    };
    let mut highest = (String::new(), 0.0f64);
    for s in config.surfaces.surfaces.iter().filter(|s| s.trained) {
        let costs: Vec<f64> = of_surface(&trained, &s.name).map(taught).collect();
        if costs.len() >= 5 && percentile(costs.clone(), 90.0) > highest.1 {
            highest = (s.name.clone(), percentile(costs, 90.0));
        }
    }
    let mud_median = median(of_surface(&mud, "mud").map(taught).collect());
    assert!(
        mud_median > highest.1,
        "the median mud sample costs {mud_median:.2} rad, {}'s 90th percentile {:.2}",
        highest.0,
        highest.1
    );
}
