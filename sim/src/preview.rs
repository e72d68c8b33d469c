//! Top-down pictures of a world: surfaces (drawn with their photographs), boundaries, obstacles, start
//! and goal, a metre grid and a legend. Evaluation draws trajectories on the same canvas.

use crate::appearance::GroundAppearance;
use crate::world::{Shape, World};
use image::{Rgb, RgbImage};
use terrapn_core::draw;

/// A map image with its world → pixel transform.
pub struct MapCanvas {
    pub image: RgbImage,
    scale: f64,
    min_x: f64,
    max_y: f64,
    margin: f64,
    legend_top: i64,
}

const LEGEND_WIDTH: u32 = 190;

impl MapCanvas {
    /// Draw the world at about `max_side` pixels along its longer side.
    pub fn new(world: &World, look: &GroundAppearance, max_side: u32) -> Self {
        let b = world.config.bounds;
        let scale = f64::from(max_side) / b.width().max(b.height());
        let margin = 24.0;
        let w = (b.width() * scale + 2.0 * margin).ceil() as u32 + LEGEND_WIDTH;
        let h = (b.height() * scale + 2.0 * margin).ceil() as u32;
        let mut canvas = Self {
            image: RgbImage::from_pixel(w, h.max(260), Rgb([245, 245, 240])),
            scale,
            min_x: b.min_x,
            max_y: b.max_y,
            margin,
            legend_top: margin as i64,
        };
        canvas.draw_ground(world, look);
        canvas.draw_grid(world);
        canvas.draw_obstacles(world);
        canvas.draw_legend(world, look);
        canvas.draw_title(&world.config.name);
        canvas
    }

    pub fn to_px(&self, x: f64, y: f64) -> (f64, f64) {
        (
            self.margin + (x - self.min_x) * self.scale,
            self.margin + (self.max_y - y) * self.scale,
        )
    }

    pub fn scale(&self) -> f64 {
        self.scale
    }

    fn to_world(&self, px: f64, py: f64) -> (f64, f64) {
        (
            self.min_x + (px - self.margin) / self.scale,
            self.max_y - (py - self.margin) / self.scale,
        )
    }

    fn draw_ground(&mut self, world: &World, look: &GroundAppearance) {
        let b = world.config.bounds;
        let (x0, y0) = self.to_px(b.min_x, b.max_y);
        let (x1, y1) = self.to_px(b.max_x, b.min_y);
        let texels = look.texels_per_metre(0);
        let level = (texels / self.scale).max(1.0).log2().floor() as usize;
        let (x0, y0, x1, y1) = (x0 as i64, y0 as i64, x1.ceil() as i64, y1.ceil() as i64);
        let mut surf_row_prev: Vec<u8> = Vec::new();
        for py in y0..y1 {
            let mut surf_row = Vec::with_capacity((x1 - x0) as usize);
            for px in x0..x1 {
                let (x, y) = self.to_world(px as f64 + 0.5, py as f64 + 0.5);
                let s = world.surface_at(x, y);
                surf_row.push(s);
                draw::put(&mut self.image, px, py, Rgb(look.sample(s, x, y, level)));
            }
            // Outline surface boundaries so regions read at a glance.
            for (i, &s) in surf_row.iter().enumerate() {
                let left = i > 0 && surf_row[i - 1] != s;
                let up = surf_row_prev.get(i).is_some_and(|&p| p != s);
                if left || up {
                    draw::put(&mut self.image, x0 + i as i64, py, Rgb([255, 255, 255]));
                }
            }
            surf_row_prev = surf_row;
        }
        draw::rect_outline(
            &mut self.image,
            x0 - 1,
            y0 - 1,
            x1 - x0 + 2,
            y1 - y0 + 2,
            Rgb([40, 40, 40]),
        );
    }

    fn draw_grid(&mut self, world: &World) {
        let b = world.config.bounds;
        let grey = Rgb([60, 60, 60]);
        for xi in b.min_x.ceil() as i64..=b.max_x.floor() as i64 {
            let (px, py_top) = self.to_px(xi as f64, b.max_y);
            let (_, py_bottom) = self.to_px(xi as f64, b.min_y);
            let major = xi % 5 == 0;
            let mut y = py_top;
            while y < py_bottom {
                draw::blend(
                    &mut self.image,
                    px as i64,
                    y as i64,
                    grey,
                    if major { 0.45 } else { 0.18 },
                );
                y += 1.0;
            }
            if major {
                draw::text(
                    &mut self.image,
                    px as i64 - 8,
                    py_bottom as i64 + 4,
                    &format!("{xi}"),
                    grey,
                    1,
                );
            }
        }
        for yi in b.min_y.ceil() as i64..=b.max_y.floor() as i64 {
            let (px_left, py) = self.to_px(b.min_x, yi as f64);
            let (px_right, _) = self.to_px(b.max_x, yi as f64);
            let major = yi % 5 == 0;
            let mut x = px_left;
            while x < px_right {
                draw::blend(
                    &mut self.image,
                    x as i64,
                    py as i64,
                    grey,
                    if major { 0.45 } else { 0.18 },
                );
                x += 1.0;
            }
            if major {
                draw::text(
                    &mut self.image,
                    px_left as i64 - 22,
                    py as i64 - 4,
                    &format!("{yi:>2}"),
                    grey,
                    1,
                );
            }
        }
    }

    fn draw_obstacles(&mut self, world: &World) {
        let fill = Rgb([70, 55, 45]);
        for o in &world.obstacles {
            match o.shape {
                Shape::Circle(c) => {
                    let (px, py) = self.to_px(c.x, c.y);
                    draw::filled_circle(&mut self.image, px, py, c.radius * self.scale, fill);
                    draw::circle_outline(&mut self.image, px, py, c.radius * self.scale, Rgb([0, 0, 0]));
                }
                Shape::Box(b) => {
                    let pts: Vec<(f64, f64)> = b.corners().iter().map(|p| self.to_px(p[0], p[1])).collect();
                    draw::filled_polygon(&mut self.image, &pts, fill, 1.0);
                    for i in 0..4 {
                        let (a, c) = (pts[i], pts[(i + 1) % 4]);
                        draw::line(&mut self.image, a.0, a.1, c.0, c.1, Rgb([0, 0, 0]), 1);
                    }
                }
            }
        }
    }

    /// Start (green, with heading) and goal (red, with its tolerance circle).
    pub fn draw_start_goal(&mut self, world: &World) {
        let s = world.config.start;
        let (px, py) = self.to_px(s.x, s.y);
        let th = s.theta_deg.to_radians();
        let green = Rgb([20, 200, 60]);
        draw::filled_circle(&mut self.image, px, py, 7.0, green);
        draw::line(
            &mut self.image,
            px,
            py,
            px + 18.0 * th.cos(),
            py - 18.0 * th.sin(),
            green,
            3,
        );
        draw::label(&mut self.image, px as i64 - 20, py as i64 + 10, "start", 1);
        if let Some(g) = world.config.goal {
            let (gx, gy) = self.to_px(g.x, g.y);
            let red = Rgb([230, 30, 30]);
            draw::circle_outline(&mut self.image, gx, gy, g.tolerance * self.scale, red);
            draw::line(&mut self.image, gx - 8.0, gy - 8.0, gx + 8.0, gy + 8.0, red, 3);
            draw::line(&mut self.image, gx - 8.0, gy + 8.0, gx + 8.0, gy - 8.0, red, 3);
            draw::label(&mut self.image, gx as i64 - 16, gy as i64 + 12, "goal", 1);
        }
    }

    fn draw_title(&mut self, name: &str) {
        draw::text(&mut self.image, self.margin as i64, 6, name, Rgb([20, 20, 20]), 1);
    }

    fn draw_legend(&mut self, world: &World, look: &GroundAppearance) {
        let x = i64::from(self.image.width() - LEGEND_WIDTH) + 10;
        let mut y = self.legend_top;
        draw::text(&mut self.image, x, y, "surfaces", Rgb([20, 20, 20]), 1);
        y += 16;
        let mut used: Vec<u8> = vec![world.surface_index(&world.config.default_surface).unwrap_or(0)];
        for r in &world.config.regions {
            if let Some(i) = world.surface_index(&r.surface) {
                if !used.contains(&i) {
                    used.push(i);
                }
            }
        }
        for s in used {
            let name = world.surface_name(s);
            let untrained = world.config.untrained.iter().any(|u| u == name);
            draw::filled_rect(&mut self.image, x, y, 22, 14, Rgb(look.mean_color(s)));
            draw::rect_outline(&mut self.image, x, y, 22, 14, Rgb([0, 0, 0]));
            let text = if untrained {
                format!("{name} (untrained)")
            } else {
                name.to_string()
            };
            draw::text(&mut self.image, x + 28, y + 3, &text, Rgb([20, 20, 20]), 1);
            y += 20;
        }
        if !world.obstacles.is_empty() {
            draw::filled_rect(&mut self.image, x, y, 22, 14, Rgb([70, 55, 45]));
            draw::text(&mut self.image, x + 28, y + 3, "obstacle", Rgb([20, 20, 20]), 1);
            y += 20;
        }
        draw::text(&mut self.image, x, y + 4, "grid: 1 m", Rgb([90, 90, 90]), 1);
        self.legend_top = y + 24;
    }

    /// Where callers may add more legend lines.
    pub fn legend_cursor(&self) -> (i64, i64) {
        (i64::from(self.image.width() - LEGEND_WIDTH) + 10, self.legend_top)
    }
}
