//! Pictures a person would rather look at than read: trajectories over the top-down surface map,
//! coloured by speed (the paper's Fig. 1 and 4), one line style per method.

use crate::metrics::PathPoint;
use image::{Rgb, RgbImage};
use terrapn_core::config::{ConfigSet, WorldConfig};
use terrapn_core::draw;
use terrapn_sim::appearance::GroundAppearance;
use terrapn_sim::preview::MapCanvas;
use terrapn_sim::world::World;

/// Outline colour per method, so methods stay apart where their speeds look alike.
fn method_colour(method: &str) -> Rgb<u8> {
    match method {
        "terrapn" => Rgb([255, 255, 255]),
        "dwa" => Rgb([0, 0, 0]),
        _ => Rgb([40, 90, 255]),
    }
}

/// A path drawn twice: a wide `outline` (colour, width) under a 2-pixel line coloured per segment
/// by its first point, so paths stay visible over any ground.
fn outlined_path(
    canvas: &mut MapCanvas,
    path: &[PathPoint],
    (outline, width): (Rgb<u8>, i64),
    colour: impl Fn(&PathPoint) -> Rgb<u8>,
) {
    for (c, w) in [(None, width), (Some(&colour), 2)] {
        for seg in path.windows(2) {
            let a = canvas.to_px(seg[0].x, seg[0].y);
            let b = canvas.to_px(seg[1].x, seg[1].y);
            let c = c.map_or(outline, |f| f(&seg[0]));
            draw::line(&mut canvas.image, a.0, a.1, b.0, b.1, c, w);
        }
    }
}

/// Every (method, path) over the world's map; speed on `draw::ramp`, 0 (dark violet) to v_max
/// (yellow), as the legend shows.
pub fn trajectories(
    config: &ConfigSet,
    world_cfg: &WorldConfig,
    paths: &[(String, Vec<PathPoint>)],
) -> anyhow::Result<RgbImage> {
    let world = World::new(config, world_cfg)?;
    let look = GroundAppearance::load(config, 0)?;
    let mut canvas = MapCanvas::new(&world, &look, 900);
    canvas.draw_start_goal(&world);
    let v_max = config.robot.v_max.max(1e-6);
    for (method, path) in paths {
        outlined_path(&mut canvas, path, (method_colour(method), 5), |p| {
            draw::ramp(p.v.abs() / v_max)
        });
    }
    let (x, mut y) = canvas.legend_cursor();
    draw::text(&mut canvas.image, x, y, "methods (outline)", Rgb([20, 20, 20]), 1);
    y += 16;
    let mut seen: Vec<&str> = Vec::new();
    for (method, _) in paths {
        if seen.contains(&method.as_str()) {
            continue;
        }
        seen.push(method);
        draw::filled_rect(&mut canvas.image, x, y, 22, 8, method_colour(method));
        draw::rect_outline(&mut canvas.image, x, y, 22, 8, Rgb([120, 120, 120]));
        draw::text(&mut canvas.image, x + 28, y, method, Rgb([20, 20, 20]), 1);
        y += 16;
    }
    draw::text(&mut canvas.image, x, y + 4, "speed: 0", Rgb([20, 20, 20]), 1);
    for i in 0..80 {
        draw::filled_rect(
            &mut canvas.image,
            x + 70 + i,
            y + 4,
            1,
            8,
            draw::ramp(i as f64 / 79.0),
        );
    }
    draw::text(
        &mut canvas.image,
        x + 154,
        y + 4,
        &format!("{v_max:.1}"),
        Rgb([20, 20, 20]),
        1,
    );
    Ok(canvas.image)
}

/// Trials of one method over the world's map, each coloured by its index on `draw::ramp` (the
/// first dark violet, the last yellow), so a person sees whether later trials take another way.
pub fn trajectories_by_index(
    config: &ConfigSet,
    world_cfg: &WorldConfig,
    paths: &[Vec<PathPoint>],
) -> anyhow::Result<RgbImage> {
    let world = World::new(config, world_cfg)?;
    let look = GroundAppearance::load(config, 0)?;
    let mut canvas = MapCanvas::new(&world, &look, 900);
    canvas.draw_start_goal(&world);
    let last = paths.len().saturating_sub(1).max(1) as f64;
    for (i, path) in paths.iter().enumerate() {
        let colour = draw::ramp(i as f64 / last);
        outlined_path(&mut canvas, path, (Rgb([255, 255, 255]), 4), |_| colour);
    }
    let (x, y) = canvas.legend_cursor();
    draw::text(&mut canvas.image, x, y, "trial (colour)", Rgb([20, 20, 20]), 1);
    for (i, _) in paths.iter().enumerate() {
        let row = y + 16 + 14 * i as i64;
        draw::filled_rect(&mut canvas.image, x, row, 22, 8, draw::ramp(i as f64 / last));
        draw::text(
            &mut canvas.image,
            x + 28,
            row,
            &format!("{}", i + 1),
            Rgb([20, 20, 20]),
            1,
        );
    }
    Ok(canvas.image)
}
