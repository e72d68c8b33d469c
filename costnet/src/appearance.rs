//! Novelty from appearance alone: a diagonal Gaussian mixture over colour and texture statistics of
//! the raw patch, fitted on the training patches, that calls a patch unfamiliar when its negative
//! log-likelihood exceeds the training distribution's mean plus k standard deviations.
//!
//! Why not the cost network's own features (the prototypes in [`crate::model::Novelty`]): they are
//! trained to keep only what predicts the label, so two grounds that shake alike (or that the network
//! never learned to tell apart) land on the same features. Untrained mud, priced like the gravel
//! round it, was the result (`docs/training.md`). Colour and texture energy are what the cost does
//! not need and what tells a new ground from the trained ones; a mixture over them is a few hundred
//! numbers, fits in milliseconds on the trainer and scores a frame's patches in well under a
//! millisecond on the robot (`terrapn-eval novelty` measures it against the prototypes and an
//! ensemble-free alternative).
//!
//! The statistics are chosen to move little with the distance the ground is seen from: chromaticity
//! and brightness are averages, and the texture terms are contrasts relative to the patch's own
//! brightness at three scales, so a far patch (a mip-averaged view of more ground) differs from a near
//! one mostly in its fine-scale energy, which the training patches cover when they are cut at every
//! distance the camera sees the ground from.

use rand::Rng;
use std::f32::consts::FRAC_PI_2;
use terrapn_protocol::NamedTensor;

/// Length of [`appearance_features`].
pub const APPEARANCE_FEATURES: usize = 9;

/// Tensor names of the shipped mixture: means [K, D], variances [K, D], log weights [K], and the
/// threshold [familiar, full, unfamiliar_cost].
pub const APPEARANCE_MEANS: &str = "appearance.means";
pub const APPEARANCE_VARIANCES: &str = "appearance.variances";
pub const APPEARANCE_LOG_WEIGHTS: &str = "appearance.log_weights";
pub const APPEARANCE_THRESHOLD: &str = "appearance.threshold";

/// Largest mixture a weights file may carry: bounds what an untrusted file can make the robot score.
pub const MAX_COMPONENTS: usize = 256;

/// Colour and texture statistics of an n×n RGB patch (row-major bytes): mean chromaticity r and g,
/// log brightness, log relative contrast, log relative gradient energy at 1× and 2× and 4×, and the log
/// spread of the per-pixel chromaticities. Shorter input gives zeros (never a panic).
pub fn appearance_features(patch_rgb: &[u8], n: usize) -> [f32; APPEARANCE_FEATURES] {
    let pixels = n * n;
    if n < 4 || patch_rgb.len() < pixels * 3 {
        return [0.0; APPEARANCE_FEATURES];
    }
    let mut luma = Vec::with_capacity(pixels);
    let (mut sum_r, mut sum_g, mut sum_s) = (0.0f64, 0.0f64, 0.0f64);
    let (mut cr, mut cr2, mut cg, mut cg2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for px in patch_rgb[..pixels * 3].chunks_exact(3) {
        let (r, g, b) = (f64::from(px[0]), f64::from(px[1]), f64::from(px[2]));
        let s = r + g + b;
        sum_r += r;
        sum_g += g;
        sum_s += s;
        let (pr, pg) = ((r + 1.0) / (s + 3.0), (g + 1.0) / (s + 3.0));
        cr += pr;
        cr2 += pr * pr;
        cg += pg;
        cg2 += pg * pg;
        luma.push((s / 3.0) as f32);
    }
    let count = pixels as f64;
    let mean_y = sum_s / 3.0 / count;
    let var_y = luma.iter().map(|&y| (f64::from(y) - mean_y).powi(2)).sum::<f64>() / count;
    let spread = |sum: f64, sum2: f64| ((sum2 / count - (sum / count).powi(2)).max(0.0)).sqrt();
    let rel = mean_y + 1.0;
    let fine = gradient_energy(&luma, n);
    let half = box_down(&luma, n);
    let mid = gradient_energy(&half, n / 2);
    let quarter = box_down(&half, n / 2);
    let coarse = gradient_energy(&quarter, n / 4);
    [
        ((sum_r + 1.0) / (sum_s + 3.0)) as f32,
        ((sum_g + 1.0) / (sum_s + 3.0)) as f32,
        (mean_y + 1.0).ln() as f32,
        (var_y.sqrt() / rel + 0.005).ln() as f32,
        (fine / rel + 0.002).ln() as f32,
        (mid / rel + 0.002).ln() as f32,
        (coarse / rel + 0.002).ln() as f32,
        (spread(cr, cr2) + 0.002).ln() as f32,
        (spread(cg, cg2) + 0.002).ln() as f32,
    ]
}

/// Mean of |∂x| + |∂y| (forward differences) of an m×m image.
fn gradient_energy(img: &[f32], m: usize) -> f64 {
    if m < 2 {
        return 0.0;
    }
    let mut sum = 0.0f64;
    for y in 0..m - 1 {
        for x in 0..m - 1 {
            let c = img[y * m + x];
            sum += f64::from((img[y * m + x + 1] - c).abs() + (img[(y + 1) * m + x] - c).abs());
        }
    }
    sum / ((m - 1) * (m - 1)) as f64
}

/// 2×2 box average of an m×m image into (m/2)×(m/2).
fn box_down(img: &[f32], m: usize) -> Vec<f32> {
    let h = m / 2;
    let mut out = Vec::with_capacity(h * h);
    for y in 0..h {
        for x in 0..h {
            let at = |dy: usize, dx: usize| img[(2 * y + dy) * m + 2 * x + dx];
            out.push(0.25 * (at(0, 0) + at(0, 1) + at(1, 0) + at(1, 1)));
        }
    }
    out
}

type Feature = [f32; APPEARANCE_FEATURES];

/// A diagonal Gaussian mixture over [`appearance_features`], with its familiarity threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct AppearanceModel {
    pub means: Vec<Feature>,
    pub variances: Vec<Feature>,
    pub log_weights: Vec<f32>,
    pub threshold: AppearanceThreshold,
}

/// Where a novelty score (the mixture's negative log-likelihood, the neighbours' distance,
/// [`crate::appearance_neighbours`]) turns a patch unfamiliar, and what it then costs: one scheme for
/// both appearance tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AppearanceThreshold {
    /// At or below this score a patch is familiar: the held-out mean + k·std.
    pub familiar: f32,
    /// At this score (and beyond) an unfamiliar patch costs π/2.
    pub full: f32,
    /// The least cost of an unfamiliar patch (rad): the robot's `unknown_cost` or more.
    pub unfamiliar_cost: f32,
}

impl AppearanceThreshold {
    /// Familiar up to the mean of the held-out patches' `scores` + `familiar_sigmas` standard
    /// deviations, π/2 from + `full_sigmas` (never below the familiar bound).
    pub fn from_scores(scores: &[f64], familiar_sigmas: f32, full_sigmas: f32, unfamiliar_cost: f32) -> Self {
        let n = scores.len().max(1) as f64;
        let mean = scores.iter().sum::<f64>() / n;
        let std = (scores.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
        Self {
            familiar: (mean + f64::from(familiar_sigmas) * std) as f32,
            full: (mean + f64::from(full_sigmas.max(familiar_sigmas)) * std) as f32,
            unfamiliar_cost,
        }
    }

    /// The least cost a patch of this score gets: 0 while familiar, then from `unfamiliar_cost` up
    /// to π/2 at `full` (π/2 for NaN: a patch that cannot be judged is not familiar).
    pub fn cost_floor(&self, score: f32) -> f32 {
        if score.is_nan() {
            return FRAC_PI_2;
        }
        if score <= self.familiar {
            return 0.0;
        }
        let t = ((score - self.familiar) / (self.full - self.familiar).max(1e-3)).clamp(0.0, 1.0);
        self.unfamiliar_cost + (FRAC_PI_2 - self.unfamiliar_cost) * t
    }
}

/// A named tensor's shape and values, every value finite; an error names it and the tensor it
/// travels beside (a weights body carries both or neither).
pub(crate) fn finite_tensor(
    tensors: &[NamedTensor],
    name: &str,
    beside: &str,
) -> Result<(Vec<u32>, Vec<f32>), String> {
    let t = tensors
        .iter()
        .find(|t| t.name == name)
        .ok_or_else(|| format!("{name} missing beside {beside}"))?;
    let v = t.values()?;
    if v.iter().any(|x| !x.is_finite()) {
        return Err(format!("{name} has non-finite values"));
    }
    Ok((t.shape.clone(), v))
}

impl AppearanceModel {
    /// −log p(x) under the mixture (log-sum-exp, so far-away points do not underflow to +∞).
    pub fn nll(&self, x: &Feature) -> f32 {
        self.nlls(std::slice::from_ref(x))[0]
    }

    /// −log p(x) of every point: the per-component constants are worked out once for the batch
    /// (a frame's patches, an EM pass), not once per point and component.
    pub fn nlls(&self, xs: &[Feature]) -> Vec<f32> {
        let prepared = Prepared::of(self);
        let mut terms = Vec::with_capacity(self.means.len());
        xs.iter()
            .map(|x| {
                prepared.log_terms(x, &mut terms);
                -log_sum_exp(&terms)
            })
            .collect()
    }

    /// The least cost a patch of this NLL gets ([`AppearanceThreshold::cost_floor`]).
    pub fn cost_floor(&self, nll: f32) -> f32 {
        self.threshold.cost_floor(nll)
    }

    /// The mixture and threshold as named tensors for a weights body.
    pub fn to_tensors(&self) -> Vec<NamedTensor> {
        let k = self.means.len() as u32;
        let d = APPEARANCE_FEATURES as u32;
        let flat = |rows: &[Feature]| rows.iter().flatten().copied().collect::<Vec<f32>>();
        let t = self.threshold;
        vec![
            NamedTensor::from_values(APPEARANCE_MEANS, &[k, d], &flat(&self.means)),
            NamedTensor::from_values(APPEARANCE_VARIANCES, &[k, d], &flat(&self.variances)),
            NamedTensor::from_values(APPEARANCE_LOG_WEIGHTS, &[k], &self.log_weights),
            NamedTensor::from_values(
                APPEARANCE_THRESHOLD,
                &[3],
                &[t.familiar, t.full, t.unfamiliar_cost],
            ),
        ]
    }

    /// The mixture from a weights body's tensors: `Ok(None)` when it carries none, an error naming
    /// the tensor when one is malformed (wrong shape, non-finite, a variance ≤ 0, too many components).
    pub fn from_tensors(tensors: &[NamedTensor]) -> Result<Option<Self>, String> {
        let find = |name: &str| tensors.iter().find(|t| t.name == name);
        let Some(means_t) = find(APPEARANCE_MEANS) else {
            return Ok(None);
        };
        let get = |name: &str| finite_tensor(tensors, name, APPEARANCE_MEANS);
        let d = APPEARANCE_FEATURES as u32;
        let k = match means_t.shape.as_slice() {
            [k, dd] if *dd == d && (1..=MAX_COMPONENTS as u32).contains(k) => *k as usize,
            s => {
                return Err(format!(
                    "{APPEARANCE_MEANS} has shape {s:?}, needs [K in 1..={MAX_COMPONENTS}, {d}]"
                ))
            }
        };
        let (_, means) = get(APPEARANCE_MEANS)?;
        let (vs, variances) = get(APPEARANCE_VARIANCES)?;
        let (ws, log_weights) = get(APPEARANCE_LOG_WEIGHTS)?;
        let (ts, threshold) = get(APPEARANCE_THRESHOLD)?;
        if vs != [k as u32, d] || variances.iter().any(|v| *v <= 0.0) {
            return Err(format!(
                "{APPEARANCE_VARIANCES}: [{k}, {d}] positive values needed"
            ));
        }
        if ws != [k as u32] {
            return Err(format!("{APPEARANCE_LOG_WEIGHTS}: [{k}] values needed"));
        }
        if ts != [3] || !(0.0..=FRAC_PI_2).contains(&threshold[2]) || threshold[1] < threshold[0] {
            return Err(format!(
                "{APPEARANCE_THRESHOLD}: [familiar, full ≥ familiar, unfamiliar_cost in [0, π/2]] needed, got {threshold:?}"
            ));
        }
        let rows = |v: &[f32]| -> Vec<Feature> {
            v.chunks_exact(APPEARANCE_FEATURES)
                .map(|c| std::array::from_fn(|i| c[i]))
                .collect()
        };
        Ok(Some(Self {
            means: rows(&means),
            variances: rows(&variances),
            log_weights,
            threshold: AppearanceThreshold {
                familiar: threshold[0],
                full: threshold[1],
                unfamiliar_cost: threshold[2],
            },
        }))
    }
}

fn log_sum_exp(terms: &[f32]) -> f32 {
    let top = terms.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    if !top.is_finite() {
        return top;
    }
    top + terms.iter().map(|t| (t - top).exp()).sum::<f32>().ln()
}

/// What every point's density needs of each component, computed once: its inverse variances, and
/// its log weight less half its log-determinant and the 2π terms.
struct Prepared<'a> {
    means: &'a [Feature],
    inverse_variances: Vec<Feature>,
    offsets: Vec<f32>,
}

impl<'a> Prepared<'a> {
    fn of(model: &'a AppearanceModel) -> Self {
        let ln_2pi = (2.0 * std::f32::consts::PI).ln();
        let inverse_variances = model.variances.iter().map(|v| v.map(|x| 1.0 / x)).collect();
        let offsets = model
            .variances
            .iter()
            .zip(&model.log_weights)
            .map(|(v, lw)| lw - 0.5 * v.iter().map(|x| x.ln() + ln_2pi).sum::<f32>())
            .collect();
        Self {
            means: &model.means,
            inverse_variances,
            offsets,
        }
    }

    /// log(weight_j · N(x; mean_j, variance_j)) of every component j, into `out`.
    fn log_terms(&self, x: &Feature, out: &mut Vec<f32>) {
        out.clear();
        out.extend(
            self.means
                .iter()
                .zip(&self.inverse_variances)
                .zip(&self.offsets)
                .map(|((m, iv), offset)| {
                    let quad: f32 = (0..APPEARANCE_FEATURES)
                        .map(|d| (x[d] - m[d]).powi(2) * iv[d])
                        .sum();
                    offset - 0.5 * quad
                }),
        );
    }
}

/// How a mixture is fitted and where its threshold sits.
#[derive(Debug, Clone, Copy)]
pub struct AppearanceFit {
    pub components: usize,
    /// EM iterations after the k-means++ start.
    pub iterations: usize,
    /// Familiar up to the held-out NLL's mean + this many standard deviations ...
    pub familiar_sigmas: f32,
    /// ... and π/2 at the mean + this many.
    pub full_sigmas: f32,
    pub unfamiliar_cost: f32,
}

/// Fit the mixture on `train` (EM from a k-means++ start) and set its threshold from the NLL of
/// `held_out` (the training points themselves when it has fewer than 20: they sit closer to their own
/// components, so the threshold is then tighter). `None` with fewer points than 2 per component.
pub fn fit(
    train: &[Feature],
    held_out: &[Feature],
    fit: &AppearanceFit,
    rng: &mut impl Rng,
) -> Option<AppearanceModel> {
    let k = fit.components.clamp(1, MAX_COMPONENTS);
    if train.len() < 2 * k {
        return None;
    }
    let floor = variance_floor(train);
    let mut model = AppearanceModel {
        means: kmeans_plus_plus(train, k, rng),
        variances: vec![global_variance(train); k],
        log_weights: vec![-(k as f32).ln(); k],
        threshold: AppearanceThreshold {
            familiar: f32::INFINITY,
            full: f32::INFINITY,
            unfamiliar_cost: fit.unfamiliar_cost,
        },
    };
    for _ in 0..fit.iterations {
        em_step(&mut model, train, &floor);
    }
    let reference = if held_out.len() >= 20 { held_out } else { train };
    let nlls: Vec<f64> = model.nlls(reference).into_iter().map(f64::from).collect();
    model.threshold =
        AppearanceThreshold::from_scores(&nlls, fit.familiar_sigmas, fit.full_sigmas, fit.unfamiliar_cost);
    Some(model)
}

/// A component's variance never falls below 1 % of the data's own per feature (nor 1e-6): a
/// component that collapses onto a few near-identical patches would call every other view of the
/// same ground unfamiliar.
fn variance_floor(data: &[Feature]) -> Feature {
    global_variance(data).map(|v| (0.01 * v).max(1e-6))
}

fn global_variance(data: &[Feature]) -> Feature {
    let n = data.len().max(1) as f32;
    std::array::from_fn(|d| {
        let mean = data.iter().map(|x| x[d]).sum::<f32>() / n;
        (data.iter().map(|x| (x[d] - mean).powi(2)).sum::<f32>() / n).max(1e-6)
    })
}

fn squared_distance(a: &Feature, b: &Feature, scale: &Feature) -> f32 {
    (0..APPEARANCE_FEATURES)
        .map(|d| (a[d] - b[d]).powi(2) / scale[d])
        .sum()
}

/// k-means++ seeds (distances in units of each feature's variance).
fn kmeans_plus_plus(data: &[Feature], k: usize, rng: &mut impl Rng) -> Vec<Feature> {
    let scale = global_variance(data);
    let mut centres = vec![data[rng.gen_range(0..data.len())]];
    let mut nearest: Vec<f32> = data
        .iter()
        .map(|x| squared_distance(x, &centres[0], &scale))
        .collect();
    while centres.len() < k {
        let total: f32 = nearest.iter().sum();
        let pick = if total > 0.0 {
            let mut r = rng.gen::<f32>() * total;
            nearest
                .iter()
                .position(|&d| {
                    r -= d;
                    r <= 0.0
                })
                .unwrap_or(data.len() - 1)
        } else {
            rng.gen_range(0..data.len())
        };
        let c = data[pick];
        for (n, x) in nearest.iter_mut().zip(data) {
            *n = n.min(squared_distance(x, &c, &scale));
        }
        centres.push(c);
    }
    centres
}

/// One EM iteration with diagonal covariances, each variance at least `floor`.
fn em_step(model: &mut AppearanceModel, data: &[Feature], floor: &Feature) {
    let k = model.means.len();
    let mut weight = vec![0.0f64; k];
    let mut sum = vec![[0.0f64; APPEARANCE_FEATURES]; k];
    let mut sum2 = vec![[0.0f64; APPEARANCE_FEATURES]; k];
    let prepared = Prepared::of(model);
    let mut logs = Vec::with_capacity(k);
    for x in data {
        prepared.log_terms(x, &mut logs);
        let norm = log_sum_exp(&logs);
        for j in 0..k {
            let r = f64::from((logs[j] - norm).exp());
            weight[j] += r;
            for d in 0..APPEARANCE_FEATURES {
                let xd = f64::from(x[d]);
                sum[j][d] += r * xd;
                sum2[j][d] += r * xd * xd;
            }
        }
    }
    let n = data.len() as f64;
    for j in 0..k {
        // A component that lost every point keeps its place and takes a tiny weight, not a NaN.
        let w = weight[j].max(1e-9);
        model.log_weights[j] = ((w / n) as f32).ln();
        for d in 0..APPEARANCE_FEATURES {
            let mean = sum[j][d] / w;
            let var = (sum2[j][d] / w - mean * mean) as f32;
            if weight[j] > 1e-6 {
                model.means[j][d] = mean as f32;
            }
            model.variances[j][d] = var.max(floor[d]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// An n×n patch of one colour with ± `amplitude` noise from a fixed pattern.
    fn patch(n: usize, rgb: [u8; 3], amplitude: i32, seed: u64) -> Vec<u8> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n * n)
            .flat_map(|_| {
                let d = if amplitude > 0 {
                    rng.gen_range(-amplitude..=amplitude)
                } else {
                    0
                };
                rgb.map(|c| (i32::from(c) + d).clamp(0, 255) as u8)
            })
            .collect()
    }

    #[test]
    fn features_of_a_flat_grey_patch_are_the_hand_derived_ones() {
        let f = appearance_features(&patch(8, [100, 100, 100], 0, 0), 8);
        // Chromaticity (100 · 64 + 1) / (300 · 64 + 3) for r and g; brightness ln(101); no contrast,
        // no gradient, no chromaticity spread: the logs of the offsets.
        let c = (6400.0 + 1.0) / (19200.0 + 3.0);
        assert!((f[0] - c).abs() < 1e-6 && (f[1] - c).abs() < 1e-6, "{f:?}");
        assert!((f[2] - 101.0f32.ln()).abs() < 1e-5);
        assert!((f[3] - 0.005f32.ln()).abs() < 1e-5);
        for g in &f[4..7] {
            assert!((g - 0.002f32.ln()).abs() < 1e-5, "{f:?}");
        }
        assert!((f[7] - 0.002f32.ln()).abs() < 1e-4 && (f[8] - 0.002f32.ln()).abs() < 1e-4);
        // Too short: zeros, no panic.
        assert_eq!(appearance_features(&[1, 2, 3], 8), [0.0; APPEARANCE_FEATURES]);
    }

    #[test]
    fn a_fine_checkerboard_has_gradient_only_at_the_finest_scale() {
        let n = 8;
        let img: Vec<u8> = (0..n * n)
            .flat_map(|i| {
                let v = if (i % n + i / n) % 2 == 0 { 50 } else { 150 };
                [v, v, v]
            })
            .collect();
        let f = appearance_features(&img, n);
        // |∂x| + |∂y| = 200 everywhere at 1×, over a mean brightness of 100; the 2×2 averages are flat.
        assert!((f[4] - (200.0f32 / 101.0 + 0.002).ln()).abs() < 1e-4, "{f:?}");
        assert!((f[5] - 0.002f32.ln()).abs() < 1e-4, "{f:?}");
    }

    #[test]
    fn one_component_nll_is_the_gaussian_by_hand() {
        let model = AppearanceModel {
            means: vec![[0.0; APPEARANCE_FEATURES]],
            variances: vec![[4.0; APPEARANCE_FEATURES]],
            log_weights: vec![0.0],
            threshold: AppearanceThreshold {
                familiar: 0.0,
                full: 1.0,
                unfamiliar_cost: 0.6,
            },
        };
        let mut x = [0.0; APPEARANCE_FEATURES];
        x[0] = 2.0;
        // −log N = ½ (x²/σ² + D ln σ² + D ln 2π) = ½ (1 + 9 ln 4 + 9 ln 2π).
        let d = APPEARANCE_FEATURES as f32;
        let expected = 0.5 * (1.0 + d * 4.0f32.ln() + d * (2.0 * std::f32::consts::PI).ln());
        assert!(
            (model.nll(&x) - expected).abs() < 1e-4,
            "{} {expected}",
            model.nll(&x)
        );
        // Floors: familiar → 0; just past the threshold → the unfamiliar cost; at full → π/2.
        assert_eq!(model.cost_floor(-1.0), 0.0);
        assert!((model.cost_floor(1e-4) - 0.6).abs() < 1e-3);
        assert!((model.cost_floor(5.0) - FRAC_PI_2).abs() < 1e-6);
        assert_eq!(model.cost_floor(f32::NAN), FRAC_PI_2);
    }

    fn fitted() -> (AppearanceModel, Vec<Feature>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // Two trained grounds: smooth grey and noisy green, 60 views each; held out: 30 more each.
        let views = |rgb, amp, from: u64, count: u64| -> Vec<Feature> {
            (from..from + count)
                .map(|s| appearance_features(&patch(50, rgb, amp, s), 50))
                .collect()
        };
        let mut train = views([120, 120, 120], 6, 0, 60);
        train.extend(views([60, 120, 40], 30, 100, 60));
        let mut held = views([120, 120, 120], 6, 200, 30);
        held.extend(views([60, 120, 40], 30, 300, 30));
        let cfg = AppearanceFit {
            components: 4,
            iterations: 30,
            familiar_sigmas: 3.0,
            full_sigmas: 6.0,
            unfamiliar_cost: 0.6,
        };
        (fit(&train, &held, &cfg, &mut rng).expect("enough points"), held)
    }

    #[test]
    fn a_novel_patch_scores_above_the_threshold_and_trained_ones_below() {
        let (model, held) = fitted();
        let familiar = held
            .iter()
            .filter(|x| model.nll(x) <= model.threshold.familiar)
            .count();
        assert!(
            familiar as f32 >= 0.95 * held.len() as f32,
            "{familiar} of {}",
            held.len()
        );
        // Brown, coarse: neither trained ground.
        for (s, rgb, amp) in [(900, [110, 80, 50], 20), (901, [200, 200, 200], 60)] {
            let x = appearance_features(&patch(50, rgb, amp, s), 50);
            let nll = model.nll(&x);
            assert!(
                nll > model.threshold.familiar,
                "{rgb:?}: {nll} {:?}",
                model.threshold
            );
            assert!(model.cost_floor(nll) >= 0.6);
        }
    }

    #[test]
    fn the_mixture_survives_its_tensors_and_malformed_ones_are_refused() {
        let (model, _) = fitted();
        let tensors = model.to_tensors();
        assert_eq!(AppearanceModel::from_tensors(&tensors), Ok(Some(model.clone())));
        assert_eq!(AppearanceModel::from_tensors(&[]), Ok(None));
        let mut bad = tensors.clone();
        bad[1] = NamedTensor::from_values(APPEARANCE_VARIANCES, &[1, 9], &[0.0; 9]);
        assert!(AppearanceModel::from_tensors(&bad).is_err());
        let mut bad = tensors;
        bad[3] = NamedTensor::from_values(APPEARANCE_THRESHOLD, &[3], &[1.0, 0.0, 0.6]);
        assert!(AppearanceModel::from_tensors(&bad).is_err());
    }
}
