//! Where rays start and where they go: stratified points on a patch, cosine-weighted
//! directions, the cutting of a patch into delta areas and their near field ([`NEAR_FIELD`]),
//! an emitter's cells for the direct light ([`EmitterCells`]), and the exact form factor from a
//! point to a polygon ([`polygon_form_factor`]).

use std::sync::atomic::{AtomicBool, Ordering};

use glam::{DVec3, Vec3};

use crate::rng::Rng;
use crate::scene::{PatchId, Scene};

/// An orthonormal basis around a unit normal (Duff et al. 2017): no branch on the normal's
/// direction beyond its sign, no loss of precision near the poles.
#[inline]
pub fn tangent_frame(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// A cosine-distributed direction about `n` from a point of the unit square, through
/// Shirley and Chiu's concentric map (it keeps strata compact on the hemisphere).
#[inline]
pub fn cosine_direction(n: Vec3, u: f32, v: f32) -> Vec3 {
    let (a, b) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    let (r, phi) = if a == 0.0 && b == 0.0 {
        (0.0, 0.0)
    } else if a.abs() > b.abs() {
        (a, std::f32::consts::FRAC_PI_4 * (b / a))
    } else {
        (b, std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (a / b))
    };
    let (x, y) = (r * phi.cos(), r * phi.sin());
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    let (t, s) = tangent_frame(n);
    (t * x + s * y + n * z).normalize()
}

/// Points of the unit square spread evenly however many are taken: the additive recurrence
/// of the plastic number (Roberts' R2 sequence) shifted by a random offset (a Cranley-Patterson
/// rotation). Each point is uniform over the square, so an average over any number of them is
/// unbiased; and the first `k` cover it more evenly than `k` independent points, the more so
/// the more there are (at 1024 points their mean is within a third of independent points'
/// standard deviation), so a patch that draws one point a round has its whole area sampled
/// after a few rounds, shadows that cross it included.
#[derive(Clone, Copy, Debug)]
pub struct Spread {
    shift: (f64, f64),
}

impl Spread {
    /// The plastic number's inverse and its square: the recurrence's steps.
    const STEP: (f64, f64) = (0.754_877_666_246_692_7, 0.569_840_290_998_053_2);

    pub fn new(rng: &mut Rng) -> Spread {
        Spread { shift: (rng.next_f64(), rng.next_f64()) }
    }

    /// Point `k` of the sequence.
    pub fn point(&self, k: u64) -> (f32, f32) {
        let k = k as f64;
        // Below 1 in single precision too, so a point never lands on the square's far edge.
        let wrap = |x: f64| (x - x.floor()).min(1.0 - f32::EPSILON as f64) as f32;
        (wrap(self.shift.0 + k * Self::STEP.0), wrap(self.shift.1 + k * Self::STEP.1))
    }
}

/// Stratification of `n` samples of the unit square: the first `side^2` samples, `side =
/// floor(sqrt(n))`, fall one in each cell of a grid; the rest are uniform. A second, shuffled
/// stratification pairs sample `i`'s cell in one dimension pair (the position) with a random
/// cell in the other (the direction). The shuffle must be random: any fixed pairing of cells
/// covers only `n` of the `n^2` cell pairs and biases the estimate (a lattice pairing measured
/// 1% low on the perpendicular-squares form factor). Every sample is then uniform over the
/// square, and the estimate unbiased whatever `n` is.
#[derive(Clone, Debug)]
pub struct Strata {
    side: u32,
    shuffle: Vec<u32>,
}

impl Strata {
    pub fn new(n: u32, rng: &mut Rng) -> Strata {
        Strata::new_unless(n, rng, &AtomicBool::new(false)).expect("never stopped")
    }

    /// As [`Strata::new`], but `None` as soon as `stop` is raised: the shuffle of a shot of
    /// tens of millions of rays takes a second, and a pause should not wait for it.
    pub fn new_unless(n: u32, rng: &mut Rng, stop: &AtomicBool) -> Option<Strata> {
        let side = ((n as f64).sqrt().floor() as u32).max(1);
        let cells = side * side;
        let mut shuffle: Vec<u32> = (0..cells).collect();
        for i in (1..cells as usize).rev() {
            if i % (1 << 16) == 0 && stop.load(Ordering::Relaxed) {
                return None;
            }
            shuffle.swap(i, rng.below(i as u64 + 1) as usize);
        }
        Some(Strata { side, shuffle })
    }

    fn cells(&self) -> u64 {
        self.side as u64 * self.side as u64
    }

    /// Point `i` of the square in the first stratification.
    #[inline]
    pub fn first(&self, i: u32, rng: &mut Rng) -> (f32, f32) {
        self.cell(i as u64, rng)
    }

    /// Point `i` of the square in the second, shuffled stratification.
    #[inline]
    pub fn second(&self, i: u32, rng: &mut Rng) -> (f32, f32) {
        match self.shuffle.get(i as usize) {
            Some(&cell) => self.cell(cell as u64, rng),
            None => self.cell(i as u64, rng),
        }
    }

    #[inline]
    fn cell(&self, i: u64, rng: &mut Rng) -> (f32, f32) {
        if i >= self.cells() {
            return (rng.next_f32(), rng.next_f32());
        }
        let side = self.side as u64;
        let (cx, cy) = ((i % side) as f32, (i / side) as f32);
        let inv = 1.0 / self.side as f32;
        (((cx + rng.next_f32()) * inv).min(1.0 - f32::EPSILON), ((cy + rng.next_f32()) * inv).min(1.0 - f32::EPSILON))
    }
}

/// A point of a triangle from a point of the unit square, uniform in area.
#[inline]
fn triangle_point(t: &[Vec3; 3], u: f32, v: f32) -> Vec3 {
    let su = u.sqrt();
    t[0] * (1.0 - su) + t[1] * (su * (1.0 - v)) + t[2] * (su * v)
}

/// Maps the unit square onto a patch uniformly in area: a quad's two triangles take slices of
/// the square in proportion to their areas.
#[derive(Clone, Copy, Debug)]
pub struct PatchSampler {
    triangles: [[Vec3; 3]; 2],
    /// Fraction of the patch's area in the first triangle (1 for a triangle).
    split: f32,
}

impl PatchSampler {
    pub fn new(scene: &Scene, patch: PatchId) -> PatchSampler {
        let (triangles, n) = scene.patch_triangles(patch);
        let area = |t: &[Vec3; 3]| (t[1] - t[0]).cross(t[2] - t[0]).length() as f64;
        let split = if n == 2 {
            let (a, b) = (area(&triangles[0]), area(&triangles[1]));
            (a / (a + b)) as f32
        } else {
            1.0
        };
        PatchSampler { triangles, split }
    }

    #[inline]
    pub fn point(&self, u: f32, v: f32) -> Vec3 {
        if u < self.split {
            triangle_point(&self.triangles[0], u / self.split, v)
        } else {
            triangle_point(&self.triangles[1], ((u - self.split) / (1.0 - self.split)).min(1.0), v)
        }
    }
}

/// A piece of a shooting patch: its centre, area and outline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeltaArea {
    pub center: Vec3,
    pub area: f64,
    /// Corners, as the patch winds them; for a triangle the fourth repeats the third.
    pub corners: [Vec3; 4],
    pub corner_count: u8,
    /// Square of its diameter (the longest distance between two of its corners).
    pub diameter2: f64,
}

impl DeltaArea {
    pub fn outline(&self) -> &[Vec3] {
        &self.corners[..self.corner_count as usize]
    }

    /// Whether `x` is in the delta area's near field, closer than `sqrt(NEAR_FIELD)` of its
    /// diameters: there it is not a point to `x`.
    pub fn is_near(&self, x: Vec3) -> bool {
        (x.distance_squared(self.center) as f64) < NEAR_FIELD * self.diameter2
    }
}

/// Closer than `sqrt(NEAR_FIELD)` of its diameters, a delta area is not a point: across it the
/// cosines and the visibility change, and the disk approximation of its form factor (exact for
/// a coaxial disk, with the cosines taken at the centres) errs by `(diameter / r)^2`. There
/// directed shooting computes its exact factor from the outline, and the direct light of an
/// emitter sums its cells. The disk approximation alone reads 8% low on two perpendicular
/// squares sharing an edge, and 2% low for a point under a disk of twice its height in radius;
/// beyond seven diameters its error is below 0.1%.
pub const NEAR_FIELD: f64 = 50.0;

/// Cuts a patch into `side^2` delta areas: a quad bilinearly into a grid, a triangle into
/// similar triangles. Their areas sum to the patch's.
pub fn delta_areas(scene: &Scene, patch: PatchId, side: u32) -> Vec<DeltaArea> {
    let corners: Vec<Vec3> = scene.corner_positions(patch).collect();
    let n = side.max(1);
    let mut out = Vec::with_capacity((n * n) as usize);
    let mut push = |points: &[Vec3]| {
        let (area, _) = crate::scene::mesh::polygon_area_normal(points);
        let center = points.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / points.len() as f64;
        // A triangle's centre is its centroid; a cell of a planar quad is near enough a
        // parallelogram that the mean of its corners is its centroid too.
        let mut corners = [points[points.len() - 1]; 4];
        corners[..points.len()].copy_from_slice(points);
        let diameter2 = points
            .iter()
            .flat_map(|a| points.iter().map(move |b| a.as_dvec3().distance_squared(b.as_dvec3())))
            .fold(0.0, f64::max);
        out.push(DeltaArea { center: center.as_vec3(), area, corners, corner_count: points.len() as u8, diameter2 });
    };
    if corners.len() == 4 {
        let point = |i: u32, j: u32| {
            let (s, t) = (i as f32 / n as f32, j as f32 / n as f32);
            corners[0].lerp(corners[1], s).lerp(corners[3].lerp(corners[2], s), t)
        };
        for j in 0..n {
            for i in 0..n {
                push(&[point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)]);
            }
        }
    } else {
        let (a, b, c) = (corners[0], corners[1], corners[2]);
        let point = |i: u32, j: u32| a + (b - a) * (i as f32 / n as f32) + (c - a) * (j as f32 / n as f32);
        for j in 0..n {
            for i in 0..n - j {
                push(&[point(i, j), point(i + 1, j), point(i, j + 1)]);
                if i + j + 1 < n {
                    push(&[point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)]);
                }
            }
        }
    }
    out
}

/// The scene's emitters cut into cells for the direct light at a point: all of an emitter's
/// cells in its near field ([`DeltaArea::is_near`]), the whole emitter, with its exact form
/// factor, further out.
pub struct EmitterCells {
    /// The emitting patches, in scene order; `e` below indexes them.
    pub patches: Vec<PatchId>,
    cells: Vec<Vec<DeltaArea>>,
    whole: Vec<DeltaArea>,
}

impl EmitterCells {
    /// Every emitter of `scene`, cut `side x side` near.
    pub fn of(scene: &Scene, side: u32) -> EmitterCells {
        let patches: Vec<PatchId> = scene.emitters().collect();
        EmitterCells {
            cells: patches.iter().map(|&p| delta_areas(scene, p, side)).collect(),
            whole: patches.iter().map(|&p| delta_areas(scene, p, 1)[0]).collect(),
            patches,
        }
    }

    /// Emitter `e` as one cell.
    pub fn whole(&self, e: usize) -> &DeltaArea {
        &self.whole[e]
    }

    /// The cells of emitter `e` that the direct light at `x` is summed over.
    pub fn seen_from(&self, e: usize, x: Vec3) -> &[DeltaArea] {
        let whole = &self.whole[e];
        if whole.is_near(x) { &self.cells[e] } else { std::slice::from_ref(whole) }
    }
}

/// Whether a receiver with unit normal `receiver` and a source with unit normal `source` face
/// the same way within 0.57 degrees (`1 - cos < 5e-5`): then they exchange nothing. Two such
/// planes see each other only inside the thin wedge between them, so the true exchange is at
/// most of the order of the angle; but a point shared with a coplanar neighbour lies in the
/// source's plane, both cosines there are rounding noise, and where their signs came out
/// positive the near-field factor of a polygon around the point read up to a whole
/// hemisphere: a tilted planar wall gave 8% of every directed shot back to itself, and the
/// Cornell box's red wall read 12% too red. The test is on the normals, not on the source's
/// elevation: a wall meeting the shooter at an edge samples points just above the shooter's
/// plane, at elevations near zero, and there the near field is half the hemisphere and real.
#[inline]
pub fn facing_alike(receiver: Vec3, source: Vec3) -> bool {
    receiver.dot(source) >= 1.0 - 5e-5
}

/// The exact form factor from a point `x` with unit normal `n` to a planar polygon, by
/// Lambert's contour integral, `(1/2pi) sum_i theta_i n . unit(u_i x u_i+1)` with `u_i = p_i - x`;
/// the polygon is first clipped to the half-space in front of `x`. Unoccluded.
pub fn polygon_form_factor(x: Vec3, n: Vec3, polygon: &[Vec3]) -> f64 {
    debug_assert!(polygon.len() <= 4);
    let x = x.as_dvec3();
    let n = n.as_dvec3();
    // Sutherland-Hodgman against the plane through x with normal n; a plane cuts a triangle or
    // quad into at most five corners, so no allocation is needed.
    let mut clipped = [DVec3::ZERO; 6];
    let mut count = 0;
    for i in 0..polygon.len() {
        let a = polygon[i].as_dvec3() - x;
        let b = polygon[(i + 1) % polygon.len()].as_dvec3() - x;
        let (da, db) = (n.dot(a), n.dot(b));
        if da >= 0.0 {
            clipped[count] = a;
            count += 1;
        }
        if (da >= 0.0) != (db >= 0.0) {
            clipped[count] = a + (b - a) * (da / (da - db));
            count += 1;
        }
    }
    if count < 3 {
        return 0.0;
    }
    let mut sum = 0.0;
    for i in 0..count {
        let (a, b) = (clipped[i], clipped[(i + 1) % count]);
        let c = a.cross(b);
        let length = c.length();
        if length > 0.0 {
            sum += length.atan2(a.dot(b)) * n.dot(c) / length;
        }
    }
    (sum / std::f64::consts::TAU).abs()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spread's first `n` points, whatever its shift, average `u` and `v` to within `3 / n`
    /// of one half, where `n` independent points are off by `0.29 / sqrt(n)` at one standard
    /// deviation: at 1024 points 0.0029 against 0.009. And they fill a 4 x 4 grid of the square
    /// evenly: at 1024 points each cell within 8 of its 64, where independent points' counts
    /// spread by 7.7 at one standard deviation.
    #[test]
    fn a_spread_covers_the_square_evenly_at_every_count() {
        for seed in 0..64 {
            let spread = Spread::new(&mut Rng::for_stream(seed, &[]));
            let points: Vec<(f32, f32)> = (0..1024).map(|k| spread.point(k)).collect();
            assert!(points.iter().all(|&(u, v)| (0.0..1.0).contains(&u) && (0.0..1.0).contains(&v)));
            for n in [64, 256, 1024] {
                let first = &points[..n];
                for mean in [first.iter().map(|p| p.0 as f64).sum::<f64>(), first.iter().map(|p| p.1 as f64).sum()] {
                    assert!((mean / n as f64 - 0.5).abs() < 3.0 / n as f64, "seed {seed}, {n} points: sum {mean}");
                }
            }
            let mut cells = [0i64; 16];
            for &(u, v) in &points {
                cells[(u * 4.0) as usize * 4 + (v * 4.0) as usize] += 1;
            }
            assert!(cells.iter().all(|&c| (c - 64).abs() <= 8), "seed {seed}: {cells:?}");
        }
    }

    #[test]
    fn polygon_form_factor_matches_closed_forms() {
        // A unit square one unit above a point under its corner: Howell's C-11,
        // F = (1/2pi) (2 * (1/sqrt 2) * atan(1/sqrt 2)) = 0.13853 (a = b = c = 1).
        let square =
            [Vec3::new(0.0, 1.0, 0.0), Vec3::new(1.0, 1.0, 0.0), Vec3::new(1.0, 1.0, 1.0), Vec3::new(0.0, 1.0, 1.0)];
        let f = polygon_form_factor(Vec3::ZERO, Vec3::Y, &square);
        let exact = 2.0 * (0.5f64.sqrt() * (0.5f64.sqrt()).atan()) / std::f64::consts::TAU;
        assert!((f - exact).abs() < 1e-12, "{f} vs {exact}");
        // A unit square one unit above a corner-adjacent point, half below the horizon.
        let tilted = [
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(-1.0, 1.0, 1.0),
        ];
        let full = polygon_form_factor(Vec3::ZERO, Vec3::Z, &tilted);
        let half = polygon_form_factor(Vec3::ZERO, Vec3::Y, &tilted);
        assert!(full > 0.0 && half > 0.0 && half < full);
    }

    #[test]
    fn cosine_directions_have_the_right_mean_cosine() {
        // E[cos] under a cosine distribution is 2/3.
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let mut rng = Rng::new(5);
        let strata = Strata::new(40_000, &mut rng);
        let mean: f64 = (0..40_000)
            .map(|i| {
                let (u, v) = strata.first(i, &mut rng);
                let d = cosine_direction(n, u, v);
                assert!((d.length() - 1.0).abs() < 1e-5 && d.dot(n) >= -1e-6);
                d.dot(n) as f64
            })
            .sum::<f64>()
            / 40_000.0;
        assert!((mean - 2.0 / 3.0).abs() < 1e-3, "mean cosine {mean}");
    }

    #[test]
    fn tangent_frames_are_orthonormal() {
        for n in [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::Z, Vec3::new(1.0, 2.0, -3.0).normalize()] {
            let (t, s) = tangent_frame(n);
            assert!(t.dot(n).abs() < 1e-6 && s.dot(n).abs() < 1e-6 && t.dot(s).abs() < 1e-6);
            assert!((t.length() - 1.0).abs() < 1e-6 && (s.length() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn strata_fill_each_cell_once() {
        let mut rng = Rng::new(1);
        let strata = Strata::new(100, &mut rng);
        for second in [false, true] {
            let mut seen = vec![0; 100];
            for i in 0..100 {
                let (u, v) = if second { strata.second(i, &mut rng) } else { strata.first(i, &mut rng) };
                seen[(v * 10.0) as usize * 10 + (u * 10.0) as usize] += 1;
            }
            assert!(seen.iter().all(|&c| c == 1));
        }
    }
}
