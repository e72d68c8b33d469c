//! `costmap` (one frame → picture + per-patch costs) and `predict` (one patch → λ and cost).

use crate::cli::{CostmapArgs, PredictArgs};
use anyhow::Context;
use std::path::Path;
use terrapn_core::config::ConfigSet;
use terrapn_costnet::model::velocity_input;
use terrapn_robot::{patches, picture, CostMapper, Sampling};

fn read_image(path: &Path) -> anyhow::Result<image::RgbImage> {
    Ok(image::open(path)
        .with_context(|| format!("reading image {}", path.display()))?
        .to_rgb8())
}

/// A constant velocity history at (v, ω).
fn history(v: f64, w: f64) -> Vec<[f32; 2]> {
    vec![[v as f32, w as f32]; terrapn_costnet::VELOCITIES]
}

pub fn costmap(config_dir: &Path, args: CostmapArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let model = terrapn_robot::load_verified(&config, &args.weights)?;
    let image = read_image(&args.image)?;
    let mapper = CostMapper::from_config(&config.perception);
    let sampling = if args.uniform {
        Sampling::Uniform
    } else {
        Sampling::NonUniform
    };
    let map = mapper.build(&image, sampling, Some(model.clone()), &history(args.v, args.w));
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let caption = format!(
        "weights v{}  v={:.2} w={:.2}  {} patches ({:?})",
        model.version,
        args.v,
        args.w,
        map.boxes.len(),
        sampling
    );
    let pic = picture::overlay(&image, &map, &caption);
    let out = args.out.join("costmap.png");
    pic.save(&out)
        .with_context(|| format!("writing {}", out.display()))?;
    let regions = map.segmentation.as_ref().map_or(1, |s| s.regions);
    let seg_out = args.out.join("segmentation.png");
    picture::segmentation(
        &image,
        &map,
        &format!("{regions} regions, {} patches", map.boxes.len()),
    )
    .save(&seg_out)
    .with_context(|| format!("writing {}", seg_out.display()))?;
    let floor_of = |floors: Option<&Vec<f32>>, i: usize| floors.and_then(|f| f.get(i)).copied();
    let patches: Vec<serde_json::Value> = map
        .boxes
        .iter()
        .zip(&map.costs)
        .enumerate()
        .map(|(i, (b, c))| {
            let (x0, y0, x1, y1) = map.grid.to_original(b);
            serde_json::json!({
                "box": [x0.round(), y0.round(), x1.round(), y1.round()],
                "size": b.size,
                "cost": c,
                "novelty_floor": floor_of(map.features().map(|f| &f.novelty_floor), i),
                "felt_slip_floor": floor_of(map.features().map(|f| &f.felt_slip_floor), i),
            })
        })
        .collect();
    let report = serde_json::json!({
        "weights_version": model.version,
        "sampling": if args.uniform { "uniform" } else { "nonuniform" },
        "patches": patches,
        "picture": out.display().to_string(),
        "segmentation_picture": seg_out.display().to_string(),
        "regions": regions,
        "segmentation_ms": map.timings.segmentation_ms,
        "inference_ms": map.timings.inference_ms,
    });
    if args.json {
        println!("{report}");
    } else {
        println!(
            "{} patches, costs {:.3}..{:.3}; wrote {}",
            map.boxes.len(),
            map.costs.iter().copied().fold(f32::INFINITY, f32::min),
            map.costs.iter().copied().fold(0.0f32, f32::max),
            out.display()
        );
    }
    Ok(())
}

pub fn predict(config_dir: &Path, args: PredictArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    let model = terrapn_robot::load_verified(&config, &args.weights)?;
    let image = read_image(&args.patch)?;
    let n = terrapn_costnet::PATCH as u32;
    let patch = patches::resize_to_patch(&image, n);
    let features = model.features(&[patch.as_slice()]);
    let v = velocity_input(&history(args.v, args.w), model.velocity_scale);
    let scaled = model.scaled_lambda_each(&features, &v);
    let Some(l) = scaled.first().copied() else {
        anyhow::bail!("the model gave no output for {}", args.patch.display());
    };
    let lambda = model.cost.unscale(l);
    let floor = features.novelty_floor.first().copied().unwrap_or(0.0);
    let felt_slip_floor = features.felt_slip_floor.first().copied().unwrap_or(0.0);
    let cost = model.cost_of(l, args.v as f32, features.floor(0));
    let report = serde_json::json!({
        "weights_version": model.version,
        "lambda": lambda,
        "cost": cost,
        "novelty_distance": features.novelty_distance.first(),
        "novelty_floor": floor,
        "felt_slip_floor": felt_slip_floor,
    });
    if args.json {
        println!("{report}");
    } else {
        println!(
            "λ = {lambda:?}, cost {cost:.3} (novelty floor {floor:.3}, felt-slip floor {felt_slip_floor:.3})"
        );
    }
    Ok(())
}
