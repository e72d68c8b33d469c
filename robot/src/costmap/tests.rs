//! Layout properties on a real-photo image: two textures meeting at a straight boundary.

use super::sampling::{self, Grid, PatchBox};
use super::weak_seg::WeakSegParams;
use super::{CostMapper, Sampling};
use image::RgbImage;
use std::path::Path;

fn texture(name: &str) -> RgbImage {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../assets/textures/{name}/{name}_00.png"));
    image::open(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
}

/// 640×480: `left` texture for x < boundary, `right` beyond (tiled).
pub(crate) fn two_textures(left: &str, right: &str, boundary: u32) -> RgbImage {
    two_textures_scaled(&texture(left), &texture(right), boundary, 1.0)
}

/// [`two_textures`] with the right texture's brightness multiplied by `gain`.
fn two_textures_scaled(a: &RgbImage, b: &RgbImage, boundary: u32, gain: f64) -> RgbImage {
    RgbImage::from_fn(640, 480, |x, y| {
        if x < boundary {
            *a.get_pixel(x % a.width(), y % a.height())
        } else {
            let p = b.get_pixel(x % b.width(), y % b.height());
            image::Rgb(p.0.map(|c| (f64::from(c) * gain).round().clamp(0.0, 255.0) as u8))
        }
    })
}

fn mapper() -> CostMapper {
    CostMapper {
        n: 50,
        xi: 0.8,
        segment_painting: true,
        native_scale_crops: true,
        patch_colour_step: 0.0,
        seg: WeakSegParams {
            max_components: 5,
            scale: 8,
            min_marker_fraction: 0.01,
            blur_radius: 3,
            colour: true,
            ridge_components: 2,
        },
    }
}

fn coverage(grid: &Grid, boxes: &[PatchBox]) -> Vec<u32> {
    let (w, h) = (grid.cols * grid.n, grid.rows * grid.n);
    let mut cover = vec![0u32; (w * h) as usize];
    for b in boxes {
        for y in b.y..b.y + b.size {
            for x in b.x..b.x + b.size {
                if x < w && y < h {
                    cover[(y * w + x) as usize] += 1;
                } else {
                    cover[0] += 1000; // a box outside the frame fails the test below
                }
            }
        }
    }
    cover
}

/// The layout of a frame split at x = 325 by a surface boundary: fewer patches than uniform, every
/// pixel covered once, small patches near the boundary and large ones far from it, and none larger
/// than 2n across it.
fn assert_patches_concentrate_on_the_boundary(img: &RgbImage, name: &str) {
    let layout = mapper().layout(img, Sampling::NonUniform);
    let uniform = sampling::uniform(&layout.grid);
    assert!(
        layout.boxes.len() < uniform.len(),
        "{name}: {} patches, uniform {}",
        layout.boxes.len(),
        uniform.len()
    );
    assert!(coverage(&layout.grid, &layout.boxes).iter().all(|&c| c == 1));
    // Boundary at x = 325 (resized 330).
    let boundary = 325.0 / layout.grid.sx;
    let distance = |b: &PatchBox| {
        let (x0, x1) = (f64::from(b.x), f64::from(b.x + b.size));
        if boundary >= x0 && boundary < x1 {
            0.0
        } else {
            (boundary - x0).abs().min((boundary - x1).abs())
        }
    };
    let mean_size = |near: bool| {
        let sizes: Vec<f64> = layout
            .boxes
            .iter()
            .filter(|b| (distance(b) < 60.0) == near)
            .map(|b| f64::from(b.size))
            .collect();
        sizes.iter().sum::<f64>() / sizes.len().max(1) as f64
    };
    let (near, far) = (mean_size(true), mean_size(false));
    assert!(
        near < far,
        "{name}: mean patch size near the boundary {near}, far {far}"
    );
    let crossing = layout.boxes.iter().filter(|b| distance(b) == 0.0);
    assert!(
        crossing.clone().all(|b| b.size <= 100),
        "{name}: large patch across the boundary"
    );
}

#[test]
fn patches_concentrate_on_the_boundary_and_cover_every_pixel_once() {
    for (left, right) in [("asphalt", "grass"), ("concrete", "leaves")] {
        assert_patches_concentrate_on_the_boundary(
            &two_textures(left, right, 325),
            &format!("{left}/{right}"),
        );
    }
}

#[test]
fn a_surface_boundary_is_found_below_a_stronger_edge() {
    // A camera frame's horizon: sky above row 100, the ground's two surfaces below. The sky's edge
    // is the strongest in the frame and takes the mixture's highest component; the surfaces'
    // boundary must still split them.
    let ground = two_textures("concrete", "grass", 325);
    let img = RgbImage::from_fn(640, 480, |x, y| {
        if y < 100 {
            image::Rgb([140, 185, 235])
        } else {
            *ground.get_pixel(x, y)
        }
    });
    assert_patches_concentrate_on_the_boundary(&img, "concrete/grass under a sky");
}

/// Mean luma (0.299 R + 0.587 G + 0.114 B) of an image.
fn mean_luma(img: &RgbImage) -> f64 {
    let sum: f64 = img
        .pixels()
        .map(|p| 0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]))
        .sum();
    sum / f64::from(img.width() * img.height())
}

/// The right half scaled in brightness so both halves have the same mean luma: only colour and
/// texture tell the surfaces apart.
fn two_textures_of_equal_brightness(left: &str, right: &str) -> RgbImage {
    let (a, b) = (texture(left), texture(right));
    let gain = mean_luma(&a) / mean_luma(&b);
    two_textures_scaled(&a, &b, 325, gain)
}

#[test]
fn a_boundary_between_surfaces_of_equal_brightness_is_found_by_colour() {
    for (left, right) in [("concrete", "grass"), ("asphalt", "leaves")] {
        let img = two_textures_of_equal_brightness(left, right);
        assert_patches_concentrate_on_the_boundary(&img, &format!("{left}/{right}, equal brightness"));
    }
}

#[test]
fn uniform_sampling_covers_every_pixel_once() {
    let img = two_textures("asphalt", "grass", 325);
    let layout = mapper().layout(&img, Sampling::Uniform);
    assert_eq!(layout.boxes.len(), 130);
    assert!(coverage(&layout.grid, &layout.boxes).iter().all(|&c| c == 1));
}

#[test]
#[ignore = "writes a picture of the segmentation to /tmp for a person to look at"]
fn sweep_segmentation_params() {
    for (l, r) in [
        ("asphalt", "grass"),
        ("concrete", "leaves"),
        ("tiles", "grass"),
        ("gravel", "asphalt"),
        ("mud", "grass"),
    ] {
        let img = two_textures(l, r, 325);
        for scale in [4usize, 8] {
            for radius in [1usize, 2, 3, 4] {
                let base = mapper();
                let m = CostMapper {
                    seg: WeakSegParams {
                        scale,
                        blur_radius: radius,
                        ..base.seg
                    },
                    ..base
                };
                let t = std::time::Instant::now();
                let layout = m.layout(&img, Sampling::NonUniform);
                let ms = t.elapsed().as_secs_f64() * 1e3;
                eprintln!(
                    "{l}/{r} scale {scale} r {radius}: regions {} boxes {} {ms:.2} ms",
                    layout.segmentation.map_or(0, |s| s.regions),
                    layout.boxes.len()
                );
            }
        }
    }
}

#[test]
#[ignore = "writes a picture of the segmentation to /tmp for a person to look at"]
fn dump_segmentation() {
    // Any image (e.g. a `terrapn-eval sim-preview` camera frame) with TERRAPN_SEG_IMAGE=path.
    let img = match std::env::var("TERRAPN_SEG_IMAGE") {
        Ok(path) => image::open(&path).expect("image").to_rgb8(),
        Err(_) => two_textures("concrete", "leaves", 325),
    };
    for colour in [false, true] {
        let mut m = mapper();
        m.seg.colour = colour;
        let layout = m.layout(&img, Sampling::NonUniform);
        let seg = layout.segmentation.expect("seg");
        eprintln!(
            "colour {colour}: regions {} thresholds {:?} boxes {}",
            seg.regions,
            seg.thresholds,
            layout.boxes.len()
        );
        let pic = RgbImage::from_fn(seg.width as u32, seg.height as u32, |x, y| {
            let l = seg.labels[y as usize * seg.width + x as usize] as u32;
            image::Rgb([(l * 67 % 256) as u8, (l * 151 % 256) as u8, (l * 29 % 256) as u8])
        });
        pic.save(format!("/tmp/seg-{colour}.png")).expect("save");
        let (grad, w, h) = super::weak_seg::debug_gradient(&img, &m.seg);
        let max = grad.iter().copied().fold(0.0f32, f32::max);
        let g = image::GrayImage::from_fn(w as u32, h as u32, |x, y| {
            image::Luma([(grad[y as usize * w + x as usize] / max * 255.0) as u8])
        });
        g.save(format!("/tmp/grad-{colour}.png")).expect("save");
    }
    img.save("/tmp/two.png").expect("save");
}
