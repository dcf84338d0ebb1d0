//! Hard cases, where radiosity codes break: near-lossless scenes, extreme scales and
//! positions, awkward geometry, odd groups and scenes without light. Every solve here is
//! checked after every iteration by [`run_checked`]: no NaN, no infinity, no negative
//! radiosity, a balanced ledger, and unshot power never above `emitted / (1 - max rho)`.

use std::ops::ControlFlow;
use std::sync::Arc;

use glam::{DVec3, Vec3};

use crate::common::{kept, run_checked};
use grouprad::refine::{self, RefineSettings};
use grouprad::sampling::polygon_form_factor;
use grouprad::scene::PatchId;
use grouprad::scene::mesh::{BoxFace, Cuboid};
use grouprad::scene::{Material, MeshBuilder, MeshSettings, Scene, builtin};
use grouprad::solver::{Group, Groups, Mode, Overshoot, Settings, Shooter, Solution, Solver, StopReason};

fn undirected(rays: u32) -> Settings {
    Settings { mode: Mode::Undirected, rays_per_shot: rays, ..Settings::preview() }
}

fn directed(delta_areas: u32) -> Settings {
    Settings { delta_areas, ..Settings::preview() }.with_mode(Mode::Directed)
}

/// A near-lossless furnace keeps `Phi / (1 - rho)`. Undirected shooting conserves energy ray
/// by ray, so with uniform reflectance the sum of B A is exact but for what is unshot: at
/// unshot 1.5% it lies within 2% with no help, and within 0.1% with the ambient term.
/// Directed shooting's quadrature misses about 3e-4 of each shot, either way, and at rho 0.99
/// a shot's power bounces a hundred times; the furnace is closed, so every shot delivers all
/// it sends (the shortfall spread over its receivers) and nothing is lost. Overshooting, each
/// shooter also shoots what the ambient term says it will still receive, and the furnace
/// converges to 0.5% unshot in a few hundred shots, the sum within 1%: the default settings
/// do so, their `auto` overshooting in so bright a room. Shooting only what it holds, as the
/// paper does (`off`), it needs far more than 4000 shots, and the cap that stops it says so,
/// the ambient term accounting exactly for what is left.
#[test]
fn near_lossless_furnaces_converge_or_say_the_cap_stopped_them() {
    for (rho, budget) in [(0.99f32, 100_000), (0.999, 1_000_000)] {
        let scene = Arc::new(builtin::furnace(rho, &MeshSettings::default()).unwrap());
        let exact = scene.emitted_power().x / (1.0 - rho as f64);
        let settings = Settings { eps: 0.015, max_iterations: Some(budget), ..undirected(64) };
        let mut solver = Solver::new(scene.clone(), settings).unwrap();
        assert_eq!(run_checked(&mut solver), StopReason::Converged, "rho {rho}: not converged in {budget}");
        let (plain, with_ambient) = kept(&solver);
        println!(
            "furnace {rho} undirected: {} iterations, sum B A {:.5} of exact, {:.5} with ambient",
            solver.iteration(),
            plain / exact,
            with_ambient / exact
        );
        assert!((plain / exact - 1.0).abs() < 0.02, "rho {rho}: sum B A {plain} vs {exact}");
        assert!((with_ambient / exact - 1.0).abs() < 1e-3, "rho {rho}: with ambient {with_ambient} vs {exact}");
        assert_eq!(solver.power().escaped, DVec3::ZERO, "rho {rho}: the closed furnace leaked");

        let cap = 4000;
        for overshoot in [Overshoot::Auto, Overshoot::Off] {
            let settings = Settings { eps: 0.005, max_iterations: Some(cap), overshoot, ..directed(4) };
            let mut solver = Solver::new(scene.clone(), settings).unwrap();
            assert_eq!(
                solver.overshooting(),
                overshoot == Overshoot::Auto,
                "rho {rho}: auto is on in so bright a room"
            );
            let stop = run_checked(&mut solver);
            let (plain, with_ambient) = kept(&solver);
            let power = solver.power();
            println!(
                "furnace {rho} directed, overshoot {}: {stop:?} after {}, unshot {:.4}, sum B A {:.4} of exact, {:.6} with ambient, {:.2e} of emitted spread over receivers",
                overshoot.name(),
                solver.iteration(),
                solver.unshot_fraction(),
                plain / exact,
                with_ambient / exact,
                power.redistributed.x / power.emitted.x
            );
            assert_eq!(power.escaped, DVec3::ZERO, "rho {rho}: the closed furnace leaked, directed");
            assert!(power.redistributed.x.abs() > 0.0, "the quadrature delivered every shot exactly");
            if solver.overshooting() {
                assert_eq!(stop, StopReason::Converged, "rho {rho}: overshooting did not converge in {cap}");
                assert!((plain / exact - 1.0).abs() < 0.01, "rho {rho}: sum B A {plain} vs {exact}");
            } else {
                assert_eq!(stop, StopReason::IterationCap, "rho {rho} directed");
                assert!(solver.unshot_fraction() > 0.005 && !solver.is_converged(), "the cap, not eps, stopped it");
                assert!((with_ambient / exact - 1.0).abs() < 1e-6, "rho {rho}: with ambient {with_ambient} vs {exact}");
            }
        }
    }
}

/// `scene` rebuilt with every point (in the coordinates it was given in) mapped by `f`: the
/// patches keep their order, objects and materials, and the mesh is made again from the
/// mapped points as a file's would be.
fn transformed(scene: &Scene, f: impl Fn(Vec3) -> Vec3) -> Scene {
    let mut b = MeshBuilder::new(scene.name.clone());
    let objects: Vec<_> = scene.objects.iter().map(|o| b.object(&o.name)).collect();
    for p in &scene.patches {
        let points: Vec<Vec3> = p.vertices().iter().map(|&v| f(scene.vertex(v).position + scene.origin)).collect();
        b.polygon(objects[p.object.index()], &points, Material::emitter(p.reflectance, p.emission));
    }
    b.build(&MeshSettings::default()).unwrap()
}

/// The scene's patch radiosities after `iterations` shots, with the ambient term.
fn solved(scene: &Scene, settings: Settings, iterations: u32) -> Vec<DVec3> {
    let mut solver =
        Solver::new(Arc::new(scene.clone()), Settings { max_iterations: Some(iterations), eps: 0.0, ..settings })
            .unwrap();
    run_checked(&mut solver);
    grouprad::solver::Solution::of(&solver).patch_radiosity_with_ambient(scene)
}

fn rms_difference(scene: &Scene, a: &[DVec3], b: &[DVec3]) -> f64 {
    grouprad::analysis::metrics::relative_rms(scene, scene.patch_ids(), a, b)
}

/// Scaled by 1e-3 or 1e4, the Cornell box is the same box: radiosity is power per area, so
/// every value stays. Moved 1e5 from the origin, f32 holds its corners only to 1/128 (1.4% of
/// the box), so the moved box is compared with the same rounded box moved back: what is
/// measured is the solver's arithmetic far from the origin, where samples and ray origins
/// would be rounded to that grid too (1.4% RMS in the first shot, were far scenes not moved
/// next to the origin when built). The first shot sends the same rays in both boxes (the same
/// random ones, undirected), so its tolerance is round-off (1e-4), in both modes. After 300
/// directed shots the two may have shot in another order where two patches' unshot power
/// differs by round-off, leaving their unshot power in other places: held to 1%.
#[test]
fn scaled_and_moved_scenes_keep_their_radiosities() {
    let cornell = builtin::build("cornell", &MeshSettings::default()).unwrap().unwrap();
    let far = Vec3::splat(1e5);
    let moved = transformed(&cornell, |p| p + far);
    let moved_back = transformed(&moved, |p| p - far);
    assert!(
        moved.origin.distance(Vec3::splat(1e5 + 0.28)) < 0.02,
        "the far box is built next to the origin: {}",
        moved.origin
    );
    assert_eq!(moved_back.origin, Vec3::ZERO);
    assert!(moved.bounds().diagonal() == moved_back.bounds().diagonal(), "and keeps its shape");
    let cases = [
        ("scaled by 1e-3", transformed(&cornell, |p| p * 1e-3), cornell.clone()),
        ("scaled by 1e4", transformed(&cornell, |p| p * 1e4), cornell.clone()),
        ("moved 1e5 away", moved, moved_back),
    ];
    for (what, scene, original) in &cases {
        assert_eq!(scene.patches.len(), original.patches.len(), "{what}: the mesh changed");
        let cases = [(undirected(100_000), 1, 1e-4), (directed(4), 1, 1e-4), (directed(4), 300, 1e-2)];
        for (settings, iterations, tolerance) in cases {
            let mode = settings.mode;
            let (a, b) = (solved(scene, settings.clone(), iterations), solved(original, settings, iterations));
            let difference = rms_difference(original, &a, &b);
            println!("{what}, {mode:?} after {iterations}: {:.2e} RMS from the original", difference);
            assert!(difference < tolerance, "{what}, {mode:?}: {difference:e} RMS from the original");
        }
    }
}

/// A closed unit room of six single huge patches holding what breaks form factors and rays:
/// a cube whose faces are a ten-millionth of the scene's area, a sliver triangle of aspect
/// 1e4, two coplanar quads overlapping by half, two squares meeting only at a corner, a light
/// on the ceiling 1e-5 below it, and a second light flush against the back wall, 1e-6 in
/// front of it.
fn awkward_room() -> Arc<Scene> {
    let mut b = MeshBuilder::new("awkward");
    let grey = Material::diffuse(0.6, 0.6, 0.6);
    let lamp = Material::emitter(Vec3::splat(0.5), Vec3::splat(20.0));
    let room = b.object("room");
    b.room(room, Cuboid::from_min_max(Vec3::ZERO, Vec3::ONE), 1.0, |_| grey);
    let panel = |b: &mut MeshBuilder, name: &str, min: Vec3, max: Vec3, face: BoxFace, material| {
        let object = b.object(name);
        b.polygon(object, &Cuboid::from_min_max(min, max).face_corners(face), material);
    };
    panel(
        &mut b,
        "ceiling_light",
        Vec3::new(0.4, 1.0 - 1e-5, 0.4),
        Vec3::new(0.6, 1.0 - 1e-5, 0.6),
        BoxFace::NegY,
        lamp,
    );
    panel(&mut b, "wall_light", Vec3::new(0.3, 0.3, 1e-6), Vec3::new(0.5, 0.5, 1e-6), BoxFace::PosZ, lamp);
    let side = (6e-7f32).sqrt(); // each face 1e-7 of the room's area of 6
    let tiny = b.object("tiny_cube");
    b.cuboid(tiny, Cuboid::new(Vec3::new(0.5, 0.4, 0.5), Vec3::splat(side / 2.0)), &BoxFace::ALL, None, grey);
    let sliver = b.object("sliver");
    b.polygon(sliver, &[Vec3::new(0.2, 0.6, 0.7), Vec3::new(0.7, 0.6, 0.7), Vec3::new(0.45, 0.6, 0.7 - 5e-5)], grey);
    panel(&mut b, "overlap_a", Vec3::new(0.1, 0.3, 0.1), Vec3::new(0.3, 0.3, 0.3), BoxFace::PosY, grey);
    panel(&mut b, "overlap_b", Vec3::new(0.2, 0.3, 0.1), Vec3::new(0.4, 0.3, 0.3), BoxFace::PosY, grey);
    panel(&mut b, "corner_a", Vec3::new(0.6, 0.2, 0.2), Vec3::new(0.8, 0.2, 0.4), BoxFace::PosY, grey);
    panel(&mut b, "corner_b", Vec3::new(0.8, 0.2, 0.4), Vec3::new(0.8, 0.4, 0.6), BoxFace::PosX, grey);
    Arc::new(b.build(&MeshSettings::default()).unwrap())
}

/// The awkward room solves in both modes with every invariant holding on every iteration, and:
/// undirected shooting loses exactly nothing from the closed room; directed form factors stay
/// finite where patches touch, at an edge, at a corner or a light's 1e-6 gap, so no patch
/// exceeds what any light could give it, `rho E_max / (1 - rho_max)`. (Undirected shooting
/// may: a ray that lands on a patch of 1e-7 brings it the ray's power over that area, as the
/// estimator should; here the tiny cube's faces get no ray at all.)
#[test]
fn awkward_geometry_stays_finite_and_the_closed_room_leaks_nothing() {
    let scene = awkward_room();
    let area = scene.total_area();
    let smallest = scene.patches.iter().map(|p| p.area as f64).fold(f64::INFINITY, f64::min);
    assert!(smallest < 2e-7 * area, "the tiny patches are there: {smallest}");
    let rho_max = scene.patches.iter().map(|p| p.reflectance.max_element() as f64).fold(0.0, f64::max);
    let e_max = scene.patches.iter().map(|p| p.emission.max_element() as f64).fold(0.0, f64::max);
    for settings in [undirected(20_000), directed(16)] {
        let mode = settings.mode;
        let mut solver =
            Solver::new(scene.clone(), Settings { eps: 1e-2, max_iterations: Some(3000), ..settings }).unwrap();
        assert_eq!(run_checked(&mut solver), StopReason::Converged, "{mode:?}");
        let b = solver.patch_radiosity();
        for name in ["tiny_cube", "sliver", "overlap_a", "overlap_b", "corner_a", "corner_b"] {
            let object = scene.object(scene.object_by_name(name).unwrap());
            let values: Vec<f64> = object.patch_ids().map(|p| b[p.index()].x).collect();
            println!("{mode:?} {name}: {values:.3?}");
        }
        match mode {
            Mode::Undirected => assert_eq!(solver.power().escaped, DVec3::ZERO, "rays left the closed room"),
            Mode::Directed => {
                let bound = rho_max * e_max / (1.0 - rho_max);
                for (patch, value) in scene.patches.iter().zip(b) {
                    let reflected = value.max_element() - patch.emission.max_element() as f64;
                    assert!(
                        reflected <= bound,
                        "a patch of {} reflects {reflected} > {bound}",
                        scene.object(patch.object).name
                    );
                }
            }
        }
    }
}

/// A closed grey room 1 m wide lit by a 20 cm square lamp just under its ceiling, for what
/// stands in it to be added.
fn lit_room(name: &str) -> MeshBuilder {
    let mut b = MeshBuilder::new(name);
    let grey = Material::diffuse(0.5, 0.5, 0.5);
    let room = b.object("room");
    b.room(room, Cuboid::from_min_max(Vec3::ZERO, Vec3::ONE), 0.25, |_| grey);
    let light = b.object("light");
    let lamp = Material::emitter(Vec3::splat(0.5), Vec3::splat(10.0));
    b.polygon(
        light,
        &Cuboid::from_min_max(Vec3::new(0.4, 0.99, 0.4), Vec3::new(0.6, 0.99, 0.6)).face_corners(BoxFace::NegY),
        lamp,
    );
    b
}

/// The lit room with nine small boxes floating above the floor.
fn room_with_boxes() -> Arc<Scene> {
    let mut b = lit_room("boxes");
    let boxes = b.object("boxes");
    for i in 0..3 {
        for j in 0..3 {
            let centre = Vec3::new(0.3 + 0.2 * i as f32, 0.15, 0.3 + 0.2 * j as f32);
            b.cuboid(
                boxes,
                Cuboid::new(centre, Vec3::splat(0.04)),
                &BoxFace::ALL,
                None,
                Material::diffuse(0.7, 0.6, 0.5),
            );
        }
    }
    Arc::new(b.build(&MeshSettings::default()).unwrap())
}

fn patches_where(scene: &Scene, object: &str, keep: impl Fn(&grouprad::scene::Patch) -> bool) -> Vec<PatchId> {
    let object = scene.object(scene.object_by_name(object).unwrap());
    object.patch_ids().filter(|&p| keep(scene.patch(p))).collect()
}

fn group(name: &str, patches: Vec<PatchId>) -> Group {
    Group { name: name.into(), patches }
}

/// Odd groups solve with every invariant holding, in both modes, and keep the light of the
/// ungrouped solve to 3% (with the ambient term): a group holding the light (so the source of
/// the first shot is in a group, or directed, where the group is too wide to shoot as one, is
/// its member), a group whose members all face away from the light (they get
/// nothing from its shot, exactly), and a group of one patch.
#[test]
fn odd_groups_keep_the_invariants_and_the_light() {
    let scene = room_with_boxes();
    let bvh = Arc::new(grouprad::trace::SceneBvh::build(&scene));
    let light = scene.object(scene.object_by_name("light").unwrap()).patch_ids().collect::<Vec<_>>();
    let tops = patches_where(&scene, "boxes", |p| p.normal.y > 0.9);
    let bottoms = patches_where(&scene, "boxes", |p| p.normal.y < -0.9);
    let with_light = [light.clone(), tops.clone()].concat();
    let cases: [(&str, Vec<Group>); 4] = [
        ("none", vec![]),
        ("light in a group", vec![group("lit", with_light)]),
        ("all facing away", vec![group("bottoms", bottoms.clone())]),
        ("one patch", vec![group("one", vec![tops[4]])]),
    ];
    for settings in [undirected(5000), directed(4)] {
        let mode = settings.mode;
        let mut ungrouped_total = None;
        for (what, list) in &cases {
            let groups = Groups::new(&scene, list.clone()).unwrap();
            let settings = Settings { eps: 2e-2, max_iterations: Some(5000), ..settings.clone() };
            let mut solver = Solver::with_groups(scene.clone(), bvh.clone(), settings.clone(), groups.clone()).unwrap();
            let first = solver.step().unwrap();
            // Directed, the group of the light and the box tops holds an emitter (and spans the
            // room, wider than a quarter of its mean free path): its members shoot alone, the
            // light first.
            let alone = *what == "light in a group" && mode == Mode::Directed;
            assert_eq!(
                first.shooter.to_string().starts_with("group"),
                *what == "light in a group" && !alone,
                "{what}: {first:?}"
            );
            if alone {
                assert_eq!(first.shooter, grouprad::solver::Shooter::Patch(light[0]), "{what}: {first:?}");
            }
            if *what == "all facing away" {
                let b = solver.patch_radiosity();
                assert!(bottoms.iter().all(|p| b[p.index()] == DVec3::ZERO), "{mode:?}: a bottom got the first shot");
            }
            let mut solver = Solver::with_groups(scene.clone(), bvh.clone(), settings, groups).unwrap();
            assert_eq!(run_checked(&mut solver), StopReason::Converged, "{mode:?} {what}");
            if mode == Mode::Undirected {
                assert_eq!(solver.power().escaped, DVec3::ZERO, "{what}: the closed room leaked");
            }
            let (_, total) = kept(&solver);
            let reference = *ungrouped_total.get_or_insert(total);
            println!(
                "{mode:?} {what}: {} iterations, sum B A with ambient {:.5} ({:+.3}% from ungrouped)",
                solver.iteration(),
                total,
                (total / reference - 1.0) * 100.0
            );
            assert!((total / reference - 1.0).abs() < 0.03, "{mode:?} {what}: {total} vs ungrouped {reference}");
        }
    }
}

/// An empty group and a patch in two groups are refused, naming what is wrong.
#[test]
fn an_empty_group_and_a_patch_in_two_groups_are_refused() {
    let scene = room_with_boxes();
    let tops = patches_where(&scene, "boxes", |p| p.normal.y > 0.9);
    let empty = Groups::new(&scene, vec![group("a", tops.clone()), group("nothing", vec![])]).unwrap_err();
    assert_eq!(empty.to_string(), "group 'nothing' has no patches");
    let twice = Groups::new(&scene, vec![group("a", tops.clone()), group("b", vec![tops[2]])]).unwrap_err();
    assert_eq!(
        twice.to_string(),
        format!("patch {} is in group 'a' and again in group 'b': a patch belongs to at most one group", tops[2])
    );
}

/// A scene without emitters loads with a warning and solves to zeros at once: no NaN from
/// the 0/0 of an unshot fraction or an ambient term.
#[test]
fn a_scene_without_light_solves_to_zeros_with_a_warning() {
    let mut b = MeshBuilder::new("dark");
    let room = b.object("room");
    b.room(room, Cuboid::from_min_max(Vec3::ZERO, Vec3::ONE), 0.5, |_| Material::diffuse(0.5, 0.5, 0.5));
    let scene = Arc::new(b.build(&MeshSettings::default()).unwrap());
    assert!(
        scene.warnings.iter().any(|w| w == "the scene has no emitter: every radiosity will be zero"),
        "{:?}",
        scene.warnings
    );
    for settings in [undirected(100), directed(4)] {
        let mut solver = Solver::new(scene.clone(), settings).unwrap();
        assert_eq!(run_checked(&mut solver), StopReason::Converged);
        assert_eq!(solver.iteration(), 0);
        assert_eq!(solver.unshot_fraction(), 0.0);
        assert_eq!(solver.ambient(), DVec3::ZERO);
        assert!(solver.patch_radiosity().iter().chain(&solver.vertex_radiosity()).all(|b| *b == DVec3::ZERO));
    }
}

/// A shooting group with more members than rays: most members' shares round to no ray, and
/// each keeps its unshot power for a later shot instead of losing it (the ledger, checked
/// every iteration, would be off by 0.8%).
#[test]
fn a_group_with_more_members_than_rays_loses_no_power() {
    let scene = room_with_boxes();
    let bvh = Arc::new(grouprad::trace::SceneBvh::build(&scene));
    let boxes = patches_where(&scene, "boxes", |_| true);
    let walls = patches_where(&scene, "room", |_| true);
    assert!(boxes.len() > 8 && walls.len() > 8);
    let groups = Groups::new(&scene, vec![group("boxes", boxes), group("walls", walls)]).unwrap();
    let settings = Settings { eps: 0.05, max_iterations: Some(20_000), ..undirected(8) };
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, groups).unwrap();
    assert_eq!(run_checked(&mut solver), StopReason::Converged);
    assert_eq!(solver.power().escaped, DVec3::ZERO);
}

/// A directed shot lights nothing in its own plane. Points there (the shooter's corners and
/// centre, the vertices it shares with coplanar neighbours) see its delta areas edge-on, so
/// both cosines are rounding noise; where both came out positive the near-field factor of a
/// delta area around the point read up to the whole hemisphere. Planes along the axes round to
/// exactly zero and hid it; the Cornell box's tilted red wall gave 8.3% of each shot back to
/// itself and came out 12% too red against independent renderers. Here a plane of emitting
/// patches and the furnace are turned off the axes: a shot gives its own plane nothing, and
/// the furnace keeps `Phi / (1 - rho)` to the quadrature's error, as it does upright.
#[test]
fn a_directed_shot_lights_nothing_in_its_own_plane() {
    let turn = glam::Quat::from_euler(glam::EulerRot::YXZ, 0.41, 0.29, 0.17);
    let mut b = MeshBuilder::new("tilted plane");
    let object = b.object("plane");
    let corners = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y].map(|p| turn * p);
    b.grid_max_edge(object, corners, 0.2, Material::emitter(Vec3::splat(0.5), Vec3::ONE));
    let plane = Arc::new(b.build(&MeshSettings::default()).unwrap());
    assert!(plane.patches.len() >= 25, "{} patches", plane.patches.len());
    let mut solver = Solver::new(plane, directed(36)).unwrap();
    let report = solver.step().unwrap();
    let power = solver.power();
    println!("tilted plane: a shot of {:.4} W gave the plane {:.3e} W", report.shot_power.x, power.absorbed.x * 2.0);
    assert_eq!(power.absorbed, DVec3::ZERO, "the plane took {} of a {} shot", power.absorbed * 2.0, report.shot_power);

    let upright = builtin::furnace(0.5, &MeshSettings::default()).unwrap();
    let tilted = Arc::new(transformed(&upright, |p| turn * p));
    let exact = tilted.emitted_power().x / (1.0 - 0.5);
    let mut solver = Solver::new(tilted, Settings { eps: 1e-3, ..directed(16) }).unwrap();
    assert_eq!(run_checked(&mut solver), StopReason::Converged);
    let (_, with_ambient) = kept(&solver);
    println!("tilted furnace, directed: sum B A {:.5} of exact", with_ambient / exact);
    assert!((with_ambient / exact - 1.0).abs() < 2e-3, "sum B A {with_ambient} vs {exact}");
}

/// The refined mesh of `scene` (`refine::refine` with the defaults but these).
fn refined(scene: &Scene, tolerance: f64, max_depth: u8) -> Scene {
    let bvh = grouprad::trace::SceneBvh::build(scene);
    let settings = RefineSettings { tolerance, max_depth, ..RefineSettings::default() };
    let (refined, report) = refine::refine(scene, &bvh, &settings, &MeshSettings::default()).unwrap();
    println!("{}: {report}", scene.name);
    refined
}

/// Power (first channel) the patches of `object` received, from their radiosity: `B A / rho`.
fn received(scene: &Scene, radiosity: &[DVec3], object: &str) -> f64 {
    let object = scene.object(scene.object_by_name(object).unwrap());
    object
        .patch_ids()
        .map(|p| radiosity[p.index()].x * scene.patch(p).area as f64 / scene.patch(p).reflectance.x as f64)
        .sum()
}

/// An axis-aligned rectangle `w x d` at height `y` from `(x0, z0)`.
#[derive(Clone, Copy)]
struct Rect {
    x0: f32,
    z0: f32,
    w: f32,
    d: f32,
    y: f32,
}

impl Rect {
    /// Its corners, counter-clockwise seen from above (`up`) or from below.
    fn outline(self, up: bool) -> Vec<Vec3> {
        let Rect { x0, z0, w, d, y } = self;
        let mut points = vec![
            Vec3::new(x0, y, z0 + d),
            Vec3::new(x0 + w, y, z0 + d),
            Vec3::new(x0 + w, y, z0),
            Vec3::new(x0, y, z0),
        ];
        if !up {
            points.reverse();
        }
        points
    }

    /// `f(x) dA` summed over the midpoints of an `n x m` grid of it.
    fn integrate(self, n: u32, m: u32, f: impl Fn(Vec3) -> f64) -> f64 {
        let cell = (self.w as f64 / n as f64) * (self.d as f64 / m as f64);
        let mut sum = 0.0;
        for i in 0..n {
            for k in 0..m {
                let u = (i as f32 + 0.5) / n as f32;
                let v = (k as f32 + 0.5) / m as f32;
                sum += f(Vec3::new(self.x0 + self.w * u, self.y, self.z0 + self.d * v)) * cell;
            }
        }
        sum
    }
}

fn rect(x0: f32, z0: f32, w: f32, d: f32, y: f32) -> Rect {
    Rect { x0, z0, w, d, y }
}

/// One patch under a small light a tenth of its size above its centre: its irradiance peaks at
/// the centre and falls a hundredfold to its corners, which a patch read at corners and
/// centre gets badly wrong (over 10x). Refined, the first shot's power on the plate lies within
/// 1% of the exact form factor integrated over a 400 x 400 grid.
#[test]
fn a_patch_with_a_strong_gradient_is_split_until_its_mean_is_right() {
    let mut b = MeshBuilder::new("gradient");
    let plate = b.object("plate");
    b.polygon(plate, &rect(-0.5, -0.5, 1.0, 1.0, 0.0).outline(true), Material::diffuse(0.5, 0.5, 0.5));
    let light = b.object("light");
    let outline = rect(-0.05, -0.05, 0.1, 0.1, 0.1).outline(false);
    b.polygon(light, &outline, Material::emitter(Vec3::ZERO, Vec3::ONE));
    let coarse = b.build(&MeshSettings::default()).unwrap();
    let exact = rect(-0.5, -0.5, 1.0, 1.0, 0.0).integrate(400, 400, |x| polygon_form_factor(x, Vec3::Y, &outline));
    for (scene, fine) in [(coarse.clone(), false), (refined(&coarse, 0.25, 4), true)] {
        let scene = Arc::new(scene);
        let mut solver = Solver::new(scene.clone(), directed(16)).unwrap();
        solver.step().unwrap();
        let got = received(&scene, solver.patch_radiosity(), "plate");
        println!(
            "refined {fine}: {} plate patches received {got:.6} W, exact {exact:.6}",
            scene.object(scene.object_by_name("plate").unwrap()).patch_count()
        );
        if fine {
            assert!((got / exact - 1.0).abs() < 1e-2, "refined: {got} vs {exact}");
        } else {
            assert!((got / exact - 1.0).abs() > 0.1, "the fixed mesh should be far off: {got} vs {exact}");
        }
    }
}

/// A plate half covered by a low box standing on it: on the fixed mesh the plate spreads the
/// light of its uncovered half over all of it and shines at half its radiosity. Refined, the
/// covered half is cut away along the box's edges and dropped, and the rest shines at `rho`
/// times the exact mean irradiance of the uncovered half (the form factor integrated over a
/// 200 x 400 grid; the box, 5 mm high under a light 1 m up, shades under 0.3% of it).
#[test]
fn a_half_covered_plate_shines_only_its_uncovered_half() {
    let mut b = MeshBuilder::new("half covered");
    let plate = b.object("plate");
    b.polygon(plate, &rect(-0.5, -0.5, 1.0, 1.0, 0.0).outline(true), Material::diffuse(0.5, 0.5, 0.5));
    let lid = b.object("box");
    let box_ = Cuboid::from_min_max(Vec3::new(-0.5, 0.0, -0.5), Vec3::new(0.0, 0.005, 0.5));
    b.cuboid(lid, box_, &BoxFace::NO_BOTTOM, None, Material::diffuse(0.5, 0.5, 0.5));
    let light = b.object("light");
    let outline = rect(-0.5, -0.5, 1.0, 1.0, 1.0).outline(false);
    b.polygon(light, &outline, Material::emitter(Vec3::ZERO, Vec3::ONE));
    let coarse = b.build(&MeshSettings::default()).unwrap();
    let exact_mean =
        rect(0.0, -0.5, 0.5, 1.0, 0.0).integrate(200, 400, |x| polygon_form_factor(x, Vec3::Y, &outline)) / 0.5;
    for (scene, fine) in [(coarse.clone(), false), (refined(&coarse, 0.1, 4), true)] {
        let scene = Arc::new(scene);
        let plate = scene.object(scene.object_by_name("plate").unwrap());
        let area: f64 = plate.patch_ids().map(|p| scene.patch(p).area as f64).sum();
        let mut solver = Solver::new(scene.clone(), directed(16)).unwrap();
        solver.step().unwrap();
        let b = solver.patch_radiosity();
        let mean = plate.patch_ids().map(|p| b[p.index()].x * scene.patch(p).area as f64).sum::<f64>() / area / 0.5;
        println!(
            "refined {fine}: plate area {area:.6}, mean irradiance {mean:.5}, exact over the uncovered half {exact_mean:.5}"
        );
        if fine {
            assert!((area - 0.5).abs() < 1e-5, "the covered half is dropped: area {area}");
            assert!((mean / exact_mean - 1.0).abs() < 1e-2, "refined: {mean} vs {exact_mean}");
        } else {
            assert!(
                (mean / exact_mean - 1.0).abs() > 0.3,
                "the fixed mesh should read about half: {mean} vs {exact_mean}"
            );
        }
    }
}

/// A near-black slab 1 cm above a floor (1% of its size), lit from beside it: only the first
/// centimetre or so of floor under the slab sees the light, and the slab's underside receives
/// the floor's reflected light from there and through the gap. On the fixed mesh the floor is
/// one patch whose light, spread over all of it, shines into the gap and floods the underside.
/// Refined, the underside's power lies within 7.5% of a brute-force integration of the same
/// light path: direct light on a 2.5 mm grid of the floor (16 x 16 light cells, a segment test
/// against the slab), reflected with the floor's `rho`, and the exact form factor from each
/// floor cell to the underside. The slab's `rho` of 0.01 makes every other path negligible.
/// It reads 6.5% low, and so it does with the panel cut into 64 to 4096 delta areas: what is
/// left is the floor's few receiving points per patch where the slab's shadow edge crosses
/// them at the mouth, not the panel's cut (cut 4 x 4 it read 5% low, its own error making up
/// part of theirs).
#[test]
fn light_does_not_leak_into_a_gap_one_percent_of_the_plates_wide() {
    let (floor_w, depth, slab_w, gap, top, height) = (1.25f32, 0.25f32, 1.0f32, 0.01f32, 0.02f32, 0.5f32);
    let mut b = MeshBuilder::new("gap");
    let floor = b.object("floor");
    b.polygon(floor, &rect(0.0, 0.0, floor_w, depth, 0.0).outline(true), Material::diffuse(0.5, 0.5, 0.5));
    let slab = b.object("underside");
    let underside: Vec<Vec3> = rect(0.0, 0.0, slab_w, depth, gap).outline(false);
    let [u0, u1, u2, u3] = [underside[0], underside[1], underside[2], underside[3]];
    b.grid_max_edge(slab, [u0, u1, u2, u3], gap, Material::diffuse(0.01, 0.01, 0.01));
    let rest = b.object("slab");
    let body = Cuboid::from_min_max(Vec3::new(0.0, gap, 0.0), Vec3::new(slab_w, top, depth));
    let faces = [BoxFace::PosY, BoxFace::PosX, BoxFace::NegX, BoxFace::PosZ, BoxFace::NegZ];
    b.cuboid(rest, body, &faces, None, Material::diffuse(0.01, 0.01, 0.01));
    let light = b.object("light");
    let outline = rect(slab_w, 0.0, floor_w - slab_w, depth, height).outline(false);
    b.polygon(light, &outline, Material::emitter(Vec3::ZERO, Vec3::ONE));
    let coarse = b.build(&MeshSettings::default()).unwrap();

    // The brute force: light cells' centres, a segment from a floor point to one blocked
    // where it lies over the slab's footprint at the underside's or the top's height.
    let side = 16;
    let cells: Vec<(Vec3, Vec<Vec3>)> = (0..side * side)
        .map(|c| {
            let (w, d) = ((floor_w - slab_w) / side as f32, depth / side as f32);
            let cell = rect(slab_w + w * (c % side) as f32, d * (c / side) as f32, w, d, height).outline(false);
            (cell.iter().sum::<Vec3>() / 4.0, cell)
        })
        .collect();
    let over_slab = |p: Vec3| p.x >= 0.0 && p.x <= slab_w && p.z >= 0.0 && p.z <= depth;
    let direct = |x: Vec3| -> f64 {
        cells
            .iter()
            .filter(|(c, _)| ![gap, top].iter().any(|&y| over_slab(x.lerp(*c, (y - x.y) / (c.y - x.y)))))
            .map(|(_, cell)| polygon_form_factor(x, Vec3::Y, cell))
            .sum()
    };
    let exact = rect(0.0, 0.0, floor_w, depth, 0.0)
        .integrate(500, 100, |x| 0.5 * direct(x) * polygon_form_factor(x, Vec3::Y, &underside));
    for (scene, fine) in [(coarse.clone(), false), (refined(&coarse, 0.25, 9), true)] {
        let scene = Arc::new(scene);
        let mut solver = Solver::new(scene.clone(), Settings { eps: 1e-4, ..directed(16) }).unwrap();
        assert_eq!(run_checked(&mut solver), StopReason::Converged);
        let got = received(&scene, solver.patch_radiosity(), "underside");
        let floor = scene.object(scene.object_by_name("floor").unwrap()).patch_count();
        println!("refined {fine}: {floor} floor patches, the underside received {got:.4e} W, brute force {exact:.4e}");
        if fine {
            assert!((got / exact - 1.0).abs() < 7.5e-2, "refined: {got} vs {exact}");
        } else {
            assert!(got / exact > 1.4, "the fixed mesh should flood the gap: {got} vs {exact}");
        }
    }
}

/// The floor of an open box (four walls, no lid) under a one-sided leaf is not covered: the
/// probe straight up meets the leaf's back, but slanted ones leave through the open top.
/// Refining keeps all of the plate (cut along the walls' feet); with a lid, the inside goes.
#[test]
fn an_open_box_under_a_leaf_keeps_its_floor_and_a_closed_one_does_not() {
    for lid in [false, true] {
        let mut b = MeshBuilder::new("open box");
        let plate = b.object("plate");
        b.polygon(plate, &rect(-0.5, -0.5, 1.0, 1.0, 0.0).outline(true), Material::diffuse(0.5, 0.5, 0.5));
        let walls = b.object("box");
        let body = Cuboid::from_min_max(Vec3::new(-0.25, 0.0, -0.25), Vec3::new(0.25, 0.1, 0.25));
        let faces: &[BoxFace] =
            if lid { &BoxFace::NO_BOTTOM } else { &[BoxFace::PosX, BoxFace::NegX, BoxFace::PosZ, BoxFace::NegZ] };
        b.cuboid(walls, body, faces, None, Material::diffuse(0.5, 0.5, 0.5));
        let leaf = b.object("leaf");
        b.polygon(leaf, &rect(-0.05, -0.05, 0.1, 0.1, 0.5).outline(true), Material::diffuse(0.5, 0.5, 0.5));
        let light = b.object("light");
        b.polygon(light, &rect(-0.5, -0.5, 1.0, 1.0, 1.0).outline(false), Material::emitter(Vec3::ZERO, Vec3::ONE));
        let scene = refined(&b.build(&MeshSettings::default()).unwrap(), 0.25, 4);
        let plate = scene.object(scene.object_by_name("plate").unwrap());
        let area: f64 = plate.patch_ids().map(|p| scene.patch(p).area as f64).sum();
        let expected = if lid { 0.75 } else { 1.0 };
        assert!((area - expected).abs() < 1e-5, "lid {lid}: plate area {area}, not {expected}");
    }
}

/// A gap that the direct light hardly enters: a slab 2 cm above a floor, lit from beside it.
/// The floor beside the slab reflects light in at the mouth, and the slab's underside and the
/// floor under it pass it back and forth. The floor beside the slab is lit in a ramp, darkest
/// at the mouth in the slab's shadow; refined where the light curves only, the ramp's pieces
/// are left whole and pour their mean, brighter than their end at the mouth, into the gap: the
/// floor under the slab reads 7% too much. Refined by default, which also splits a ramp that a
/// surface standing clear of it looks at from close by (the slab, beside the floor's pieces at
/// the mouth), it reads within 2.5%, and so it does refined wherever the light spreads.
/// Measured against the same scene on a uniform 5 mm mesh (what the meshes converge to), every
/// mesh solved by the gathered discrete solution.
#[test]
fn light_reflected_into_a_gap_needs_the_ramp_at_its_mouth_split() {
    use grouprad::analysis::discrete::{self, GatherMethod};
    let (gap, slab_w, floor_w, depth) = (0.02f32, 0.2f32, 0.5f32, 0.1f32);
    // `cell`: the floor and the underside in squares this size (the light and the slab's
    // outside as they are); `None`, the floors one patch each and the underside 4 cm patches.
    let build = |cell: Option<f32>| {
        let mut b = MeshBuilder::new("reflected gap");
        let grey = Material::diffuse(0.6, 0.6, 0.6);
        let plate = |b: &mut MeshBuilder, name: &str, outline: Vec<Vec3>, coarse: Option<f32>| {
            let object = b.object(name);
            match cell.or(coarse) {
                Some(edge) => b.grid_max_edge(object, [outline[0], outline[1], outline[2], outline[3]], edge, grey),
                None => b.polygon(object, &outline, grey),
            }
        };
        plate(&mut b, "gap floor", rect(0.0, 0.0, slab_w, depth, 0.0).outline(true), None);
        plate(&mut b, "floor", rect(slab_w, 0.0, floor_w - slab_w, depth, 0.0).outline(true), None);
        plate(&mut b, "underside", rect(0.0, 0.0, slab_w, depth, gap).outline(false), Some(0.04));
        let rest = b.object("slab");
        let body = Cuboid::from_min_max(Vec3::new(0.0, gap, 0.0), Vec3::new(slab_w, 2.0 * gap, depth));
        b.cuboid(rest, body, &[BoxFace::PosY, BoxFace::PosX, BoxFace::NegX, BoxFace::PosZ, BoxFace::NegZ], None, grey);
        let light = b.object("light");
        b.polygon(light, &rect(0.3, 0.0, 0.2, depth, 0.3).outline(false), Material::emitter(Vec3::ZERO, Vec3::ONE));
        b.build(&MeshSettings::default()).unwrap()
    };
    let method = GatherMethod { rays_per_patch: 4096, direct_points: 16, emitter_cells: 64, seed: 7 };
    let gap_floor = |scene: &Scene| {
        let bvh = grouprad::trace::SceneBvh::build(scene);
        received(scene, &discrete::solve(scene, &bvh, &method).radiosity, "gap floor")
    };
    let coarse = build(None);
    let truth = gap_floor(&build(Some(0.005)));
    let bvh = grouprad::trace::SceneBvh::build(&coarse);
    let mut read = Vec::new();
    let curves_only = RefineSettings { near_spread: None, ..RefineSettings::default() };
    let everywhere = RefineSettings { spread: Some(0.5), ..curves_only };
    for settings in [curves_only, RefineSettings::default(), everywhere] {
        let (scene, report) = refine::refine(&coarse, &bvh, &settings, &MeshSettings::default()).unwrap();
        let got = gap_floor(&scene);
        println!("{settings:?}: {report}; the gap floor received {got:.4e} W, the 5 mm mesh {truth:.4e} W");
        read.push((got / truth, scene.patches.len()));
    }
    let [(curves_only, _), (default, default_patches), (everywhere, everywhere_patches)] = read[..] else {
        unreachable!()
    };
    assert!(curves_only > 1.05, "refined where the light curves only, the gap floor reads too much: {curves_only}");
    assert!((default - 1.0).abs() < 0.025, "refined by default: {default} of the 5 mm mesh's");
    assert!((everywhere - 1.0).abs() < 0.025, "refined wherever the light spreads: {everywhere} of the 5 mm mesh's");
    assert!(default_patches < everywhere_patches, "the default splits only the ramp the gap sees");
}

/// The lit room whose floor holds a keyboard: a grid of bright keys with gaps of 4 mm between
/// them, where light bounces from key to key before it leaves.
fn room_with_keys() -> Arc<Scene> {
    let mut b = lit_room("keys");
    let keys = b.object("keys");
    for i in 0..8 {
        for j in 0..8 {
            let centre = Vec3::new(0.34 + 0.044 * i as f32, 0.02, 0.34 + 0.044 * j as f32);
            let faces = [BoxFace::PosY, BoxFace::PosX, BoxFace::NegX, BoxFace::PosZ, BoxFace::NegZ];
            b.cuboid(keys, Cuboid::new(centre, Vec3::splat(0.02)), &faces, None, Material::diffuse(0.9, 0.9, 0.9));
        }
    }
    Arc::new(b.build(&MeshSettings::default()).unwrap())
}

/// What a pass by power leaves unshot is not where the ambient term spreads it, evenly: it is
/// held in the gaps between keys, whose light it is. Ended at 1% unshot and left to the ambient
/// term, a pass reads the keys a quarter dark against the same pass (the same seed, the same
/// shots) taken on to 10^-6. Closed by sweeps, it leaves less than one ray's worth unshot, its
/// ledger balanced channel by channel, and over four seeds reads the keys within 0.5% of the
/// deep passes (the sweeps' and the deep passes' own noise, seed by seed, is up to 0.7%).
#[test]
fn a_pass_by_power_closed_by_sweeps_keeps_the_light_between_the_keys() {
    let scene = room_with_keys();
    let rays = Settings::by_power().rays_per_shot as f64;
    let (mut truth, mut swept, mut left) = (0.0, 0.0, 0.0);
    for seed in 1..=4 {
        let by_power = |eps: f64| Settings { eps, seed, ..Settings::by_power() };
        let mut deep = Solver::new(scene.clone(), by_power(1e-6)).unwrap();
        assert_eq!(run_checked(&mut deep), StopReason::Converged);
        truth += received(&scene, deep.patch_radiosity(), "keys");
        let mut closed = Solver::new(scene.clone(), by_power(1e-2)).unwrap();
        let (mut sweeps, mut before) = (0, 1.0);
        closed.run(|solver, report| {
            // A sweep begins only once the pass has reached eps.
            if report.shooter == Shooter::Sweep {
                sweeps += 1;
                assert!(before <= 1e-2, "a sweep at {before} unshot");
            }
            before = report.unshot_fraction;
            assert!(solver.power().imbalance() < 1e-12, "{:?}", solver.power());
            ControlFlow::Continue(())
        });
        assert!(sweeps > 0 && closed.unshot_fraction() <= 1.0 / rays, "{} left unshot", closed.unshot_fraction());
        swept += received(&scene, closed.patch_radiosity(), "keys");
        // The same pass left to the ambient term: as it stood when its first sweep began.
        let mut stopped = Solver::new(scene.clone(), by_power(1e-2)).unwrap();
        stopped.run(
            |solver, _| {
                if solver.unshot_fraction() <= 1e-2 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
            },
        );
        left += received(&scene, &Solution::of(&stopped).patch_radiosity_with_ambient(&scene), "keys");
        println!("seed {seed}: {sweeps} sweeps; the keys so far {:.4} of the deep passes", swept / truth);
    }
    println!(
        "keys: closed by sweeps {:.4} of the deep passes, left to the ambient term {:.4}",
        swept / truth,
        left / truth
    );
    assert!(left / truth < 0.9, "the ambient term should leave the keys dark: {}", left / truth);
    assert!((swept / truth - 1.0).abs() < 5e-3, "closed by sweeps: {} of the deep passes", swept / truth);
}

/// The desk's keyboard front, a strip 2 cm high facing the monitor, sees the panel above over
/// the casing: the near half of the panel is hidden by it. Cut 2 x 2, as its later shots are,
/// the panel's shot finds both delta areas the strip faces behind the casing, and the strip
/// gets no direct light at all; cut into the default emitter delta areas, its direct light is
/// within 5% of a brute-force integration (the panel in 48 x 48 cells, each seen or hidden
/// from 40 x 8 points of the strip, by the exact form factor of the cells seen). It reads 4.1%
/// low; what is left is the strip's five receiving points across the casing's shadow edge, not
/// the panel's cut: with 1024 delta areas it reads 1.2% low, with 4096 2.5% high.
#[test]
fn the_panels_shot_lights_the_keyboard_front_past_the_casing() {
    let scene = Arc::new(builtin::desk(&MeshSettings::default()).unwrap());
    let bvh = Arc::new(grouprad::trace::SceneBvh::build(&scene));
    let keyboard = scene.object(scene.object_by_name("keyboard").unwrap());
    let front = keyboard
        .patch_ids()
        .find(|&p| scene.patch(p).normal.z < -0.9 && scene.patch(p).area > 1e-3)
        .expect("the keyboard has a front");
    let light = scene.emitters().next().unwrap();
    let panel: Vec<Vec3> = scene.corner_positions(light).collect();
    let emission = scene.patch(light).emission.x as f64;
    let cells = 48;
    let cell = |i: usize, k: usize| -> Vec<Vec3> {
        let at = |u: f32, v: f32| {
            let (a, b) = (panel[0].lerp(panel[1], u), panel[3].lerp(panel[2], u));
            a.lerp(b, v)
        };
        let (u0, u1) = (i as f32 / cells as f32, (i + 1) as f32 / cells as f32);
        let (v0, v1) = (k as f32 / cells as f32, (k + 1) as f32 / cells as f32);
        vec![at(u0, v0), at(u1, v0), at(u1, v1), at(u0, v1)]
    };
    let strip: Vec<Vec3> = scene.corner_positions(front).collect();
    let normal = scene.patch(front).normal;
    let (along, up) = (40, 8);
    let mut exact = 0.0;
    for a in 0..along {
        for b in 0..up {
            let (u, v) = ((a as f32 + 0.5) / along as f32, (b as f32 + 0.5) / up as f32);
            let x = strip[0].lerp(strip[1], u).lerp(strip[3].lerp(strip[2], u), v);
            for i in 0..cells {
                for k in 0..cells {
                    let c = cell(i, k);
                    let centre = c.iter().copied().sum::<Vec3>() / 4.0;
                    if !bvh.occluded_leaving_any(centre, x, |p| p == light) {
                        exact += polygon_form_factor(x, normal, &c);
                    }
                }
            }
        }
    }
    let exact = emission * exact / (along * up) as f64 * scene.patch(front).area as f64;
    for (emitter_delta_areas, tolerance) in [(Some(4), None), (Settings::preview().emitter_delta_areas, Some(0.05))] {
        let settings = Settings { emitter_delta_areas, max_iterations: Some(1), ..directed(4) };
        let mut solver = Solver::with_bvh(scene.clone(), bvh.clone(), settings).unwrap();
        solver.step().unwrap();
        let rho = scene.patch(front).reflectance.x as f64;
        let got = solver.patch_radiosity()[front.index()].x * scene.patch(front).area as f64 / rho;
        println!(
            "{emitter_delta_areas:?} emitter delta areas: the keyboard front got {got:.4e} W, brute force {exact:.4e} W"
        );
        match tolerance {
            None => assert_eq!(got, 0.0, "2 x 2, the casing hides the delta areas the front faces"),
            Some(t) => assert!((got / exact - 1.0).abs() < t, "{got} vs {exact}"),
        }
    }
}
