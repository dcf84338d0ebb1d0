//! The solver against closed forms, the energy ledger, determinism and the stop rules.
//!
//! Tolerances: undirected estimates are Monte Carlo, so each tolerance is four standard
//! deviations of the plain (unstratified) estimator, which bounds the stratified one's. Directed
//! estimates are deterministic quadratures; their tolerances are bounds on the quadrature error,
//! stated where they are used.

use std::ops::ControlFlow;
use std::sync::Arc;

use glam::{DVec3, Vec3};
use grouprad::scene::{self, Material, MeshBuilder, MeshSettings, PatchId, Scene, builtin};
use grouprad::solver::{Mode, RayBudget, Settings, Shooter, Solver, StopReason};

const RHO: f32 = 0.5;

/// A unit-square emitter (radiosity 1, reflecting nothing) in the plane y = 0 facing up, and an
/// `n x n` receiver of reflectance 0.5: parallel one unit above, or perpendicular along x.
fn two_squares(perpendicular: bool, n: u32) -> Arc<Scene> {
    let mut b = MeshBuilder::new("squares");
    let e = b.object("emitter");
    b.polygon(e, &[Vec3::ZERO, Vec3::Z, Vec3::new(1.0, 0.0, 1.0), Vec3::X], Material::emitter(Vec3::ZERO, Vec3::ONE));
    let r = b.object("receiver");
    let grey = Material::diffuse(RHO, RHO, RHO);
    let corners = if perpendicular {
        [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y]
    } else {
        [Vec3::Y, Vec3::new(1.0, 1.0, 0.0), Vec3::new(1.0, 1.0, 1.0), Vec3::new(0.0, 1.0, 1.0)]
    };
    b.grid(r, corners, n, n, grey);
    Arc::new(b.build(&MeshSettings::default()).unwrap())
}

/// Power the receiver got in the first shot, over the power shot: the form factor.
fn first_shot_form_factor(scene: &Arc<Scene>, settings: Settings) -> f64 {
    let mut solver = Solver::new(scene.clone(), settings).unwrap();
    let report = solver.step().unwrap();
    assert_eq!(report.shooter, Shooter::Patch(PatchId(0)));
    let receiver = scene.object(scene.object_by_name("receiver").unwrap());
    let b = solver.patch_radiosity();
    receiver.patch_ids().map(|p| b[p.index()].x * scene.patch(p).area as f64).sum::<f64>() / RHO as f64
}

fn undirected(rays: u32) -> Settings {
    Settings { mode: Mode::Undirected, rays_per_shot: rays, ..Settings::preview() }
}

fn directed(delta_areas: u32) -> Settings {
    Settings { mode: Mode::Directed, delta_areas, ..Settings::preview() }
}

/// Four standard deviations of a hit fraction `f` estimated from `rays` independent rays.
fn four_sigma(f: f64, rays: u32) -> f64 {
    4.0 * (f * (1.0 - f) / rays as f64).sqrt()
}

const PARALLEL: f64 = 0.19982;
const PERPENDICULAR: f64 = 0.20004;

#[test]
fn undirected_form_factors_match_howell() {
    let rays = 1_000_000;
    for (perpendicular, exact) in [(false, PARALLEL), (true, PERPENDICULAR)] {
        let f = first_shot_form_factor(&two_squares(perpendicular, 1), undirected(rays));
        println!("undirected form factor, perpendicular {perpendicular}: {f:.5} (exact {exact})");
        assert!((f - exact).abs() < four_sigma(exact, rays), "perpendicular {perpendicular}: {f} vs {exact}");
    }
}

/// Directed: receiver 16 x 16, shooter 16 x 16 delta areas. Within seven delta-area diameters
/// `d` the exact polygon factor is used; beyond, the disk formula's `+ a_k` reads low by at most
/// `a_k / (pi r^2) < 1 / (100 pi) = 0.32%` and its centre-point cosines err by about
/// `(d / r)^2 / 24 < 0.08%`; the corner-and-centre rule's error on these smooth fields is far
/// below either. Tolerance 0.5%.
#[test]
fn directed_form_factors_match_howell() {
    for (perpendicular, exact) in [(false, PARALLEL), (true, PERPENDICULAR)] {
        let f = first_shot_form_factor(&two_squares(perpendicular, 16), directed(256));
        println!("directed form factor, perpendicular {perpendicular}: {f:.5} (exact {exact})");
        assert!((f / exact - 1.0).abs() < 5e-3, "perpendicular {perpendicular}: {f} vs {exact}");
    }
}

/// A disk of radius `r` (a 64-triangle fan, every triangle an emitter of radiosity 1) at height
/// `h` facing down onto a 1 mm receiver: its vertices' irradiance is `r^2 / (h^2 + r^2)`. The fan
/// is a 64-gon, whose area falls short of the disk's by `(2 pi / 64)^2 / 6 = 0.16%`; tolerance 0.5%.
#[test]
fn directed_point_to_coaxial_disk() {
    for (r, h) in [(0.5f32, 1.0f32), (1.0, 0.5), (1.0, 2.0)] {
        let mut b = MeshBuilder::new("disk");
        let disk = b.object("disk");
        let light = Material::emitter(Vec3::ZERO, Vec3::ONE);
        let rim = |i: u32| {
            let a = std::f32::consts::TAU * i as f32 / 64.0;
            Vec3::new(r * a.cos(), h, r * a.sin())
        };
        for i in 0..64 {
            // Counter-clockwise seen from below: the fan faces down.
            b.polygon(disk, &[Vec3::new(0.0, h, 0.0), rim(i), rim(i + 1)], light);
        }
        let receiver = b.object("receiver");
        let s = 5e-4;
        b.polygon(
            receiver,
            &[Vec3::new(-s, 0.0, -s), Vec3::new(-s, 0.0, s), Vec3::new(s, 0.0, s), Vec3::new(s, 0.0, -s)],
            Material::diffuse(RHO, RHO, RHO),
        );
        let scene = Arc::new(b.build(&MeshSettings::default()).unwrap());
        assert!(scene.patches[64].normal.y > 0.99 && scene.patches[0].normal.y < -0.99);
        let mut solver =
            Solver::new(scene.clone(), Settings { max_iterations: Some(64), eps: 0.0, ..directed(16) }).unwrap();
        assert_eq!(solver.run(|_, _| ControlFlow::Continue(())), StopReason::IterationCap);
        let exact = (r * r / (h * h + r * r)) as f64;
        let vertices = solver.vertex_radiosity();
        for v in scene.patches[64].vertices() {
            let f = vertices[v.index()].x / RHO as f64;
            println!("directed point to disk r {r} h {h}: {f:.5} (exact {exact:.5})");
            assert!((f / exact - 1.0).abs() < 5e-3, "r {r} h {h}: {f} vs {exact}");
        }
    }
}

fn converge(scene: &Arc<Scene>, settings: Settings) -> Solver {
    let mut solver = Solver::new(scene.clone(), settings).unwrap();
    let stop = solver.run(|s, report| {
        // Every iteration: no NaN, no negative radiosity, and in undirected mode a ledger that
        // balances to round-off.
        assert!(s.patch_radiosity().iter().all(|b| b.is_finite() && b.min_element() >= 0.0));
        if s.settings().mode == Mode::Undirected {
            assert!(report.power.imbalance().abs() < 1e-12, "imbalance {}", report.power.imbalance());
        }
        ControlFlow::Continue(())
    });
    assert_eq!(stop, StopReason::Converged);
    solver
}

/// A closed box of uniform reflectance keeps `Phi / (1 - rho)` in `sum B A` at convergence.
/// Stopping with unshot power `eps * Phi` leaves `rho * eps` of it unreached (0.09% here); the
/// rest of the 1% tolerance is the issue's. Undirected is exact in energy whatever the noise;
/// directed (4 delta areas) loses about 0.03% per bounce to quadrature, 0.3% at rho = 0.9.
#[test]
fn furnace_converges_to_phi_over_one_minus_rho() {
    for rho in [0.5f32, 0.9] {
        let scene = Arc::new(builtin::furnace(rho, &MeshSettings::default()).unwrap());
        let phi = scene.emitted_power().x;
        let by_power = Settings { ray_budget: RayBudget::ByPower, ..undirected(20_000) };
        for settings in [undirected(1000), by_power, directed(4)] {
            let mode = settings.mode;
            let solver = converge(&scene, Settings { eps: 1e-3, ..settings });
            let kept: f64 = scene.patches.iter().zip(solver.patch_radiosity()).map(|(p, b)| b.x * p.area as f64).sum();
            let exact = phi / (1.0 - rho as f64);
            println!(
                "furnace rho {rho} {mode:?}: sum B A {kept:.5} (exact {exact:.5}), {} iterations",
                solver.iteration()
            );
            assert!((kept / exact - 1.0).abs() < 0.01, "rho {rho} {mode:?}: sum B A {kept} vs {exact}");
            if mode == Mode::Undirected {
                assert_eq!(solver.power().escaped, DVec3::ZERO, "a closed box leaked");
            }
        }
        // Every patch but the light gathering its own, at the end of each of four passes.
        let gathering = Settings {
            eps: 1e-3,
            passes: Some(4),
            gather: Some(grouprad::solver::Gather { below: 10.0, ..Default::default() }),
            ..Settings { ray_budget: RayBudget::ByPower, ..undirected(20_000) }
        };
        let solver = converge(&scene, gathering);
        assert_eq!(solver.gathering().len(), scene.patches.len() - 1);
        let kept: f64 = scene.patches.iter().zip(solver.patch_radiosity()).map(|(p, b)| b.x * p.area as f64).sum();
        let exact = phi / (1.0 - rho as f64);
        println!("furnace rho {rho} gathered: sum B A {kept:.5} (exact {exact:.5})");
        assert!((kept / exact - 1.0).abs() < 0.01, "rho {rho} gathered: sum B A {kept} vs {exact}");
        let power = solver.power();
        assert!(power.imbalance().abs() < 1e-12 && power.escaped == DVec3::ZERO, "{power:?}");
    }
}

/// Nothing reflects light back onto the receiver (the emitter reflects none), so all it gets
/// is direct. Gathered, each of its patches reads the emitter at well-spread points of its own,
/// a point a round, through the exact unoccluded form factors of the emitter's cells; none of
/// the shots' noise is left. After 16 passes of 200 rays each (whose shots alone put the
/// receiver's power within about 3.5% at one standard deviation) the receiver's power is the
/// form factor within the 16-point quadrature's error, whatever the seed: the 0.5% asked is a
/// seventh of the shots' standard deviation, and the seeds read within 0.08%. And the
/// gathering moves no energy.
#[test]
fn gathered_direct_light_has_none_of_the_shots_noise() {
    let scene = two_squares(false, 4);
    let receiver = scene.object(scene.object_by_name("receiver").unwrap());
    let power = |solver: &Solver| -> f64 {
        let b = solver.patch_radiosity();
        receiver.patch_ids().map(|p| b[p.index()].x * scene.patch(p).area as f64).sum::<f64>() / RHO as f64
    };
    for seed in [1, 2, 3] {
        let settings = |gather| Settings {
            eps: 1e-3,
            seed,
            passes: Some(16),
            gather,
            ..Settings { ray_budget: RayBudget::ByPower, ..undirected(200) }
        };
        let gathered = converge(&scene, settings(Some(grouprad::solver::Gather::default())));
        assert_eq!(gathered.gathering().len(), 16, "every receiver patch gathers");
        let shot = converge(&scene, settings(None));
        let (f, g) = (power(&shot), power(&gathered));
        println!("seed {seed}: shot {f:.5}, gathered {g:.5} (exact {PARALLEL})");
        assert!((g / PARALLEL - 1.0).abs() < 0.005, "seed {seed}: gathered {g} vs {PARALLEL}");
        let ledger = gathered.power();
        assert!(ledger.imbalance().abs() < 1e-12, "{ledger:?}");
        assert_eq!(ledger, shot.power(), "the gathering moved energy");
    }
}

/// With the small pieces gathered, the passes' estimate of their error is the gathered
/// solution's: over seeds, the solutions spread about their mean as much as each estimates.
/// (Read from the shots' spread on the pieces, which their gathered light replaces, it would
/// say 2.3% where they spread 5.1%; on desk it says 2.3 times the error measured.)
#[test]
fn gathered_pieces_estimate_the_error_of_what_they_show() {
    let scene = Arc::new(builtin::furnace(0.5, &MeshSettings::default()).unwrap());
    let gathering = |seed: u64| Settings {
        eps: 1e-3,
        seed,
        passes: Some(4),
        gather: Some(grouprad::solver::Gather { below: 10.0, ..Default::default() }),
        ..Settings { ray_budget: RayBudget::ByPower, ..undirected(20_000) }
    };
    let seeds = 8;
    let solves: Vec<(Vec<DVec3>, f64)> = (1..=seeds)
        .map(|seed| {
            let solver = converge(&scene, gathering(seed));
            let reflected = scene.patches.iter().zip(solver.patch_radiosity()).map(|(p, b)| *b - p.emission.as_dvec3());
            (reflected.collect(), solver.standard_error().expect("four passes estimate"))
        })
        .collect();
    let luminance = |b: DVec3| b.dot(DVec3::new(0.2126, 0.7152, 0.0722));
    let mean: Vec<f64> = (0..scene.patches.len())
        .map(|i| solves.iter().map(|(b, _)| luminance(b[i])).sum::<f64>() / seeds as f64)
        .collect();
    let area = |i: usize| scene.patches[i].area as f64;
    let total: f64 = (0..mean.len()).map(|i| area(i) * mean[i] * mean[i]).sum();
    let spread: f64 = solves
        .iter()
        .map(|(b, _)| (0..mean.len()).map(|i| area(i) * (luminance(b[i]) - mean[i]).powi(2)).sum::<f64>() / total)
        .sum::<f64>()
        / (seeds - 1) as f64;
    let estimated = (solves.iter().map(|(_, e)| e * e).sum::<f64>() / seeds as f64).sqrt();
    let measured = spread.sqrt();
    println!("gathered furnace: seeds spread {:.3}%, estimated {:.3}%", measured * 100.0, estimated * 100.0);
    // Eight seeds measure the spread itself only so well: an RMS over seven degrees of freedom
    // varies by about 27% where the patches' errors move together, less as they do not. The
    // band is that; the shots' spread (0.46 of the measured here) falls far outside it.
    assert!(estimated > 0.7 * measured && estimated < 1.4 * measured, "estimated {estimated}, measured {measured}");
    // So a target error may end gathered passes.
    let targeted = Settings { passes: None, target_error: Some(2.0 * estimated), ..gathering(1) };
    let solver = converge(&scene, targeted);
    assert!(solver.passes_done() >= 2 && solver.standard_error().unwrap() <= 2.0 * estimated);
}

/// CIE 171:2006 test 5.8 (walls in 50 cm cells): the indirect irradiance, total less what the
/// source's own shots delivered, averaged over each wall, is `rho Phi / (S (1 - rho))` within
/// 5%. Stopping at `eps = 2e-3` leaves at most `eps / rho` (0.4%) of the indirect unreached.
#[test]
fn cie_5_8_indirect_illuminance() {
    for rho in [0.5f32, 0.8] {
        let scene = Arc::new(builtin::cie_5_8(rho, 0.5, &MeshSettings::default()).unwrap());
        let source = scene.object(scene.object_by_name("source").unwrap()).patches.clone();
        let walls = scene.object(scene.object_by_name("cube").unwrap());
        let phi = scene.emitted_power().x;
        let expected = rho as f64 * phi / (96.0 * (1.0 - rho as f64));
        for settings in [undirected(1000), directed(1)] {
            let mode = settings.mode;
            let mut solver = Solver::new(scene.clone(), Settings { eps: 2e-3, ..settings }).unwrap();
            // The source's faces hold the most power, so they shoot first: that is the direct light.
            for _ in 0..source.len() {
                let Shooter::Patch(p) = solver.step().unwrap().shooter else { panic!("a group shot") };
                assert!(source.contains(&p.0));
            }
            let direct: Vec<f64> = solver.patch_radiosity().iter().map(|b| b.x).collect();
            assert_eq!(solver.run(|_, _| ControlFlow::Continue(())), StopReason::Converged);
            for axis in 0..3 {
                for side in [0.0f32, 4.0] {
                    let wall: Vec<PatchId> =
                        walls.patch_ids().filter(|&p| (scene.patch(p).centroid[axis] - side).abs() < 1e-4).collect();
                    let area: f64 = wall.iter().map(|&p| scene.patch(p).area as f64).sum();
                    assert!((area - 16.0).abs() < 1e-3);
                    let indirect: f64 = wall
                        .iter()
                        .map(|&p| {
                            (solver.patch_radiosity()[p.index()].x - direct[p.index()]) / rho as f64
                                * scene.patch(p).area as f64
                        })
                        .sum::<f64>()
                        / area;
                    println!(
                        "cie-5-8 rho {rho} {mode:?} wall {axis}={side}: indirect {indirect:.3} (formula {expected:.3})"
                    );
                    assert!(
                        (indirect / expected - 1.0).abs() < 0.05,
                        "rho {rho} {mode:?} wall {axis}={side}: {indirect} vs {expected}"
                    );
                }
            }
        }
    }
}

#[test]
fn open_scenes_account_for_escaped_light() {
    let scene = two_squares(false, 4);
    let mut solver = Solver::new(scene, undirected(10_000)).unwrap();
    let report = solver.step().unwrap();
    let p = report.power;
    assert!(p.escaped.x > 0.7 * p.emitted.x, "most light escapes two squares");
    assert!(p.imbalance().abs() < 1e-12);
}

fn bits(values: &[DVec3]) -> Vec<[u64; 3]> {
    values.iter().map(|v| v.to_array().map(f64::to_bits)).collect()
}

/// Rays by power: the light's shot, all the emitted power, traces `R` rays, and every later
/// shot its power's share of them, `ceil(R P / Phi)` and at least 16, so that every ray but a
/// weak shot's carries at most `Phi / R`; the ledger balances as with a fixed count.
#[test]
fn rays_by_power_give_every_ray_about_the_same_power() {
    let scene = Arc::new(builtin::cornell(&MeshSettings::default()).unwrap());
    let phi = scene.emitted_power().element_sum();
    let r = 100_000u32;
    let settings = Settings { ray_budget: RayBudget::ByPower, max_iterations: Some(300), ..undirected(r) };
    let mut solver = Solver::new(scene.clone(), settings).unwrap();
    let mut shots = Vec::new();
    solver.run(|_, report| {
        assert!(report.power.imbalance().abs() < 1e-12, "imbalance {}", report.power.imbalance());
        shots.push((report.rays, report.shot_power.element_sum()));
        ControlFlow::Continue(())
    });
    assert_eq!(shots[0].0, r as u64, "the light's shot");
    for &(rays, power) in &shots {
        let share = (r as f64 * power / phi).ceil().max(16.0) as u64;
        assert_eq!(rays, share, "a shot of {power} W of {phi}");
        if rays > 16 {
            assert!(power / rays as f64 <= phi / r as f64 * (1.0 + 1e-9), "a ray carries {}", power / rays as f64);
        }
    }
    let total: u64 = shots.iter().map(|s| s.0).sum();
    assert!(
        total < 10 * r as u64,
        "{} shots traced {total} rays, a fixed count {}",
        shots.len(),
        shots.len() as u64 * r as u64
    );
}

#[test]
fn one_and_two_threads_give_identical_radiosities() {
    let scene = Arc::new(builtin::cornell(&MeshSettings::default()).unwrap());
    let by_power = Settings { ray_budget: RayBudget::ByPower, ..undirected(200_000) };
    // Passes by power that reach eps within the shots, and are closed by sweeps.
    let swept = Settings { eps: 0.6, max_iterations: Some(40), ..by_power.clone() };
    // Passes whose small pieces gather their light at each end.
    let gathering = Settings {
        passes: Some(3),
        gather: Some(grouprad::solver::Gather { below: 10.0, ..Default::default() }),
        ..swept.clone()
    };
    // Passes whose patches gather their direct light, and, once their passes spread, all of it.
    let promoting =
        Settings { passes: Some(6), max_iterations: Some(1000), gather: Some(Default::default()), ..swept.clone() };
    let mean_area = scene.total_area() / scene.patches.len() as f64;
    let below = grouprad::solver::Gather::default().below;
    let small = scene.patches.iter().filter(|p| !p.is_emitter() && (p.area as f64) < below * mean_area).count();
    for settings in [undirected(20_000), by_power, swept, gathering, promoting.clone(), directed(4)] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let cap = settings.max_iterations.or(Some(12));
                let mut solver =
                    Solver::new(scene.clone(), Settings { max_iterations: cap, seed: 99, ..settings.clone() }).unwrap();
                let mut sweeps = 0;
                solver.run(|_, report| {
                    sweeps += (report.shooter == grouprad::solver::Shooter::Sweep) as u32;
                    ControlFlow::Continue(())
                });
                let gathered = solver.passes_done() > 0 && !solver.gathering().is_empty();
                assert_eq!(gathered, settings.gather.is_some(), "passes ended and pieces gathered");
                let all_light = solver.gathering_all_light();
                let passes = solver.passes_done();
                (
                    bits(solver.patch_radiosity()),
                    bits(&solver.vertex_radiosity()),
                    solver.rays_traced(),
                    sweeps,
                    all_light,
                    passes,
                )
            })
        };
        let (one, two) = (run(1), run(2));
        assert!(one == two, "{:?}: thread count changed the result", settings.mode);
        if settings.passes == promoting.passes {
            assert_eq!(one.4.0, small, "the small pieces gather all their light");
            assert!(one.4.1 > 0, "patches promoted once their passes spread: {:?} ({} passes)", one.4, one.5);
        }
        assert_eq!(one.3 > 0, settings.eps == 0.6, "sweeps only where the passes reach eps: {} sweeps", one.3);
    }
    // And the seed matters.
    let with_seed = |seed: u64| {
        let mut solver =
            Solver::new(scene.clone(), Settings { seed, max_iterations: Some(3), ..undirected(5000) }).unwrap();
        solver.run(|_, _| ControlFlow::Continue(()));
        bits(solver.patch_radiosity())
    };
    assert_ne!(with_seed(1), with_seed(2));
}

#[test]
fn caps_and_interruptions_say_what_stopped_them() {
    let scene = Arc::new(builtin::cornell(&MeshSettings::default()).unwrap());
    let mut solver = Solver::new(scene.clone(), Settings { max_iterations: Some(5), ..undirected(1000) }).unwrap();
    assert_eq!(solver.run(|_, _| ControlFlow::Continue(())), StopReason::IterationCap);
    assert_eq!(solver.iteration(), 5);
    let mut solver = Solver::new(scene.clone(), Settings { max_seconds: Some(0.0), ..undirected(1000) }).unwrap();
    assert_eq!(solver.run(|_, _| ControlFlow::Continue(())), StopReason::TimeCap);
    assert_eq!(solver.iteration(), 0);
    let mut solver = Solver::new(scene, undirected(1000)).unwrap();
    assert_eq!(
        solver.run(|s, _| if s.iteration() == 3 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }),
        StopReason::Interrupted
    );
    assert_eq!(solver.iteration(), 3);
}

#[test]
fn a_scene_without_light_solves_to_zero() {
    let dir = crate::common::scratch("dark");
    let f = dir.join("dark.obj");
    std::fs::write(&f, "v 0 0 0\nv 1 0 0\nv 1 0 1\nf 1 3 2\n").unwrap();
    let scene = Arc::new(scene::obj::load(&f, &MeshSettings::default()).unwrap());
    assert!(scene.warnings.iter().any(|w| w.contains("no emitter")));
    let mut solver = Solver::new(scene, undirected(100)).unwrap();
    assert_eq!(solver.run(|_, _| ControlFlow::Continue(())), StopReason::Converged);
    assert_eq!(solver.iteration(), 0);
    assert!(solver.patch_radiosity().iter().all(|b| *b == DVec3::ZERO));
    assert_eq!(solver.unshot_fraction(), 0.0);
}

#[test]
fn settings_that_cannot_run_are_refused() {
    let scene = Arc::new(builtin::furnace(0.5, &MeshSettings::default()).unwrap());
    for (bad, message) in [
        (Settings { rays_per_shot: 0, ..Settings::preview() }, "rays per shot 0"),
        (Settings { delta_areas: 0, ..Settings::preview() }, "delta areas 0"),
        (Settings { eps: f64::NAN, ..Settings::preview() }, "eps NaN"),
        (Settings { eps: 1.5, ..Settings::preview() }, "eps 1.5"),
        (Settings { passes: Some(0), ..Settings::preview() }, "passes 0"),
        (Settings { passes: None, target_error: Some(-0.01), ..Settings::preview() }, "target error -0.01"),
        (Settings { target_error: Some(0.01), ..Settings::preview() }, "target error with one pass"),
        (Settings { passes: Some(4), ..directed(4) }, "passes in directed mode"),
    ] {
        let error = Solver::new(scene.clone(), bad).err().expect("refused").to_string();
        assert!(error.starts_with(message), "{error}");
    }
}

#[test]
fn a_raised_interrupt_flag_stops_the_shot_and_changes_nothing() {
    let scene = Arc::new(builtin::build("furnace", &MeshSettings::default()).unwrap().unwrap());
    let settings = Settings { mode: Mode::Undirected, rays_per_shot: 5_000, seed: 2, ..Settings::preview() };
    let mut solver = Solver::new(scene, settings).unwrap();
    solver.step().unwrap();
    let (radiosity, unshot, power) =
        (solver.patch_radiosity().to_vec(), solver.patch_unshot().to_vec(), solver.power());
    let flag = solver.interrupt_flag();
    flag.store(true, std::sync::atomic::Ordering::Relaxed);
    assert!(solver.step().is_none());
    assert_eq!(solver.run(|_, _| std::ops::ControlFlow::Continue(())), StopReason::Interrupted);
    assert_eq!((solver.iteration(), solver.patch_radiosity(), solver.patch_unshot()), (1, &radiosity[..], &unshot[..]));
    assert_eq!(solver.power(), power);
    // Lowered, the solve goes on as if nothing had happened.
    flag.store(false, std::sync::atomic::Ordering::Relaxed);
    assert_eq!(solver.step().unwrap().iteration, 2);
}

/// Relative RMS of the reflected radiosity `B - E` against the exact `E rho / (1 - rho)`.
fn furnace_error(scene: &Scene, radiosity: &[DVec3], rho: f64) -> f64 {
    let exact = rho / (1.0 - rho);
    let sum: f64 = radiosity.iter().map(|b| (b.y - 1.0 - exact).powi(2)).sum();
    (sum / scene.patches.len() as f64).sqrt() / exact
}

/// Independent passes, averaged, take the noise down as `1 / sqrt(passes)` and estimate it
/// from their spread; the ledger of their mean balances, and every thread count gives the
/// same bits.
#[test]
fn passes_average_away_the_noise_and_estimate_what_is_left() {
    let rho = 0.5;
    let scene = Arc::new(builtin::glowing_furnace(rho as f32, &MeshSettings::default()).unwrap());
    let base = Settings { ray_budget: RayBudget::ByPower, eps: 1e-3, seed: 5, ..undirected(20_000) };
    let solve = |settings: Settings| {
        let mut solver = Solver::new(scene.clone(), settings).unwrap();
        let mut changed = Vec::new();
        let stop = solver.run(|_, report| {
            changed.push((report.pass, report.changed.len()));
            ControlFlow::Continue(())
        });
        assert_eq!(stop, StopReason::Converged);
        (solver, changed)
    };
    let (one, _) = solve(base.clone());
    let (sixteen, changed) = solve(Settings { passes: Some(16), ..base.clone() });
    let (e1, e16) =
        (furnace_error(&scene, one.patch_radiosity(), rho), furnace_error(&scene, sixteen.patch_radiosity(), rho));
    let estimate = sixteen.standard_error().unwrap();
    println!("one pass {:.3}%, sixteen {:.3}% (estimated {:.3}%)", e1 * 100.0, e16 * 100.0, estimate * 100.0);
    assert_eq!(sixteen.passes_done(), 16);
    assert!(e16 < 0.4 * e1, "sixteen passes {e16} against one {e1}");
    assert!(estimate > 0.5 * e16 && estimate < 2.0 * e16, "estimated {estimate}, actual {e16}");
    let power = sixteen.power();
    assert!(power.imbalance().abs() < 1e-12 && power.escaped == DVec3::ZERO, "{power:?}");
    // The first pass is shown as it goes; after it, nothing shown changes within a pass, and
    // at each pass's end the mean does, everywhere.
    let later: Vec<(u32, usize)> = changed.iter().copied().filter(|&(pass, _)| pass > 1).collect();
    let ends: Vec<u32> = later.iter().filter(|(_, n)| *n > 0).map(|(pass, _)| *pass).collect();
    assert_eq!(ends, (2..=16).collect::<Vec<_>>());
    assert!(later.iter().all(|&(_, n)| n == 0 || n == scene.patches.len()));
    assert!(changed.iter().filter(|&&(pass, _)| pass == 1).all(|&(_, n)| n > 0));

    // A target error ends the passes as soon as their estimate meets it.
    let target = 2.0 * estimate;
    let (targeted, _) = solve(Settings { passes: None, target_error: Some(target), ..base.clone() });
    let done = targeted.passes_done();
    assert!((2..16).contains(&done) && targeted.standard_error().unwrap() <= target, "{done} passes");

    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| bits(solve(Settings { passes: Some(3), ..base.clone() }).0.patch_radiosity()))
    };
    assert!(run(1) == run(2), "thread count changed the passes' mean");
}
