//! The camera: each pixel's ray is cast to the ground plane and coloured by the surface photograph
//! there; rays above the horizon see sky; obstacles stand as textured vertical prisms.
//!
//! Everything that depends only on the camera model (each pixel's ground point in the robot frame, its
//! mip level, its haze, its ray slope) is precomputed once, so a frame costs one rotation, one surface
//! lookup and one texel fetch per pixel.

use crate::appearance::{GroundAppearance, VariantCache};
use crate::hash;
use crate::world::{Shape, World};
use image::RgbImage;
use terrapn_core::geometry::{CameraModel, Pose2};

const SKY_TOP: [f32; 3] = [110.0, 150.0, 215.0];
const HAZE: [f32; 3] = [198.0, 210.0, 228.0];

pub struct CameraRenderer {
    model: CameraModel,
    width: usize,
    height: usize,
    /// Robot-frame ground point of each pixel (NaN: no ground within the haze distance).
    ground: Vec<[f32; 2]>,
    /// Haze opacity of each pixel, 0..=256.
    haze: Vec<u16>,
    /// Mip level of each image row.
    row_level: Vec<u8>,
    /// Per pixel: vertical over horizontal component of the ray (for obstacle heights).
    slope: Vec<f32>,
    /// Per column: unit horizontal ray direction in the robot frame.
    column_dir: Vec<(f64, f64)>,
    sky: Vec<[u8; 3]>,
    haze_distance: f64,
}

impl CameraRenderer {
    pub fn new(model: &CameraModel, texels_per_metre: f64, haze_distance: f64) -> Self {
        let (w, h) = (model.width as usize, model.height as usize);
        let mut ground = vec![[f32::NAN; 2]; w * h];
        let mut haze = vec![256u16; w * h];
        let mut slope = vec![0f32; w * h];
        let cam = model.position();
        for v in 0..h {
            for u in 0..w {
                let (uc, vc) = (u as f64 + 0.5, v as f64 + 0.5);
                let d = model.ray_robot(uc, vc);
                let hn = d.x.hypot(d.y).max(1e-12);
                slope[v * w + u] = (d.z / hn) as f32;
                if let Some((x, y)) = model.pixel_to_ground(uc, vc) {
                    let dist = (x - cam.x).hypot(y - cam.y);
                    if dist < haze_distance {
                        ground[v * w + u] = [x as f32, y as f32];
                        let a = ((dist / haze_distance).powi(2) * 256.0).clamp(0.0, 256.0);
                        haze[v * w + u] = a as u16;
                    }
                }
            }
        }
        let row_level = (0..h)
            .map(|v| {
                let (uc, vc) = (w as f64 / 2.0, v as f64 + 0.5);
                match (
                    model.pixel_to_ground(uc, vc),
                    model.pixel_to_ground(uc + 1.0, vc + 1.0),
                ) {
                    (Some(a), Some(b)) => {
                        let footprint = (b.0 - a.0).abs().max((b.1 - a.1).abs()) * texels_per_metre;
                        footprint.max(1.0).log2().floor().clamp(0.0, 7.0) as u8
                    }
                    _ => 7,
                }
            })
            .collect();
        let column_dir = (0..w)
            .map(|u| {
                let d = model.ray_robot(u as f64 + 0.5, model.cy);
                let n = d.x.hypot(d.y).max(1e-12);
                (d.x / n, d.y / n)
            })
            .collect();
        let sky = (0..h)
            .map(|v| {
                let t = (v as f32 / h as f32 * 2.5).min(1.0);
                std::array::from_fn(|c| (SKY_TOP[c] + (HAZE[c] - SKY_TOP[c]) * t) as u8)
            })
            .collect();
        Self {
            model: model.clone(),
            width: w,
            height: h,
            ground,
            haze,
            row_level,
            slope,
            column_dir,
            sky,
            haze_distance,
        }
    }

    pub fn model(&self) -> &CameraModel {
        &self.model
    }

    /// Render the view from the robot at `pose`.
    pub fn render(&self, pose: &Pose2, world: &World, look: &GroundAppearance) -> RgbImage {
        let mut img = RgbImage::new(self.width as u32, self.height as u32);
        self.render_into(pose, world, look, &mut img);
        img
    }

    pub fn render_into(&self, pose: &Pose2, world: &World, look: &GroundAppearance, img: &mut RgbImage) {
        let (s, c) = (pose.theta.sin() as f32, pose.theta.cos() as f32);
        let (px, py) = (pose.x as f32, pose.y as f32);
        let w = self.width;
        let buf: &mut [u8] = img.as_mut();
        let mut cache = VariantCache::default();
        let rows = buf
            .chunks_exact_mut(w * 3)
            .zip(self.ground.chunks_exact(w))
            .zip(self.haze.chunks_exact(w))
            .zip(self.row_level.iter().zip(&self.sky));
        for (((row, ground), haze), (&level, sky)) in rows {
            let level = usize::from(level);
            for ((out, &[gx, gy]), &a) in row.chunks_exact_mut(3).zip(ground).zip(haze) {
                if gx.is_nan() {
                    out.copy_from_slice(sky);
                    continue;
                }
                let wx = f64::from(px + c * gx - s * gy);
                let wy = f64::from(py + s * gx + c * gy);
                let surface = world.surface_at(wx, wy);
                let texel = look.sample_cached(&mut cache, surface, wx, wy, level);
                let a = u32::from(a);
                for ch in 0..3 {
                    out[ch] = ((u32::from(texel[ch]) * (256 - a) + HAZE[ch] as u32 * a) >> 8) as u8;
                }
            }
        }
        if !world.obstacles.is_empty() {
            self.draw_obstacles(pose, world, buf);
        }
    }

    /// Obstacles as vertical prisms: per column, the nearest hit along the column's horizontal ray;
    /// per pixel, whether the ray passes the hit distance between the ground and the obstacle's top.
    fn draw_obstacles(&self, pose: &Pose2, world: &World, buf: &mut [u8]) {
        let cam = self.model.position();
        let (cx, cy) = pose.transform_point(cam.x, cam.y);
        let (s, c) = pose.theta.sin_cos();
        let w = self.width;
        for (u, &(dx, dy)) in self.column_dir.iter().enumerate() {
            let (wx, wy) = (c * dx - s * dy, s * dx + c * dy);
            let Some((dist, idx)) = world.ray_cast(cx, cy, wx, wy, self.haze_distance) else {
                continue;
            };
            let obstacle = &world.obstacles[idx];
            let base: [f32; 3] = match obstacle.shape {
                Shape::Circle(_) => [92.0, 70.0, 52.0],
                Shape::Box(_) => [120.0, 100.0, 78.0],
            };
            let (hx, hy) = (cx + wx * dist, cy + wy * dist);
            let stripe = ((hx + hy) * 12.0).floor() as i64;
            let haze = ((dist / self.haze_distance).powi(2)).min(1.0) as f32;
            let shade = (1.0 / (1.0 + 0.05 * dist)) as f32;
            for v in 0..self.height {
                let z = cam.z + f64::from(self.slope[v * w + u]) * dist;
                if z < 0.0 || z > obstacle.height {
                    continue;
                }
                let grain = 0.8 + 0.4 * hash::unit(hash::cell(idx as u64, stripe, (z * 20.0) as i64)) as f32;
                let o = (v * w + u) * 3;
                for ch in 0..3 {
                    let col = base[ch] * grain * shade;
                    buf[o + ch] = (col * (1.0 - haze) + HAZE[ch] * haze).clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}
