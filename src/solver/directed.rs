//! Directed shooting (Wallace et al. 89): the shooter is cut into delta areas `a_k` with
//! centres `y_k`; every vertex `x` facing it receives irradiance
//! `dB_s * sum_k V(y_k, x) a_k cos(t_k) cos(t_x) / (pi r_k^2 + a_k)`, one shadow ray per delta
//! area (the `+ a_k` keeps the disk approximation finite as `r -> 0`); in the near field
//! ([`crate::sampling::NEAR_FIELD`]) the delta area's exact form factor replaces the
//! approximation. Vertices carry the radiosity
//! that is displayed; a patch's received power, which it will shoot, is estimated from its
//! corners and its centre together.
//!
//! A group acting as one (see [`super::grouping`]) takes `q` rays per delta area to random
//! points on its members facing it, ignoring its own members; the fraction that arrives, `V_g`,
//! stands in for every member vertex's shadow ray, times its unoccluded form factor. Under the
//! `visible` weighting the member's light is also scaled by the fraction of it the other
//! members leave visible along the direction to the source (the group's depth raster), so
//! shadows the members cast on each other are kept; under `sum` and `paper` they are lost, as
//! in the paper. Where only some of the `q` rays arrive, a shadow edge crosses the group, and
//! a shared fraction would smear it over every member: there, in a shot strong enough that it
//! matters (`grouping::shooting`'s `TRACE_PARTIAL_SHARE`), each member vertex takes its own shadow ray, as ungrouped
//! (with `q = 1`, the paper's, a group is always seen whole or not).
//!
//! A group shoots from `n` source points on its bounding sphere, in directions `n_i` spread
//! over the sphere. Member `p` gives point `i` the part `max(0, n_i . n_p) / sum_j max(0,
//! n_j . n_p)` of its power, times the fraction of it visible along `n_i` in a depth raster of
//! the group (its self-occlusion); each point then shoots like a delta area the size of the
//! group's silhouette along `n_i`, facing the way the members it stands for face (their
//! normals weighted by what they give it: a flat group's points all face as it does). The
//! points stand in for the members only at a distance: receivers within the group's near field
//! (`dissolve_radii` of its radius from its centre, the other members among them) are lit by a
//! second pass in which every member shoots from one delta area (alone it would shoot from
//! `delta_areas`; a group holding an emitter never shoots as one), so light
//! bounces inside the group and reaches what stands beside it. On desk the keyboard's front,
//! lit by the desk beside it, read 0.26 of the reference from the desk's groups' points.
//! Which groups shoot as one at all is `grouping::shooting`'s rule.
//!
//! In a scene closed to light (`closed`) the solver makes every shot deliver what it sends.
//!
//! Parallel over receivers; the group rays' points come from streams keyed by (seed,
//! iteration, group, source), so the result is the same on any number of threads.

use std::sync::atomic::{AtomicBool, Ordering};

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::grouping::VisibilityRaster;
use super::grouping::plan::ReceivePlan;
use super::{Received, Topology};
use crate::rng::Rng;
use crate::sampling::{DeltaArea, PatchSampler, cosine_direction, delta_areas, facing_alike, polygon_form_factor};
use crate::scene::{PatchId, Scene, VertexId};
use crate::trace::SceneBvh;

/// What the shot needs to know of groups: the plan, `q`, and the stream for its random points.
#[derive(Clone, Copy)]
pub(super) struct GroupReceiving<'a> {
    pub plan: &'a ReceivePlan,
    pub rays: u32,
    pub seed: u64,
    pub iteration: u32,
    /// Raised from another thread to abandon the shot: receivers left are skipped, and the
    /// caller discards what came back.
    pub interrupt: &'a AtomicBool,
    /// Whether the members of a group seen in part take their own shadow rays (a strong shot)
    /// or share its visibility (a weak one).
    pub trace_partial: bool,
}

/// A piece of the source: a delta area of a shooting patch, or a source point of a group.
struct Emitter {
    center: Vec3,
    normal: Vec3,
    area: f64,
    /// The delta area's outline, for its exact near-field factor; a group's source point has
    /// none and always uses the disk formula.
    outline: Option<DeltaArea>,
    /// Radiosity it shoots (W/m² per channel).
    radiosity: DVec3,
}

/// Irradiance at every receiving point, and the rays it took.
struct Irradiance {
    vertices: Vec<DVec3>,
    centres: Vec<DVec3>,
    rays: u64,
}

/// Who is shooting, for the shadow rays (which skip them) and the receivers (which they are not).
struct Shooters<'a> {
    /// The shooting patches, in id order.
    patches: &'a [PatchId],
}

impl Shooters<'_> {
    fn contains(&self, p: PatchId) -> bool {
        self.patches.binary_search(&p).is_ok()
    }
}

/// Per active group and emitter, the fraction of `q` rays from the emitter's centre to random
/// points on members facing it that arrive, ignoring the group's own members and the shooters:
/// the group's visibility `V_g`. Also the rays it took.
fn group_visibility(
    scene: &Scene,
    bvh: &SceneBvh,
    shooting: &Shooters,
    emitters: &[Emitter],
    groups: &GroupReceiving,
) -> (Vec<Vec<f64>>, u64) {
    let results: Vec<(Vec<f64>, u64)> = groups
        .plan
        .active
        .par_iter()
        .enumerate()
        .map(|(slot, group)| {
            let mut rays = 0u64;
            let visibility = emitters
                .iter()
                .enumerate()
                .map(|(k, emitter)| {
                    let facing: Vec<(PatchId, f64)> = group
                        .all
                        .iter()
                        .map(|&p| (p, scene.patch(p)))
                        .filter(|(_, patch)| patch.normal.dot(emitter.center - patch.centroid) > 0.0)
                        .map(|(p, patch)| (p, patch.area as f64))
                        .collect();
                    let total: f64 = facing.iter().map(|&(_, a)| a).sum();
                    if facing.is_empty() || total <= 0.0 {
                        return 0.0;
                    }
                    let mut rng = Rng::for_stream(groups.seed, &[groups.iteration as u64, slot as u64, k as u64]);
                    let mut arrived = 0u32;
                    for _ in 0..groups.rays {
                        // A member by area, then a uniform point on it.
                        let mut pick = rng.next_f64() * total;
                        let member = facing.iter().find(|&&(_, a)| {
                            pick -= a;
                            pick < 0.0
                        });
                        let member = member.unwrap_or(&facing[facing.len() - 1]).0;
                        let point = PatchSampler::new(scene, member).point(rng.next_f32(), rng.next_f32());
                        rays += 1;
                        let skip = |p: PatchId| shooting.contains(p) || group.all.binary_search(&p).is_ok();
                        if !bvh.occluded_leaving_any(emitter.center, point, skip) {
                            arrived += 1;
                        }
                    }
                    arrived as f64 / groups.rays as f64
                })
                .collect();
            (visibility, rays)
        })
        .collect();
    let rays = results.iter().map(|(_, r)| r).sum();
    (results.into_iter().map(|(v, _)| v).collect(), rays)
}

/// Which vertices and patch centres a pass lights; the others get nothing from it.
#[derive(Clone, Copy)]
enum Lit<'a> {
    /// Every one in the scene (a patch's shot).
    All,
    /// A group's outward shot: every one at least `sqrt(r2)` from `center`, the group's near
    /// field, but not the shooters' own (a vertex of theirs only where a patch of another's is
    /// around it). Its points stand in for the members only at a distance.
    Beyond { center: Vec3, r2: f32 },
    /// The listed ones, but not member `except`'s own centre, nor a vertex only `except` has
    /// (a member shooting to the group's near field, the other members included): a pass that
    /// costs what the near field does, not what the scene does.
    Listed { vertices: &'a [VertexId], patches: &'a [PatchId], except: PatchId },
}

impl Lit<'_> {
    fn lights_vertex(&self, topology: &Topology, shooting: &Shooters, v: VertexId) -> bool {
        let around = topology.patches_of(v);
        match *self {
            Lit::All => true,
            Lit::Beyond { center, r2 } => {
                topology.receive_points[v.index()].distance_squared(center) >= r2
                    && !around.iter().all(|&p| shooting.contains(p))
            }
            Lit::Listed { except, .. } => !around.iter().all(|&p| p == except),
        }
    }

    fn lights_centre(&self, scene: &Scene, shooting: &Shooters, p: PatchId) -> bool {
        match *self {
            Lit::All => true,
            Lit::Beyond { center, r2 } => {
                scene.patch(p).centroid.distance_squared(center) >= r2 && !shooting.contains(p)
            }
            Lit::Listed { except, .. } => p != except,
        }
    }
}

impl Irradiance {
    fn none(scene: &Scene) -> Irradiance {
        Irradiance {
            vertices: vec![DVec3::ZERO; scene.vertices.len()],
            centres: vec![DVec3::ZERO; scene.patches.len()],
            rays: 0,
        }
    }
}

/// What every pass of a directed shot shares: the scene, its tracer and topology, and how
/// groups receive.
pub(super) struct Light<'a> {
    pub scene: &'a Scene,
    pub bvh: &'a SceneBvh,
    pub topology: &'a Topology,
    pub groups: GroupReceiving<'a>,
}

impl Light<'_> {
    /// Adds to `into` the irradiance the emitters of `shooting` give the receivers `lit`, with one
    /// shadow ray per emitter, or the group's visibility for points inside an active group.
    fn irradiance(&self, emitters: &[Emitter], shooting: &Shooters, lit: Lit, into: &mut Irradiance) {
        let Light { scene, bvh, topology, ref groups } = *self;
        let (visibility, group_rays) = group_visibility(scene, bvh, shooting, emitters, groups);
        // A vertex receives through a group when every patch around it is in that active group;
        // it takes its patches' area-weighted visible fraction within the group.
        let vertex_slot = |v: usize| -> Option<(u32, f64)> {
            let around = topology.patches_of(VertexId(v as u32));
            let first = groups.plan.slot(*around.first()?)?;
            if !around.iter().all(|&p| groups.plan.slot(p) == Some(first)) {
                return None;
            }
            let (sum, area) = around.iter().fold((0.0, 0.0), |(s, a), &p| {
                let area = scene.patch(p).area as f64;
                (s + groups.plan.visible_fraction(p) * area, a + area)
            });
            Some((first, if area > 0.0 { sum / area } else { 1.0 }))
        };
        let at = |point: Vec3, normal: Vec3, slot: Option<(u32, f64)>| -> (DVec3, u32) {
            let mut irradiance = DVec3::ZERO;
            let mut rays = 0u32;
            for (k, emitter) in emitters.iter().enumerate() {
                let to_source = emitter.center - point;
                let r2 = to_source.length_squared();
                if r2 == 0.0 {
                    continue;
                }
                let r = r2.sqrt();
                let cos_receiver = normal.dot(to_source) / r;
                let cos_source = -emitter.normal.dot(to_source) / r;
                if cos_receiver <= 0.0 || cos_source <= 0.0 || facing_alike(normal, emitter.normal) {
                    continue;
                }
                let unoccluded = || match &emitter.outline {
                    Some(delta) if delta.is_near(point) => polygon_form_factor(point, normal, delta.outline()),
                    _ => {
                        emitter.area * (cos_source * cos_receiver) as f64
                            / (std::f64::consts::PI * r2 as f64 + emitter.area)
                    }
                };
                // A group acts as one towards an emitter it sees whole or not at all; seen in
                // part (some of its rays arrived, some did not), a shadow edge crosses it, and
                // its members take their own shadow rays, as they would ungrouped.
                let seen = slot.map(|(slot, visible)| (visibility[slot as usize][k], visible));
                match seen {
                    Some((seen, visible)) if seen == 0.0 || seen == 1.0 || !groups.trace_partial => {
                        irradiance += emitter.radiosity * (seen * visible * unoccluded())
                    }
                    _ => {
                        rays += 1;
                        if !bvh.occluded_leaving_any(emitter.center, point, |p| shooting.contains(p)) {
                            irradiance += emitter.radiosity * unoccluded();
                        }
                    }
                }
            }
            (irradiance, rays)
        };
        let vertex = |v: usize| -> (DVec3, u32) {
            if groups.interrupt.load(Ordering::Relaxed) || !lit.lights_vertex(topology, shooting, VertexId(v as u32)) {
                return (DVec3::ZERO, 0);
            }
            at(topology.receive_points[v], scene.vertices[v].normal, vertex_slot(v))
        };
        let centre = |i: usize| -> (DVec3, u32) {
            let id = PatchId(i as u32);
            if groups.interrupt.load(Ordering::Relaxed) || !lit.lights_centre(scene, shooting, id) {
                return (DVec3::ZERO, 0);
            }
            let p = scene.patch(id);
            at(p.centroid, p.normal, groups.plan.slot(id).map(|slot| (slot, groups.plan.visible_fraction(id))))
        };
        // Evaluates `count` receivers, the `k`-th at index `id(k)`, in parallel, then adds them
        // into `into` in order.
        let evaluate = |count: usize,
                        id: &(dyn Fn(usize) -> usize + Sync),
                        value: &(dyn Fn(usize) -> (DVec3, u32) + Sync),
                        into: &mut [DVec3]| {
            let values: Vec<(DVec3, u32)> =
                (0..count).into_par_iter().with_min_len(256).map(|k| value(id(k))).collect();
            let mut rays = 0u64;
            for (k, (e, r)) in values.into_iter().enumerate() {
                into[id(k)] += e;
                rays += r as u64;
            }
            rays
        };
        let (vertex_rays, centre_rays) = match lit {
            Lit::All | Lit::Beyond { .. } => (
                evaluate(scene.vertices.len(), &|k| k, &vertex, &mut into.vertices),
                evaluate(scene.patches.len(), &|k| k, &centre, &mut into.centres),
            ),
            Lit::Listed { vertices, patches, .. } => (
                evaluate(vertices.len(), &|k| vertices[k].index(), &vertex, &mut into.vertices),
                evaluate(patches.len(), &|k| patches[k].index(), &centre, &mut into.centres),
            ),
        };
        into.rays += vertex_rays + centre_rays;
        into.rays += group_rays;
    }
}

/// What the receivers got, with a patch's received power estimated from its corners and its
/// centre with the weights that cancel both rules' leading error terms: (2 * centre + mean of
/// corners) / 3, as Simpson's rule is (2 * midpoint + trapezoid) / 3.
fn received(scene: &Scene, irradiance: Irradiance, shot: DVec3) -> Received {
    let vertices: Vec<(VertexId, DVec3)> = irradiance
        .vertices
        .iter()
        .enumerate()
        .filter(|(_, e)| **e != DVec3::ZERO)
        .map(|(v, &e)| (VertexId(v as u32), e))
        .collect();
    let mut delivered = DVec3::ZERO;
    let mut patches: Vec<(PatchId, DVec3, DVec3)> = Vec::new();
    for (i, patch) in scene.patches.iter().enumerate() {
        let corners = patch.vertices();
        let corner_mean = corners.iter().map(|v| irradiance.vertices[v.index()]).sum::<DVec3>() / corners.len() as f64;
        let mean = (2.0 * irradiance.centres[i] + corner_mean) / 3.0;
        if mean != DVec3::ZERO {
            let incident = mean * patch.area as f64;
            delivered += incident;
            patches.push((PatchId(i as u32), incident, incident));
        }
    }
    Received {
        patches,
        vertices,
        back: DVec3::ZERO,
        escaped: shot - delivered,
        rays: irradiance.rays,
        ..Received::default()
    }
}

/// Rays from every patch in the probe of [`closed`].
const CLOSED_PROBE_RAYS: u32 = 16;

/// The share of the light a scene's surfaces send (their probe rays, weighted by area) that
/// may leave it or meet a back face in a scene still called closed: rays that slip through
/// where a key stands on its base, or start in a pocket no light reaches.
const CLOSED_LEAK: f64 = 1e-4;

/// The probe's own stream, apart from the solve's seed: closedness is the scene's.
const CLOSED_PROBE_SEED: u64 = 0x636c_6f73_6564;

/// Whether `scene` is closed to light: of [`CLOSED_PROBE_RAYS`] cosine-distributed rays from
/// random points of every patch (seeded: the same answer every time), weighted by the
/// patches' areas, at most [`CLOSED_LEAK`] leave the scene or meet the back of a face. Then
/// what a shot sends cannot leave, and what the receivers' quadrature fails to deliver is its
/// error alone.
pub(super) fn closed(scene: &Scene, bvh: &SceneBvh) -> bool {
    let leaks: Vec<f64> = (0..scene.patches.len())
        .into_par_iter()
        .map(|i| {
            let patch = PatchId(i as u32);
            let normal = scene.patch(patch).normal;
            let sampler = PatchSampler::new(scene, patch);
            let mut rng = Rng::for_stream(CLOSED_PROBE_SEED, &[i as u64]);
            let leaked = (0..CLOSED_PROBE_RAYS)
                .filter(|_| {
                    let origin = sampler.point(rng.next_f32(), rng.next_f32());
                    let direction = cosine_direction(normal, rng.next_f32(), rng.next_f32());
                    !bvh.closest_hit_leaving(patch, origin, direction)
                        .is_some_and(|hit| scene.patch(hit.patch).normal.dot(direction) < 0.0)
                })
                .count();
            scene.patch(patch).area as f64 * leaked as f64 / CLOSED_PROBE_RAYS as f64
        })
        .collect();
    let total = scene.total_area();
    total > 0.0 && leaks.iter().sum::<f64>() <= CLOSED_LEAK * total
}

fn patch_emitters(scene: &Scene, patch: PatchId, unshot: DVec3, side: u32) -> Vec<Emitter> {
    let normal = scene.patch(patch).normal;
    delta_areas(scene, patch, side)
        .into_iter()
        .map(|d| Emitter { center: d.center, normal, area: d.area, outline: Some(d), radiosity: unshot })
        .collect()
}

impl Light<'_> {
    /// Patch `shooter` shoots its `unshot` radiosity from `side` x `side` delta areas.
    pub(super) fn patch(&self, shooter: PatchId, unshot: DVec3, side: u32) -> Received {
        let scene = self.scene;
        let emitters = patch_emitters(scene, shooter, unshot, side);
        let patches = [shooter];
        let mut light = Irradiance::none(scene);
        self.irradiance(&emitters, &Shooters { patches: &patches }, Lit::All, &mut light);
        received(scene, light, unshot * scene.patch(shooter).area as f64)
    }
}

/// `n` directions spread evenly over the sphere (a Fibonacci lattice).
fn sphere_directions(n: u32) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f32;
            Vec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

impl Light<'_> {
    /// A group centred at `center` shoots its `members`' unshot radiosities: from `sources`
    /// points on its boundary to receivers farther than `near` from its centre, and from each
    /// member to those nearer, the other members among them. Point `i` stands where the group
    /// ends in its direction `n_i` (the farthest member corner along `n_i`), one ray offset
    /// beyond.
    pub(super) fn group(&self, members: &[(PatchId, DVec3)], center: Vec3, near: f32, sources: u32) -> Received {
        let (scene, bvh) = (self.scene, self.bvh);
        let mut patches: Vec<PatchId> = members.iter().map(|&(p, _)| p).collect();
        patches.sort_unstable();
        let shooting = Shooters { patches: &patches };
        let directions = sphere_directions(sources.max(1));
        let power = |&(p, unshot): &(PatchId, DVec3)| unshot * scene.patch(p).area as f64;

        // Each source point's power, and the group's silhouette along its direction.
        let mut point_power = vec![DVec3::ZERO; directions.len()];
        let mut point_normal = vec![DVec3::ZERO; directions.len()];
        let mut silhouette = vec![0.0f64; directions.len()];
        let mut by_id: Vec<&(PatchId, DVec3)> = members.iter().collect();
        by_id.sort_unstable_by_key(|(p, _)| *p);
        for (i, &n) in directions.iter().enumerate() {
            let facing: Vec<(PatchId, f64)> = scene_facing(scene, &patches, n);
            if facing.is_empty() {
                continue;
            }
            let ids: Vec<PatchId> = facing.iter().map(|&(p, _)| p).collect();
            let raster = VisibilityRaster::new(scene, &ids, &[], n, super::grouping::RASTER_SIZE);
            silhouette[i] = raster.silhouette_area();
            for (&(p, projected), visible) in facing.iter().zip(&raster.visible_area) {
                let at = by_id.binary_search_by_key(&p, |(m, _)| *m).expect("facing members are members");
                let member = by_id[at];
                let normal = scene.patch(p).normal;
                let spread: f32 = directions.iter().map(|d| d.dot(normal).max(0.0)).sum();
                if spread <= 0.0 || projected <= 0.0 {
                    continue;
                }
                let share = n.dot(normal).max(0.0) as f64 / spread as f64;
                let unoccluded = (visible / projected).min(1.0);
                let given = power(member) * share * unoccluded;
                point_power[i] += given;
                point_normal[i] += normal.as_dvec3() * given.element_sum();
            }
        }
        let outward: Vec<Emitter> = directions
            .iter()
            .zip(point_power.iter().zip(&silhouette))
            .zip(&point_normal)
            .filter(|((_, (p, a)), _)| **p != DVec3::ZERO && **a > 0.0)
            .map(|((&n, (&p, &a)), &lobe)| {
                let extent = patches
                    .iter()
                    .flat_map(|&m| scene.corner_positions(m).collect::<Vec<_>>())
                    .map(|c| n.dot(c - center))
                    .fold(0.0f32, f32::max);
                let at = center + n * (extent + bvh.offset());
                // The point sends its light the way the members it stands for face: a flat
                // group's points all shine up, whichever way they stand from its centre.
                let normal = lobe.try_normalize().map_or(n, |l| l.as_vec3());
                Emitter { center: at, normal, area: a, outline: None, radiosity: p / a }
            })
            .collect();
        let mut light = Irradiance::none(scene);
        let r2 = near * near;
        self.irradiance(&outward, &shooting, Lit::Beyond { center, r2 }, &mut light);

        // The near field, the other members in it: each member shoots its whole power there
        // from one delta area, and the near field's centres and vertices are
        // all that this pass looks at. Every receiving point is in one pass or the other.
        let none = ReceivePlan::ungrouped(scene);
        let plain = Light { groups: GroupReceiving { plan: &none, ..self.groups }, ..*self };
        let beyond = Lit::Beyond { center, r2 };
        let near_vertices: Vec<VertexId> = (0..scene.vertices.len() as u32)
            .map(VertexId)
            .filter(|&v| !beyond.lights_vertex(self.topology, &shooting, v))
            .collect();
        let near_patches: Vec<PatchId> =
            scene.patch_ids().filter(|&p| !beyond.lights_centre(scene, &shooting, p)).collect();
        for &(p, unshot) in members {
            let emitters = patch_emitters(scene, p, unshot, 1);
            let near = Lit::Listed { vertices: &near_vertices, patches: &near_patches, except: p };
            plain.irradiance(&emitters, &Shooters { patches: &[p] }, near, &mut light);
        }
        // A member's own vertices and centre took light from the others only; what a member gave
        // itself (nothing: it faces its own plane at zero) needs no correction.
        received(scene, light, members.iter().map(power).sum())
    }
}

/// Members facing direction `n`, with their projected areas.
fn scene_facing(scene: &Scene, members: &[PatchId], n: Vec3) -> Vec<(PatchId, f64)> {
    members
        .iter()
        .map(|&p| (p, scene.patch(p)))
        .filter(|(_, patch)| patch.normal.dot(n) > 0.0)
        .map(|(p, patch)| (p, patch.area as f64 * patch.normal.dot(n) as f64))
        .collect()
}
