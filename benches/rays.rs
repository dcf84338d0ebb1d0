//! Ray throughput: BVH build time, and closest-hit and shadow rays per second through
//! grouprad's `SceneBvh`, next to raw obvhs traversal (its own Möller–Trumbore test on a BVH it
//! built from the same triangles) on the same rays, so the wrapper's overhead reads as a ratio.
//!
//! Scenes: `desk`, `plant`, and the plant grown to about a million triangles.
//! Run with `cargo bench --bench rays`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::{Vec3, Vec3A};
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use rayon::prelude::*;

use grouprad::rng::Rng;
use grouprad::scene::{MeshSettings, PatchId, Scene, builtin};
use grouprad::trace::SceneBvh;

const RAYS: usize = 1 << 15;

fn scenes() -> Vec<Scene> {
    let settings = MeshSettings::default();
    vec![
        builtin::desk(&settings).unwrap(),
        builtin::plant(builtin::DEFAULT_LEAVES, &settings).unwrap(),
        // 250 000 leaves of two quads: about a million triangles in all.
        builtin::plant(250_000, &settings).unwrap(),
    ]
}

/// Rays from random points of random patches into their hemisphere, as shooting makes them.
fn surface_rays(scene: &Scene) -> Vec<(Vec3, Vec3)> {
    let mut rng = Rng::new(1);
    (0..RAYS)
        .map(|_| {
            let patch = scene.patch(PatchId(rng.below(scene.patches.len() as u64) as u32));
            let mut d = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, rng.next_f32() - 0.5).normalize();
            if d.dot(patch.normal) < 0.0 {
                d = -d;
            }
            (patch.centroid, d)
        })
        .collect()
}

/// Segments between the centres of random pairs of patches.
fn segments(scene: &Scene) -> Vec<(Vec3, Vec3)> {
    let mut rng = Rng::new(2);
    let n = scene.patches.len() as u64;
    (0..RAYS)
        .map(|_| {
            let a = scene.patch(PatchId(rng.below(n) as u32)).centroid;
            let b = scene.patch(PatchId(rng.below(n) as u32)).centroid;
            (a, b)
        })
        .collect()
}

struct RawObvhs {
    bvh: obvhs::cwbvh::CwBvh,
    tris: Vec<Triangle>,
}

impl RawObvhs {
    fn build(scene: &Scene) -> RawObvhs {
        let (tris, _) = SceneBvh::scene_triangles(scene);
        let bvh = build_cwbvh_from_tris(&tris, SceneBvh::build_params(), &mut Duration::default());
        let tris = bvh.primitive_indices.iter().map(|&i| tris[i as usize]).collect();
        RawObvhs { bvh, tris }
    }

    fn closest(&self, origin: Vec3, direction: Vec3, tmin: f32) -> Option<u32> {
        let ray = Ray::new(Vec3A::from(origin), Vec3A::from(direction), tmin, f32::INFINITY);
        let mut hit = RayHit::none();
        self.bvh.ray_traverse(ray, &mut hit, |r, i| self.tris[i].intersect(r)).then_some(hit.primitive_id)
    }

    fn occluded(&self, from: Vec3, to: Vec3, offset: f32) -> bool {
        let delta = to - from;
        let distance = delta.length();
        if distance <= 2.0 * offset {
            return false;
        }
        let ray = Ray::new(Vec3A::from(from), Vec3A::from(delta / distance), offset, distance - offset);
        !self.bvh.ray_traverse_miss(ray, |r, i| self.tris[i].intersect(r))
    }
}

fn bench(c: &mut Criterion) {
    for scene in scenes() {
        let label = format!("{} ({} tris)", scene.name, SceneBvh::scene_triangles(&scene).0.len());
        let mut build = c.benchmark_group("bvh_build");
        build.sample_size(10);
        build.bench_function(BenchmarkId::from_parameter(&label), |b| b.iter(|| SceneBvh::build(black_box(&scene))));
        build.finish();

        let ours = SceneBvh::build(&scene);
        let raw = RawObvhs::build(&scene);
        let offset = ours.offset();
        let rays = surface_rays(&scene);
        let segs = segments(&scene);

        let mut group = c.benchmark_group(format!("rays/{label}"));
        group.throughput(Throughput::Elements(RAYS as u64));
        group.sample_size(20);
        group.bench_function("closest/grouprad", |b| {
            b.iter(|| rays.par_iter().filter(|(o, d)| ours.closest_hit(*o, *d).is_some()).count())
        });
        group.bench_function("closest/obvhs", |b| {
            b.iter(|| rays.par_iter().filter(|(o, d)| raw.closest(*o, *d, offset).is_some()).count())
        });
        group.bench_function("shadow/grouprad", |b| {
            b.iter(|| segs.par_iter().filter(|(a, z)| ours.occluded(*a, *z)).count())
        });
        group.bench_function("shadow/obvhs", |b| {
            b.iter(|| segs.par_iter().filter(|(a, z)| raw.occluded(*a, *z, offset)).count())
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
