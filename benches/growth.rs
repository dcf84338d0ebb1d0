//! How the cost of an iteration grows with the scene: the plant with more and more leaves (the
//! canopy keeps its size, so each step is a finer mesh of the same plant), from about 3 000 to
//! about a million patches, in both modes, without groups and with automatic groups; and the
//! cost of one group's visibility raster against the group's size.
//!
//! An iteration is timed as a solve makes it: one solver per case steps on from iteration to
//! iteration, and each sample is the mean of the iterations it took (the first, the light's,
//! falls to the warm-up; a solve that converges starts again). Settings are the `preview` preset the viewer starts with (10^4 rays
//! a shot; 4 delta areas, the directed cost is linear in them). Run with
//! `cargo bench --no-default-features --bench growth`; the memory each patch takes is the
//! `memory` bench's.
//!
//! After the timings, a table of what the default undirected settings (rays by power) pay for
//! their error on each plant: two passes to `eps`, whose spread estimates the error of their
//! mean, and the product of time and squared error, which Monte Carlo keeps constant as a solve
//! goes on: the time one pass costs, scaled to the passes that would bring the error to 1%.
//! `cargo bench --no-default-features --bench growth -- efficiency` prints only the table.

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group};

use grouprad::scene::{MeshSettings, PatchId, builtin};
use grouprad::solver::grouping::groups::{AutoGrouping, Groups};
use grouprad::solver::grouping::{VisibilityRaster, raster_size};
use grouprad::solver::{Mode, Settings, Solver};
use grouprad::trace::SceneBvh;

/// Leaves of the plants measured: 2 727, 11 727, 101 727 and 1 001 727 patches.
const LEAVES: [usize; 4] = [500, 5_000, 50_000, 500_000];

fn settings(mode: Mode) -> Settings {
    Settings::preview().with_mode(mode)
}

fn iterations(c: &mut Criterion) {
    for leaves in LEAVES {
        let scene = Arc::new(builtin::plant(leaves, &MeshSettings::default()).unwrap());
        let bvh = Arc::new(SceneBvh::build(&scene));
        let auto = Groups::automatic(&scene, &AutoGrouping::default());
        let patches = scene.patches.len();
        for mode in [Mode::Undirected, Mode::Directed] {
            let mut group = c.benchmark_group(format!("{}/iteration", mode.name()));
            group.sample_size(10).warm_up_time(Duration::from_millis(1));
            for (grouping, groups) in [("ungrouped", Groups::none(&scene)), ("auto", auto.clone())] {
                let new_solver =
                    || Solver::with_groups(scene.clone(), bvh.clone(), settings(mode), groups.clone()).unwrap();
                let mut solver = new_solver();
                group.bench_function(BenchmarkId::new(grouping, patches), |b| {
                    b.iter_custom(|iters| {
                        let mut took = Duration::ZERO;
                        for _ in 0..iters {
                            let start = Instant::now();
                            let stepped = black_box(solver.step()).is_some();
                            took += start.elapsed();
                            // A converged solve starts again, off the clock.
                            if !stepped {
                                solver = new_solver();
                            }
                        }
                        took
                    })
                });
            }
            group.finish();
        }
    }
}

/// The raster of one group against the group's size: the first automatic group of the
/// leaves of a finely leaved plant, split to at most 16, 128, ... members (so a group as
/// compact as automatic grouping makes them), seen from the plant's light.
fn raster(c: &mut Criterion) {
    let scene = builtin::plant(50_000, &MeshSettings::default()).unwrap();
    let light = scene.patch(scene.emitters().next().unwrap()).centroid;
    let mut group = c.benchmark_group("raster");
    for max_members in [16usize, 128, 1024, 8192, 65536] {
        let groups = Groups::automatic(&scene, &AutoGrouping { max_members, ..AutoGrouping::default() });
        let leaves = groups.groups().iter().find(|g| g.name.starts_with("leaves")).unwrap();
        let patches: &[PatchId] = &leaves.patches;
        let center = patches.iter().map(|&p| scene.patch(p).centroid).sum::<glam::Vec3>() / patches.len() as f32;
        let direction = (light - center).normalize();
        group.throughput(Throughput::Elements(patches.len() as u64));
        group.bench_function(BenchmarkId::from_parameter(patches.len()), |b| {
            b.iter(|| {
                black_box(
                    VisibilityRaster::new(&scene, patches, &[], direction, raster_size(patches.len()))
                        .silhouette_area(),
                )
            })
        });
    }
    group.finish();
}

/// Time and error of rays by power on each plant; see the module's notes.
fn efficiency() {
    println!("\nrays by power (the by-power preset), ungrouped, two passes\n");
    println!("| patches | shots a pass | rays a pass | seconds a pass | standard error of the mean | seconds to 1% |");
    println!("| ---: | ---: | ---: | ---: | ---: | ---: |");
    for leaves in LEAVES {
        let scene = Arc::new(builtin::plant(leaves, &MeshSettings::default()).unwrap());
        let settings = Settings { passes: Some(2), ..Settings::by_power() };
        let mut solver = Solver::new(scene.clone(), settings).unwrap();
        solver.run(|_, _| std::ops::ControlFlow::Continue(()));
        let error = solver.standard_error().expect("two passes estimate their error");
        let pass_seconds = solver.seconds() / 2.0;
        // The mean of two passes has this error; one pass, sqrt(2) times more.
        let passes_to_one_percent = 2.0 * (error / 0.01).powi(2);
        println!(
            "| {} | {} | {} | {:.2} | {:.2}% | {:.1} |",
            scene.patches.len(),
            solver.iteration() / 2,
            solver.rays_traced() / 2,
            pass_seconds,
            100.0 * error,
            pass_seconds * passes_to_one_percent,
        );
    }
}

criterion_group!(benches, iterations, raster);

fn main() {
    let only_table = std::env::args().any(|a| a == "efficiency");
    if !only_table {
        benches();
        Criterion::default().configure_from_args().final_summary();
    }
    efficiency();
}
