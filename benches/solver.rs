//! Solver throughput: the time of one iteration (the first shot, from the light) and its rays
//! per second, in both modes, on `cornell`, `desk` and `plant`, beside raw obvhs traversal of the
//! same kind of rays in the same run, so the solver's rate reads as a ratio of the raw rate.
//! Run with `cargo bench --bench solver`.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use glam::{Vec3, Vec3A};
use obvhs::cwbvh::builder::build_cwbvh_from_tris;
use obvhs::ray::{Ray, RayHit};
use rayon::prelude::*;

use grouprad::rng::Rng;
use grouprad::sampling::{PatchSampler, Strata, cosine_direction, delta_areas};
use grouprad::scene::{MeshSettings, PatchId, Scene, builtin};
use grouprad::solver::{Mode, Settings, Solver};
use grouprad::trace::SceneBvh;

const RAYS: u32 = 100_000;
const DELTA_AREAS: u32 = 16;

/// The emitter with the most power: the first shooter.
fn light(scene: &Scene) -> PatchId {
    scene
        .emitters()
        .max_by(|&a, &b| {
            let power = |p: PatchId| scene.patch(p).emission.element_sum() * scene.patch(p).area;
            power(a).total_cmp(&power(b))
        })
        .unwrap()
}

fn bench(c: &mut Criterion) {
    let settings = MeshSettings::default();
    for scene in [
        builtin::cornell(&settings).unwrap(),
        builtin::desk(&settings).unwrap(),
        builtin::plant(builtin::DEFAULT_LEAVES, &settings).unwrap(),
    ] {
        let scene = Arc::new(scene);
        let bvh = Arc::new(SceneBvh::build(&scene));
        let (tris, _) = SceneBvh::scene_triangles(&scene);
        let raw = build_cwbvh_from_tris(&tris, SceneBvh::build_params(), &mut Duration::default());
        let raw_tris: Vec<_> = raw.primitive_indices.iter().map(|&i| tris[i as usize]).collect();
        let shooter = light(&scene);

        // Undirected: one shot of RAYS rays from the light, and the same kind of rays traced raw.
        let mut rng = Rng::new(3);
        let sampler = PatchSampler::new(&scene, shooter);
        let normal = scene.patch(shooter).normal;
        let strata = Strata::new(RAYS, &mut rng);
        let rays: Vec<(Vec3, Vec3)> = (0..RAYS)
            .map(|i| {
                let (u, v) = strata.first(i, &mut rng);
                let (a, b) = strata.second(i, &mut rng);
                (sampler.point(u, v), cosine_direction(normal, a, b))
            })
            .collect();
        let mut group = c.benchmark_group(format!("undirected/{}", scene.name));
        group.sample_size(20).throughput(Throughput::Elements(RAYS as u64));
        let undirected = Settings { mode: Mode::Undirected, rays_per_shot: RAYS, ..Settings::paper() };
        group.bench_function("solver iteration", |b| {
            b.iter_batched(
                || Solver::with_bvh(scene.clone(), bvh.clone(), undirected.clone()).unwrap(),
                |mut solver| black_box(solver.step()),
                BatchSize::LargeInput,
            )
        });
        group.bench_function("raw obvhs closest hit", |b| {
            b.iter(|| {
                rays.par_iter()
                    .filter(|(o, d)| {
                        let ray = Ray::new(Vec3A::from(*o), Vec3A::from(*d), 0.0, f32::INFINITY);
                        let mut hit = RayHit::none();
                        raw.ray_traverse(ray, &mut hit, |r, i| raw_tris[i].intersect(r))
                    })
                    .count()
            })
        });
        group.finish();

        // Directed: one shot with DELTA_AREAS delta areas, and raw shadow rays from the same
        // delta areas to every vertex that faces them.
        let directed = Settings { mode: Mode::Directed, delta_areas: DELTA_AREAS, ..Settings::paper() };
        let rays_per_shot =
            Solver::with_bvh(scene.clone(), bvh.clone(), directed.clone()).unwrap().step().unwrap().rays;
        let deltas = delta_areas(&scene, shooter, directed.delta_area_side(scene.patch(shooter).is_emitter()));
        let segments: Vec<(Vec3, Vec3)> = scene
            .vertices
            .iter()
            .flat_map(|v| deltas.iter().map(move |d| (d.center, v.position)))
            .filter(|(from, to)| (*to - *from).dot(normal) > 0.0)
            .collect();
        let mut group = c.benchmark_group(format!("directed/{}", scene.name));
        group.sample_size(10).throughput(Throughput::Elements(rays_per_shot));
        group.bench_function("solver iteration", |b| {
            b.iter_batched(
                || Solver::with_bvh(scene.clone(), bvh.clone(), directed.clone()).unwrap(),
                |mut solver| black_box(solver.step()),
                BatchSize::LargeInput,
            )
        });
        group.throughput(Throughput::Elements(segments.len() as u64));
        group.bench_function("raw obvhs shadow rays", |b| {
            b.iter(|| {
                segments
                    .par_iter()
                    .filter(|(from, to)| {
                        let delta = *to - *from;
                        let distance = delta.length();
                        let ray = Ray::new(Vec3A::from(*from), Vec3A::from(delta / distance), 0.0, distance * 0.9999);
                        !raw.ray_traverse_miss(ray, |r, i| raw_tris[i].intersect(r))
                    })
                    .count()
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
