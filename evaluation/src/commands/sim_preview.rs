use crate::cli::SimPreviewArgs;
use anyhow::Context;
use std::path::Path;
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_sim::preview::MapCanvas;
use terrapn_sim::{SimOptions, Simulator};

pub fn run(config_dir: &Path, args: SimPreviewArgs) -> anyhow::Result<()> {
    let config = ConfigSet::load(config_dir)?;
    match &args.scenario {
        Some(file) => preview_one(&config, file, &args.out, args.seed),
        None => {
            for file in terrapn_core::config::ConfigSet::shipped_worlds(config_dir) {
                let stem = file
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                preview_one(&config, &file, &args.out.join(stem), args.seed)?;
            }
            Ok(())
        }
    }
}

fn preview_one(config: &ConfigSet, file: &Path, out: &Path, seed: u64) -> anyhow::Result<()> {
    let world = WorldConfig::load(file, &config.surfaces)?;
    let sim = Simulator::new(
        config,
        &world,
        SimOptions {
            seed,
            ..Default::default()
        },
    )?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut map = MapCanvas::new(sim.world(), sim.appearance(), 900);
    map.draw_start_goal(sim.world());
    let map_path = out.join("map.png");
    map.image
        .save(&map_path)
        .with_context(|| format!("writing {}", map_path.display()))?;
    let camera_path = out.join("camera.png");
    sim.render_camera()
        .save(&camera_path)
        .with_context(|| format!("writing {}", camera_path.display()))?;
    println!(
        "{}: wrote {} and {}",
        world.name,
        map_path.display(),
        camera_path.display()
    );
    Ok(())
}
