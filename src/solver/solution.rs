//! A solve's result on a scene's own patches and vertices: what records, pictures and metrics
//! read. Usually taken straight from a [`Solver`]; the bounding-box baseline maps its proxy
//! scene's result back to the real members first ([`super::boxes`]).

use glam::DVec3;

use crate::scene::Scene;

use super::Solver;

/// Radiosities of one scene, per patch and per vertex, with the ambient term of the solve.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    pub patch_radiosity: Vec<DVec3>,
    pub patch_unshot: Vec<DVec3>,
    pub vertex_radiosity: Vec<DVec3>,
    /// See [`Solver::ambient`].
    pub ambient: DVec3,
}

impl Solution {
    /// The solver's current solution of its own scene.
    pub fn of(solver: &Solver) -> Solution {
        Solution {
            patch_radiosity: solver.patch_radiosity().to_vec(),
            patch_unshot: solver.patch_unshot().to_vec(),
            vertex_radiosity: solver.vertex_radiosity(),
            ambient: solver.ambient(),
        }
    }

    /// Patch radiosity with the ambient term: each patch adds its reflectance times it. The
    /// best estimate of the converged radiosity while some power is still unshot.
    pub fn patch_radiosity_with_ambient(&self, scene: &Scene) -> Vec<DVec3> {
        plus_ambient(scene, &self.patch_radiosity, self.ambient)
    }

    /// Vertex radiosity as shown: with `ambient`, each vertex adds its reflectance times the
    /// ambient term. The solution itself never includes it.
    pub fn display_vertex_radiosity(&self, scene: &Scene, ambient: bool) -> Vec<DVec3> {
        let mut values = self.vertex_radiosity.clone();
        if ambient {
            // Welding keeps one material per vertex, so any of its patches gives its reflectance.
            for patch in &scene.patches {
                for v in patch.vertices() {
                    values[v.index()] = self.vertex_radiosity[v.index()] + patch.reflectance.as_dvec3() * self.ambient;
                }
            }
        }
        values
    }
}

/// Cohen's ambient term of `scene` with `unshot` power (W per channel) still to shoot: that
/// power spread over the scene and interreflected, `R * unshot / sum(A)`, `R = 1 / (1 - mean
/// rho)`. See [`Solver::ambient`].
pub fn ambient(scene: &Scene, unshot: DVec3) -> DVec3 {
    let area = scene.total_area();
    if area == 0.0 {
        return DVec3::ZERO;
    }
    (DVec3::ONE - scene.mean_reflectance()).recip() * unshot / area
}

/// The best estimate of the converged patch radiosities while `unshot` power is left: each
/// patch's radiosity plus its reflectance times the ambient term. What errors are measured on.
pub fn estimate(scene: &Scene, patch_radiosity: &[DVec3], unshot: DVec3) -> Vec<DVec3> {
    plus_ambient(scene, patch_radiosity, ambient(scene, unshot))
}

/// The [`estimate`] of what `solver` holds, on `scene`'s own patches: mapped back through
/// `boxes` when the solver solves their proxy (the bounding-box baseline).
pub fn estimate_of(solver: &Solver, scene: &Scene, boxes: Option<&super::boxes::BoundingBoxes>) -> Vec<DVec3> {
    match boxes {
        Some(boxes) => boxes.solution(scene, &Solution::of(solver)).patch_radiosity_with_ambient(scene),
        None => estimate(scene, solver.patch_radiosity(), solver.power().unshot),
    }
}

fn plus_ambient(scene: &Scene, patch_radiosity: &[DVec3], ambient: DVec3) -> Vec<DVec3> {
    patch_radiosity.iter().zip(&scene.patches).map(|(b, p)| *b + p.reflectance.as_dvec3() * ambient).collect()
}

/// Each vertex's value as the area-weighted mean of its patches' values: how a solution of
/// piecewise-constant patches is shown smoothly.
pub fn vertex_means(scene: &Scene, patch_values: &[DVec3]) -> Vec<DVec3> {
    let areas: Vec<f32> = scene.patches.iter().map(|p| p.area).collect();
    weighted_vertex_means(scene, patch_values, &areas)
}

/// Each vertex's value as the mean of its patches' values weighted by `weights` (a vertex all
/// of whose patches weigh nothing is black).
pub fn weighted_vertex_means(scene: &Scene, patch_values: &[DVec3], weights: &[f32]) -> Vec<DVec3> {
    let mut sums = vec![(DVec3::ZERO, 0.0f64); scene.vertices.len()];
    for ((patch, value), &weight) in scene.patches.iter().zip(patch_values).zip(weights) {
        for v in patch.vertices() {
            let sum = &mut sums[v.index()];
            sum.0 += *value * weight as f64;
            sum.1 += weight as f64;
        }
    }
    sums.into_iter().map(|(sum, weight)| if weight > 0.0 { sum / weight } else { DVec3::ZERO }).collect()
}

/// Luminance of linear RGB (Rec. 709 weights).
pub fn luminance(rgb: DVec3) -> f64 {
    rgb.dot(DVec3::new(0.2126, 0.7152, 0.0722))
}
