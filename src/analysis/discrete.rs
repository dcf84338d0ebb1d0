//! The converged solution of the discrete system the solver solves (piecewise-constant patches,
//! one-sided faces), by an estimator that shares no quadrature with directed shooting, so that
//! it can measure it.
//!
//! `B_i = E_i + rho_i sum_j F_ij B_j`, with `F_ij` the area-averaged form factor: the chance
//! that a cosine-distributed ray from a uniform point of `i` first meets the front of `j`.
//!
//! - **Indirect light by gathering.** `N` rays leave stratified points of every patch in
//!   stratified cosine-distributed directions; the fraction that first meets the front of
//!   patch `j` estimates `F_ij` without bias (a back face or a miss counts for nothing, as
//!   one-sided faces and an open scene have it). A ray that meets an emitter takes only its
//!   reflected radiosity `B_j - E_j`: the emission is the direct light's part, below.
//! - **Direct light by quadrature.** An emitter's light is the sharpest in the scene and comes
//!   from little area, where gathering rays would rarely land. Each receiver is sampled at
//!   `k x k` jittered points; at each, every cell of every emitter (its delta areas) adds its
//!   exact unoccluded form factor (Lambert's contour integral, clipped to the horizon) times
//!   the visibility of a jittered point in the cell. An emitter far away (beyond seven of its
//!   diameters) is one cell. Visibility by a random point of a cell estimates the cell's
//!   visible fraction without bias; what is left is the kernel's variation inside a partly
//!   hidden cell, which shrinks with the cells.
//! - **An exact solve.** With both in hand the linear system is solved by Gauss–Seidel sweeps
//!   to round-off: no unshot power, no ambient term, no stop criterion.
//! - **Its own error bar.** Every patch's rays and points are drawn in two independent halves,
//!   and the system is solved with each half as well: half the difference of the two is an
//!   estimate of the whole solution's standard error, patch by patch.
//!
//! Every patch draws from its own streams keyed by (seed, patch, half), so the result is the
//! same on any number of threads.

use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::metrics::luminance;
use crate::gather::{direct_factors, gather_hits};
use crate::rng::Rng;
use crate::sampling::EmitterCells;
use crate::scene::{PatchId, Scene};
use crate::trace::SceneBvh;

/// How the discrete solution is estimated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GatherMethod {
    /// Gathering rays per patch, for the indirect light, in two halves.
    pub rays_per_patch: u32,
    /// Receiver points per patch for the direct light, in two halves each stratified over
    /// the patch (a half rounded to a square).
    pub direct_points: u32,
    /// Cells an emitter is cut into for the direct light, rounded to a square.
    pub emitter_cells: u32,
    pub seed: u64,
}

impl Default for GatherMethod {
    fn default() -> Self {
        GatherMethod { rays_per_patch: 65_536, direct_points: 64, emitter_cells: 1024, seed: 1 }
    }
}

/// What [`solve`] found.
#[derive(Clone, Debug)]
pub struct DiscreteSolution {
    /// Per patch, emission included.
    pub radiosity: Vec<DVec3>,
    /// Per patch, the estimated standard error of `radiosity` (half the two halves' difference).
    pub standard_error: Vec<DVec3>,
    /// Area-weighted RMS of the standard error's luminance over the area-weighted RMS of the
    /// reflected luminance `B - E`: the error bar of the whole, as the error metric measures.
    pub relative_error: f64,
    /// Gauss–Seidel sweeps of the full system, and its last relative change.
    pub sweeps: u32,
    pub residual: f64,
    pub rays: u64,
    pub seconds: f64,
}

/// One receiver's estimates, in two halves.
struct Row {
    /// Gathering rays that met the front of patch `j`: `(j, [first half, second half])`, by `j`.
    hits: Vec<(u32, [u32; 2])>,
    /// Per emitter (in [`EmitterCells`] order), the form factor to it estimated by each half.
    direct: Vec<[f64; 2]>,
    rays: u64,
}

/// Splits `n` into two halves whose sizes differ by at most one, the first no smaller.
fn halves(n: u32) -> [u32; 2] {
    [n.div_ceil(2), n / 2]
}

/// The direct light's points in each half: half of `n` rounded to a square, so each half is
/// fully stratified, and at least one.
fn direct_halves(n: u32) -> [u32; 2] {
    let side = ((n as f64 / 2.0).sqrt().round() as u32).max(1);
    [side * side; 2]
}

fn gather_row(scene: &Scene, bvh: &SceneBvh, emitters: &EmitterCells, method: &GatherMethod, i: usize) -> Row {
    let id = PatchId(i as u32);
    let mut counts: Vec<(u32, u8)> = Vec::new();
    let mut rays = 0u64;
    for (half, n) in halves(method.rays_per_patch).into_iter().enumerate() {
        let mut rng = Rng::for_stream(method.seed, &[i as u64, half as u64]);
        gather_hits(scene, bvh, id, n, &mut rng, |j| counts.push((j.0, half as u8)));
        rays += n as u64;
    }
    counts.sort_unstable();
    let mut hits: Vec<(u32, [u32; 2])> = Vec::new();
    for (j, half) in counts {
        match hits.last_mut() {
            Some((last, c)) if *last == j => c[half as usize] += 1,
            _ => {
                let mut c = [0, 0];
                c[half as usize] = 1;
                hits.push((j, c));
            }
        }
    }

    let mut direct = vec![[0.0f64; 2]; emitters.patches.len()];
    for (half, n) in direct_halves(method.direct_points).into_iter().enumerate() {
        let mut rng = Rng::for_stream(method.seed, &[i as u64, 2 + half as u64]);
        let mut factors = vec![0.0; emitters.patches.len()];
        rays += direct_factors(scene, bvh, emitters, id, n, &mut rng, &mut factors);
        for (d, f) in direct.iter_mut().zip(factors) {
            d[half] += f;
        }
    }
    Row { hits, direct, rays }
}

/// Solves the reflected radiosity `R = B - E` of the system whose rows take `weight(counts)`
/// of each hit and `direct(row)` of each emitter, by Gauss–Seidel sweeps until the largest
/// change is below 1e-13 of the largest value (or `max_sweeps`). Returns `R`, the sweeps and
/// the last relative change.
fn solve_system(
    scene: &Scene,
    rows: &[Row],
    emission: &[DVec3],
    emitters: &EmitterCells,
    weight: impl Fn(&[u32; 2]) -> f64,
    direct: impl Fn(&[f64; 2]) -> f64,
    max_sweeps: u32,
) -> (Vec<DVec3>, u32, f64) {
    let rho: Vec<DVec3> = scene.patches.iter().map(|p| p.reflectance.as_dvec3()).collect();
    let first: Vec<DVec3> = rows
        .iter()
        .zip(&rho)
        .map(|(row, r)| {
            let d: DVec3 = row.direct.iter().zip(&emitters.patches).map(|(f, e)| direct(f) * emission[e.index()]).sum();
            *r * d
        })
        .collect();
    let weights: Vec<Vec<(u32, f64)>> =
        rows.iter().map(|row| row.hits.iter().map(|(j, c)| (*j, weight(c))).collect()).collect();
    let mut reflected = first.clone();
    let (mut sweeps, mut change) = (0u32, f64::INFINITY);
    while sweeps < max_sweeps {
        let mut largest_change = 0.0f64;
        let mut largest = 0.0f64;
        for i in 0..rows.len() {
            let gathered: DVec3 = weights[i].iter().map(|&(j, w)| reflected[j as usize] * w).sum();
            let value = first[i] + rho[i] * gathered;
            largest_change = largest_change.max((value - reflected[i]).abs().max_element());
            largest = largest.max(value.max_element());
            reflected[i] = value;
        }
        sweeps += 1;
        change = if largest > 0.0 { largest_change / largest } else { 0.0 };
        if change < 1e-13 {
            break;
        }
    }
    (reflected, sweeps, change)
}

/// Estimates the discrete system's solution of `scene` by `method`.
pub fn solve(scene: &Scene, bvh: &SceneBvh, method: &GatherMethod) -> DiscreteSolution {
    solve_watched(scene, bvh, method, &|_| {})
}

/// As [`solve`], telling `gathered` the fraction of the patches gathered so far (most of the
/// time; the solve of the system that follows takes seconds), from any thread.
pub fn solve_watched(
    scene: &Scene,
    bvh: &SceneBvh,
    method: &GatherMethod,
    gathered: &(dyn Fn(f64) + Sync),
) -> DiscreteSolution {
    let start = Instant::now();
    let side = ((method.emitter_cells as f64).sqrt().round() as u32).max(1);
    let emitters = EmitterCells::of(scene, side);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let n = scene.patches.len().max(1) as f64;
    let rows: Vec<Row> = (0..scene.patches.len())
        .into_par_iter()
        .map(|i| {
            let row = gather_row(scene, bvh, &emitters, method, i);
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if k.is_multiple_of(64) {
                gathered(k as f64 / n);
            }
            row
        })
        .collect();
    gathered(1.0);
    let emission: Vec<DVec3> = scene.patches.iter().map(|p| p.emission.as_dvec3()).collect();
    let [n0, n1] = halves(method.rays_per_patch).map(f64::from);
    let [p0, p1] = direct_halves(method.direct_points).map(f64::from);
    // The whole estimate weighs each half by its share of the samples.
    let all = |c: &[u32; 2]| (c[0] + c[1]) as f64 / (n0 + n1);
    let all_direct = |d: &[f64; 2]| (d[0] * p0 + d[1] * p1) / (p0 + p1);
    let max_sweeps = 100_000;
    let (reflected, sweeps, residual) = solve_system(scene, &rows, &emission, &emitters, all, all_direct, max_sweeps);
    let half = |h: usize| {
        let n = [n0, n1][h].max(1.0);
        solve_system(scene, &rows, &emission, &emitters, move |c| c[h] as f64 / n, move |d| d[h], max_sweeps).0
    };
    let (first, second) = (half(0), half(1));
    let standard_error: Vec<DVec3> = first.iter().zip(&second).map(|(a, b)| (*a - *b).abs() * 0.5).collect();
    let (mut error2, mut value2, mut area) = (0.0, 0.0, 0.0);
    for ((p, se), r) in scene.patches.iter().zip(&standard_error).zip(&reflected) {
        let a = p.area as f64;
        error2 += a * luminance(*se).powi(2);
        value2 += a * luminance(*r).powi(2);
        area += a;
    }
    let relative_error = if value2 > 0.0 && area > 0.0 { (error2 / value2).sqrt() } else { 0.0 };
    DiscreteSolution {
        radiosity: reflected.iter().zip(&emission).map(|(r, e)| *r + *e).collect(),
        standard_error,
        relative_error,
        sweeps,
        residual,
        rays: rows.iter().map(|r| r.rays).sum(),
        seconds: start.elapsed().as_secs_f64(),
    }
}
