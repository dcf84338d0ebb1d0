//! Grouping in undirected shooting: the energy a group hands out, the three weightings, group
//! shooting, determinism, and the groups file.

use std::sync::Arc;

use glam::{DVec3, Vec3};
use grouprad::sampling::polygon_form_factor;
use grouprad::scene::{Material, MeshBuilder, MeshSettings, PatchId, Scene, builtin};
use grouprad::solver::{Group, GroupError, Groups, Mode, Settings, Shooter, Solver, Threshold, Weighting};
use grouprad::trace::SceneBvh;

const RHO: f32 = 0.5;

/// A square lamp facing down at height 2 over two 0.2 m squares facing up, one at height 1 and
/// one at 0.5 right under it: seen from the lamp the lower is hidden by the upper (the paper's
/// figure 2).
fn stacked() -> Arc<Scene> {
    let mut b = MeshBuilder::new("stacked");
    let lamp = b.object("lamp");
    let s = 0.5;
    b.polygon(
        lamp,
        &[Vec3::new(-s, 2.0, -s), Vec3::new(s, 2.0, -s), Vec3::new(s, 2.0, s), Vec3::new(-s, 2.0, s)],
        Material::emitter(Vec3::ZERO, Vec3::ONE),
    );
    let quads = b.object("quads");
    let q = 0.1;
    for y in [1.0, 0.5] {
        b.polygon(
            quads,
            &[Vec3::new(-q, y, -q), Vec3::new(-q, y, q), Vec3::new(q, y, q), Vec3::new(q, y, -q)],
            Material::diffuse(RHO, RHO, RHO),
        );
    }
    Arc::new(b.build(&MeshSettings::default()).unwrap())
}

fn grouped_settings(weighting: Weighting) -> Settings {
    let mut s = Settings { mode: Mode::Undirected, rays_per_shot: 200_000, seed: 5, ..Settings::preview() };
    s.grouping.weighting = weighting;
    s.grouping.adaptive = false;
    s
}

/// One shot from the lamp; per quad, the power that went to its unshot and displayed radiosity.
fn first_shot(weighting: Weighting, grouped: bool) -> (Vec<(f64, f64)>, Solver) {
    let scene = stacked();
    let groups = if grouped { Groups::by_object(&scene) } else { Groups::none(&scene) };
    let bvh = Arc::new(SceneBvh::build(&scene));
    let mut solver = Solver::with_groups(scene.clone(), bvh, grouped_settings(weighting), groups).unwrap();
    let report = solver.step().unwrap();
    assert_eq!(report.shooter, Shooter::Patch(PatchId(0)));
    if grouped {
        assert_eq!((report.active_groups, report.grouped_patches), (1, 2));
    }
    let per_quad = [1, 2]
        .iter()
        .map(|&p| {
            let area = scene.patch(PatchId(p)).area as f64;
            let unshot = solver.patch_unshot()[p as usize].x * area / RHO as f64;
            let display = solver.patch_radiosity()[p as usize].x * area / RHO as f64;
            (unshot, display)
        })
        .collect();
    (per_quad, solver)
}

#[test]
fn a_group_hands_out_exactly_the_energy_its_rays_brought() {
    // The same seed traces the same rays with or without the group: what the two quads got
    // ungrouped is what the group got.
    let (alone, _) = first_shot(Weighting::Sum, false);
    let brought: f64 = alone.iter().map(|(u, _)| u).sum();
    assert!(brought > 0.0);
    for weighting in [Weighting::Sum, Weighting::Visible, Weighting::Paper] {
        let (shares, solver) = first_shot(weighting, true);
        let unshot: f64 = shares.iter().map(|(u, _)| u).sum();
        let display: f64 = shares.iter().map(|(_, d)| d).sum();
        assert!((unshot / brought - 1.0).abs() < 1e-12, "{weighting:?}: unshot {unshot} vs {brought}");
        assert!(solver.power().imbalance().abs() < 1e-12);
        if weighting == Weighting::Paper {
            // Displayed with the silhouette's solid angle, which is half the sum here.
            assert!(display > unshot * 1.9, "paper: displayed {display} vs unshot {unshot}");
        } else {
            assert!((display / unshot - 1.0).abs() < 1e-12, "{weighting:?}: displayed {display} vs {unshot}");
        }
    }
}

#[test]
fn the_hidden_member_gets_nothing_under_visible_and_its_share_under_sum_and_paper() {
    let (visible, _) = first_shot(Weighting::Visible, true);
    assert!(visible[0].0 > 0.0);
    assert_eq!(visible[1], (0.0, 0.0), "the hidden quad received under visible");
    for weighting in [Weighting::Sum, Weighting::Paper] {
        let (shares, _) = first_shot(weighting, true);
        // One distance and direction for the whole group (the paper's assumption), equal areas
        // facing the same way: equal shares, the hidden quad's included.
        let ratio = shares[1].0 / shares[0].0;
        assert!((ratio - 1.0).abs() < 1e-12, "{weighting:?}: lower/upper share {ratio}");
    }
}

#[test]
fn adaptive_grouping_frees_members_that_would_get_many_rays() {
    let scene = stacked();
    let bvh = Arc::new(SceneBvh::build(&scene));
    // Each quad subtends about 0.04 sr from the lamp: 200 000 rays put about 1000 on each
    // (R w cos / pi with cos = 1 at the centre, less off it).
    for (hits, grouped) in [(10.0, 0), (1e5, 2)] {
        let mut settings = grouped_settings(Weighting::Visible);
        settings.grouping.adaptive = true;
        settings.grouping.threshold = Threshold::ExpectedHits(hits);
        let mut solver = Solver::with_groups(scene.clone(), bvh.clone(), settings, Groups::by_object(&scene)).unwrap();
        assert_eq!(solver.step().unwrap().grouped_patches, grouped, "threshold {hits} hits");
    }
    // A source within a few group radii dissolves the group.
    let mut settings = grouped_settings(Weighting::Visible);
    settings.grouping.dissolve_radii = 10.0;
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, Groups::by_object(&scene)).unwrap();
    let report = solver.step().unwrap();
    assert_eq!((report.active_groups, report.grouped_patches), (0, 0));
}

#[test]
fn a_group_shoots_as_one_with_its_members_power() {
    let scene = Arc::new(builtin::desk(&MeshSettings::default()).unwrap());
    let keyboard = scene.object(scene.object_by_name("keyboard").unwrap());
    let groups =
        Groups::new(&scene, vec![Group { name: "keyboard".into(), patches: keyboard.patch_ids().collect() }]).unwrap();
    let bvh = Arc::new(SceneBvh::build(&scene));
    let settings =
        Settings { mode: Mode::Undirected, rays_per_shot: 20_000, max_iterations: Some(40), ..Settings::preview() };
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, groups).unwrap();
    let mut group_shots = 0;
    solver.run(|s, report| {
        assert!(report.power.imbalance().abs() < 1e-12);
        if report.shooter == Shooter::Group(grouprad::solver::GroupId(0)) {
            group_shots += 1;
            // Every member's unshot power was spent in the shot.
            assert!(
                keyboard.patch_ids().all(|p| s.patch_unshot()[p.index()] == DVec3::ZERO || report.changed.contains(&p))
            );
            assert_eq!(report.rays, 20_000);
        }
        std::ops::ControlFlow::Continue(())
    });
    assert!(group_shots >= 1, "the keyboard never shot");
}

#[test]
fn grouped_runs_are_the_same_on_one_and_two_threads() {
    let scene = Arc::new(builtin::desk(&MeshSettings::default()).unwrap());
    let bvh = Arc::new(SceneBvh::build(&scene));
    for weighting in [Weighting::Sum, Weighting::Paper, Weighting::Visible] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut settings = Settings {
                    mode: Mode::Undirected,
                    rays_per_shot: 20_000,
                    max_iterations: Some(10),
                    ..Settings::preview()
                };
                settings.grouping.weighting = weighting;
                // Traced hits traces its shares; the weightings share under expected hits.
                if weighting != Weighting::Visible {
                    settings.grouping.threshold = Threshold::ExpectedHits(grouprad::solver::grouping::EXPECTED_HITS);
                }
                let mut solver =
                    Solver::with_groups(scene.clone(), bvh.clone(), settings, Groups::by_object(&scene)).unwrap();
                solver.run(|_, _| std::ops::ControlFlow::Continue(()));
                solver.patch_radiosity().iter().map(|v| v.to_array().map(f64::to_bits)).collect::<Vec<_>>()
            })
        };
        assert!(run(1) == run(2), "{weighting:?}: thread count changed the result");
    }
}

#[test]
fn groups_are_checked_and_the_file_round_trips() {
    let scene = stacked();
    let two = vec![
        Group { name: "a".into(), patches: vec![PatchId(1)] },
        Group { name: "b".into(), patches: vec![PatchId(2), PatchId(1)] },
    ];
    assert_eq!(
        Groups::new(&scene, two).unwrap_err().to_string(),
        "patch 1 is in group 'a' and again in group 'b': a patch belongs to at most one group"
    );
    let unknown = vec![Group { name: "far".into(), patches: vec![PatchId(7)] }];
    assert_eq!(
        Groups::new(&scene, unknown).unwrap_err().to_string(),
        "group 'far' names patch 7, but the scene has 3 patches (0 to 2)"
    );
    let empty = vec![Group { name: "none".into(), patches: vec![] }];
    assert!(matches!(Groups::new(&scene, empty), Err(GroupError::Empty { .. })));

    let dir = crate::common::scratch("groups");
    let path = dir.join("g.json");
    let groups = Groups::by_object(&scene);
    groups.save(&path, &scene).unwrap();
    assert_eq!(Groups::load(&path, &scene).unwrap(), groups);
    // A file made for another scene is refused.
    let other = Arc::new(builtin::furnace(0.5, &MeshSettings::default()).unwrap());
    let refused = Groups::load(&path, &other).unwrap_err().to_string();
    assert!(refused.contains("made for scene 'stacked' with 3 patches, not 'furnace-0.5' with 150"), "{refused}");
    std::fs::write(&path, "{not json").unwrap();
    assert!(Groups::load(&path, &scene).unwrap_err().to_string().contains("not a groups file"));
}

#[test]
fn directed_receiving_traces_q_rays_per_delta_area_per_group() {
    // Every receiving vertex and centre of the stacked quads is grouped: the shot traces exactly
    // q rays per delta area for the one active group, and nothing else.
    let scene = stacked();
    let bvh = Arc::new(SceneBvh::build(&scene));
    for q in [1u32, 3] {
        // Every shot, the lamp's included, in 16 delta areas.
        let mut settings =
            Settings { mode: Mode::Directed, delta_areas: 16, emitter_delta_areas: None, ..Settings::preview() };
        settings.grouping.threshold = Threshold::SolidAngle(1.0);
        settings.grouping.group_rays = q;
        let mut solver = Solver::with_groups(scene.clone(), bvh.clone(), settings, Groups::by_object(&scene)).unwrap();
        let report = solver.step().unwrap();
        assert_eq!(report.active_groups, 1);
        assert_eq!(report.rays, 16 * q as u64);
        // The upper quad sees the lamp; its vertices got the unoccluded factor times V = 1.
        let upper = scene.patch(PatchId(1)).vertices()[0];
        assert!(solver.vertex_radiosity()[upper.index()].x > 0.0);
    }
    // Expected hits mean nothing to directed shooting.
    let settings = Settings { mode: Mode::Directed, ..Settings::preview() };
    let error = Solver::with_groups(scene.clone(), bvh, settings, Groups::by_object(&scene)).err().unwrap();
    assert!(error.to_string().contains("give directed grouping a solid angle"), "{error}");
}

#[test]
fn automatic_grouping_finds_the_keyboard_and_the_monitor_casing() {
    let scene = builtin::desk(&MeshSettings::default()).unwrap();
    let groups = Groups::automatic(&scene, &grouprad::solver::grouping::groups::AutoGrouping::default());
    let names: Vec<&str> = groups.groups().iter().map(|g| g.name.as_str()).collect();
    assert_eq!(names.len(), 2, "{names:?}");
    for (name, at_least) in [("keyboard", 490), ("monitor_casing", 588)] {
        let group = groups.groups().iter().find(|g| g.name == name).unwrap_or_else(|| panic!("no {name} in {names:?}"));
        let object = scene.object(scene.object_by_name(name).unwrap());
        assert!(group.patches.iter().all(|p| object.patches.contains(&p.0)), "{name} strays from its object");
        assert!(group.patches.len() >= at_least, "{name}: {} patches", group.patches.len());
    }
    // The Cornell box has no small patches: nothing to group.
    assert!(Groups::automatic(&builtin::cornell(&MeshSettings::default()).unwrap(), &Default::default()).is_empty());
}

/// Bounding a group's size splits groups and drops no patch: the same small patches are
/// grouped, each group within the bound and within one object.
#[test]
fn automatic_groups_are_split_to_the_bound_and_keep_every_patch() {
    use grouprad::solver::grouping::groups::AutoGrouping;
    let scene = builtin::plant(5_000, &MeshSettings::default()).unwrap();
    let grouped = |max_members| {
        let groups = Groups::automatic(&scene, &AutoGrouping { max_members, ..AutoGrouping::default() });
        let mut patches: Vec<PatchId> = groups.groups().iter().flat_map(|g| g.patches.clone()).collect();
        patches.sort_unstable();
        (groups, patches)
    };
    let (unbounded, all) = grouped(usize::MAX);
    // Unbounded, the 10 000 leaf halves are one group.
    assert_eq!(unbounded.groups().iter().map(|g| g.patches.len()).max(), Some(10_000));
    for bound in [1024, 64] {
        let (groups, patches) = grouped(bound);
        assert_eq!(patches, all, "bound {bound} changed which patches are grouped");
        for g in groups.groups() {
            assert!(g.patches.len() <= bound, "{}: {} members over {bound}", g.name, g.patches.len());
            let object = scene.patch(g.patches[0]).object;
            assert!(g.patches.iter().all(|&p| scene.patch(p).object == object), "{} crosses objects", g.name);
        }
    }
    // The default bound: the plant's leaves in 16 groups of 625.
    let (groups, _) = grouped(AutoGrouping::default().max_members);
    let leaves: Vec<usize> =
        groups.groups().iter().filter(|g| g.name.starts_with("leaves")).map(|g| g.patches.len()).collect();
    assert_eq!(leaves, vec![625; 16]);
}

#[test]
fn a_near_source_takes_a_finer_cut_of_the_hierarchy() {
    // A strip of 64 small quads 2 m long in one group, and a small lamp just above one end:
    // the whole strip is too near to act as one, but its far parts, small for their distance,
    // still do; the quads right under the lamp fall apart into patches.
    let mut b = MeshBuilder::new("strip");
    let lamp = b.object("lamp");
    let (x, y) = (0.0, 0.2);
    b.polygon(
        lamp,
        &[
            Vec3::new(x - 0.05, y, -0.05),
            Vec3::new(x + 0.05, y, -0.05),
            Vec3::new(x + 0.05, y, 0.05),
            Vec3::new(x - 0.05, y, 0.05),
        ],
        Material::emitter(Vec3::ZERO, Vec3::ONE),
    );
    let strip = b.object("strip");
    b.grid(
        strip,
        [
            Vec3::new(0.0, 0.0, -0.015),
            Vec3::new(0.0, 0.0, 0.015),
            Vec3::new(2.0, 0.0, 0.015),
            Vec3::new(2.0, 0.0, -0.015),
        ],
        1,
        64,
        Material::diffuse(RHO, RHO, RHO),
    );
    let scene = Arc::new(b.build(&MeshSettings::default()).unwrap());
    assert!(scene.patches[1].normal.y > 0.99);
    let bvh = Arc::new(SceneBvh::build(&scene));
    let mut settings = grouped_settings(Weighting::Sum);
    settings.rays_per_shot = 1000;
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, Groups::by_object(&scene)).unwrap();
    let report = solver.step().unwrap();
    assert!(report.active_groups >= 2, "{} active groups", report.active_groups);
    assert!(report.grouped_patches > 32 && report.grouped_patches < 64, "{} grouped", report.grouped_patches);
}

/// The `furnace` (uniform reflectance `rho`) with a 10 cm cube of 24 patches floating inside.
fn furnace_with_cube(rho: f32) -> Arc<Scene> {
    let mut b = MeshBuilder::new("furnace-cube");
    let grey = Material::diffuse(rho, rho, rho);
    let room = b.object("box");
    let cell = 0.2f32;
    for face in grouprad::scene::mesh::BoxFace::ALL {
        let [a, bb, c, d] = grouprad::scene::mesh::Cuboid::from_min_max(Vec3::ZERO, Vec3::ONE).face_corners(face);
        let corners = [a, d, c, bb];
        for j in 0..5u32 {
            for i in 0..5u32 {
                let point = |i: u32, j: u32| {
                    corners[0]
                        .lerp(corners[1], i as f32 * cell)
                        .lerp(corners[3].lerp(corners[2], i as f32 * cell), j as f32 * cell)
                };
                let light = face == grouprad::scene::mesh::BoxFace::PosY && i == 2 && j == 2;
                let m =
                    if light { Material::emitter(Vec3::splat(rho), Vec3::splat(1.0 / (cell * cell))) } else { grey };
                b.polygon(room, &[point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)], m);
            }
        }
    }
    let cube = b.object("cube");
    let shape = grouprad::scene::mesh::Cuboid::new(Vec3::new(0.5, 0.35, 0.5), Vec3::splat(0.05));
    b.cuboid(cube, shape, &grouprad::scene::mesh::BoxFace::ALL, Some(0.05), grey);
    Arc::new(b.build(&MeshSettings::default()).unwrap())
}

#[test]
fn directed_group_shooting_keeps_the_furnace_answer() {
    let rho = 0.5f32;
    let scene = furnace_with_cube(rho);
    let cube = scene.object(scene.object_by_name("cube").unwrap());
    assert_eq!(cube.patch_count(), 24);
    let groups = Groups::new(&scene, vec![Group { name: "cube".into(), patches: cube.patch_ids().collect() }]).unwrap();
    let bvh = Arc::new(SceneBvh::build(&scene));
    let exact = 1.0 / (1.0 - rho as f64);
    for grouped in [false, true] {
        let mut settings = Settings { mode: Mode::Directed, delta_areas: 4, eps: 1e-3, ..Settings::preview() };
        settings.grouping.threshold = Threshold::SolidAngle(1.0);
        let groups = if grouped { groups.clone() } else { Groups::none(&scene) };
        let mut solver = Solver::with_groups(scene.clone(), bvh.clone(), settings, groups).unwrap();
        let mut group_shots = 0;
        solver.run(|_, report| {
            group_shots += matches!(report.shooter, Shooter::Group(_)) as u32;
            std::ops::ControlFlow::Continue(())
        });
        let kept: f64 = scene.patches.iter().zip(solver.patch_radiosity()).map(|(p, b)| b.x * p.area as f64).sum();
        println!(
            "grouped {grouped}: sum B A {kept:.5} (exact {exact}), {} iterations, {} group shots, {} rays",
            solver.iteration(),
            group_shots,
            solver.rays_traced()
        );
        assert_eq!(group_shots > 0, grouped);
        // The furnace's 1% (eps leaves 0.05% unshot); the group's 12 source points stand for
        // its faces at 9 or more cube radii from the walls, off by about (r_g / r)^2 = 1% at
        // worst on the nearest wall and less on average.
        assert!((kept / exact - 1.0).abs() < 0.01, "grouped {grouped}: sum B A {kept}");
    }
}

/// A directed solve of `scene` to 1% unshot in `groups` (none: ungrouped): who shot, and the
/// share of the emitted power the shots' form factors missed. In a closed room that is the
/// quadrature's error and whatever was sent where nothing receives it; it is spread over the
/// receivers (`redistributed`), and nothing is booked as escaped.
fn directed_shots(scene: &Arc<Scene>, groups: Groups) -> (Vec<Shooter>, f64) {
    let bvh = Arc::new(SceneBvh::build(scene));
    let mut settings = Settings { mode: Mode::Directed, delta_areas: 4, eps: 1e-2, ..Settings::preview() };
    settings.grouping.threshold = Threshold::SolidAngle(1.0);
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, groups).unwrap();
    let mut shots = Vec::new();
    solver.run(|_, report| {
        shots.push(report.shooter);
        std::ops::ControlFlow::Continue(())
    });
    let power = solver.power();
    println!("{} shots, {power:?}", shots.len());
    assert_eq!(power.escaped, DVec3::ZERO, "the closed room leaked");
    (shots, power.redistributed.x / power.emitted.x)
}

/// Every object a group: the furnace's walls, one group facing its centre, wrap what they
/// light, and points around the group would stand outside the room. Directed, such a group
/// shoots member by member: its shots miss no more than the quadrature misses ungrouped, and
/// the cube, which faces out, still shoots as one.
#[test]
fn a_group_that_wraps_the_room_shoots_member_by_member() {
    let scene = furnace_with_cube(0.5);
    let groups = Groups::by_object(&scene);
    let walls = groups.of(PatchId(0)).unwrap();
    let cube = groups.of(scene.object(scene.object_by_name("cube").unwrap()).patch_ids().next().unwrap()).unwrap();
    assert!(
        groups.shape(walls).wraps() && !groups.shape(cube).wraps(),
        "{:?} {:?}",
        groups.shape(walls),
        groups.shape(cube)
    );
    let (_, ungrouped) = directed_shots(&scene, Groups::none(&scene));
    let (shots, grouped) = directed_shots(&scene, groups);
    assert!(!shots.contains(&Shooter::Group(walls)), "the walls shot as one");
    assert!(shots.contains(&Shooter::Group(cube)), "the cube did not shoot as one");
    assert!(
        (grouped - ungrouped).abs() < 0.005,
        "missed {ungrouped} of the emitted power ungrouped, {grouped} grouped"
    );
}

/// The furnace's floor as a group: flat, open, but as wide as the room. Shot as one, its
/// points would stand at its edges and light the walls beside them as sources of the whole
/// floor's silhouette, missing most of what it sends; its members shoot alone.
#[test]
fn a_group_as_wide_as_the_room_shoots_member_by_member() {
    let scene = furnace_with_cube(0.5);
    let floor: Vec<PatchId> =
        scene.patch_ids().filter(|&p| scene.patch(p).normal.y > 0.9 && scene.patch(p).centroid.y < 1e-3).collect();
    assert_eq!(floor.len(), 25);
    let groups = Groups::new(&scene, vec![Group { name: "floor".into(), patches: floor }]).unwrap();
    let (_, ungrouped) = directed_shots(&scene, Groups::none(&scene));
    let (shots, grouped) = directed_shots(&scene, groups);
    assert!(!shots.iter().any(|s| matches!(s, Shooter::Group(_))), "the floor shot as one");
    assert!(
        (grouped - ungrouped).abs() < 0.005,
        "missed {ungrouped} of the emitted power ungrouped, {grouped} grouped"
    );
}

#[test]
fn light_bounces_between_the_members_of_a_directed_group() {
    // A small lamp above quad A; quad B leans over A's edge facing down towards it, so no
    // direct light reaches B's front: whatever B gets came from A, through the group's own pass.
    let mut b = MeshBuilder::new("bounce");
    let lamp = b.object("lamp");
    let l = 0.05;
    b.polygon(
        lamp,
        &[Vec3::new(-l, 2.0, -l), Vec3::new(l, 2.0, -l), Vec3::new(l, 2.0, l), Vec3::new(-l, 2.0, l)],
        Material::emitter(Vec3::ZERO, Vec3::splat(100.0)),
    );
    let pair = b.object("pair");
    let q = 0.1;
    b.polygon(
        pair,
        &[Vec3::new(-q, 1.0, -q), Vec3::new(-q, 1.0, q), Vec3::new(q, 1.0, q), Vec3::new(q, 1.0, -q)],
        Material::diffuse(RHO, RHO, RHO),
    );
    // B: from (0.1, 1.17) down to (0.2, 1.0), its normal (-0.866, -0.5, 0) towards A.
    b.polygon(
        pair,
        &[Vec3::new(0.1, 1.1732, -q), Vec3::new(0.2, 1.0, -q), Vec3::new(0.2, 1.0, q), Vec3::new(0.1, 1.1732, q)],
        Material::diffuse(RHO, RHO, RHO),
    );
    let scene = Arc::new(b.build(&MeshSettings::default()).unwrap());
    assert!(scene.patch(PatchId(2)).normal.x < -0.8 && scene.patch(PatchId(2)).normal.y < -0.4);
    let bvh = Arc::new(SceneBvh::build(&scene));
    let mut settings = Settings { mode: Mode::Directed, delta_areas: 4, eps: 0.0, ..Settings::preview() };
    settings.grouping.threshold = Threshold::SolidAngle(1.0);
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, Groups::by_object(&scene)).unwrap();
    assert_eq!(solver.step().unwrap().shooter, Shooter::Patch(PatchId(0)));
    assert_eq!(solver.patch_radiosity()[2], DVec3::ZERO, "B was lit directly");
    assert!(solver.patch_radiosity()[1].x > 0.0);
    assert!(matches!(solver.step().unwrap().shooter, Shooter::Group(_)));
    assert!(solver.patch_radiosity()[2].x > 0.0, "no light bounced from A to B");
}

/// A small lamp over a plate of 8 x 8 patches, half of it in the shadow of a blocker; with
/// `dim`, 1024 dim emitters below the plate facing down, 490 times the lamp's power in all but
/// each weaker than it, so that the lamp still shoots first, with 0.2% of the unshot power.
fn half_shadowed_plate(dim: bool) -> Arc<Scene> {
    let mut b = MeshBuilder::new("half shadow");
    let lamp = b.object("lamp");
    let l = 0.025;
    b.polygon(
        lamp,
        &[Vec3::new(-l, 1.0, -l), Vec3::new(l, 1.0, -l), Vec3::new(l, 1.0, l), Vec3::new(-l, 1.0, l)],
        Material::emitter(Vec3::ZERO, Vec3::splat(100.0)),
    );
    // The blocker covers x < 0 halfway up, so its shadow edge runs along x = 0 on the plate.
    let blocker = b.object("blocker");
    b.polygon(
        blocker,
        &[Vec3::new(-1.0, 0.5, -1.0), Vec3::new(-1.0, 0.5, 1.0), Vec3::new(0.0, 0.5, 1.0), Vec3::new(0.0, 0.5, -1.0)],
        Material::diffuse(0.0, 0.0, 0.0),
    );
    let plate = b.object("plate");
    let square = |x: f32, z: f32, side: f32, y: f32| {
        [Vec3::new(x, y, z), Vec3::new(x, y, z + side), Vec3::new(x + side, y, z + side), Vec3::new(x + side, y, z)]
    };
    let cell = 0.025f32;
    for j in 0..8 {
        for i in 0..8 {
            b.polygon(
                plate,
                &square(-0.1 + i as f32 * cell, -0.1 + j as f32 * cell, cell, 0.0),
                Material::diffuse(RHO, RHO, RHO),
            );
        }
    }
    if dim {
        let floor = b.object("dim");
        for j in 0..32 {
            for i in 0..32 {
                let mut facing_down = square(-1.6 + i as f32 * 0.1, -1.6 + j as f32 * 0.1, 0.1, -1.0);
                facing_down.reverse();
                b.polygon(floor, &facing_down, Material::emitter(Vec3::ZERO, Vec3::splat(12.0)));
            }
        }
    }
    Arc::new(b.build(&MeshSettings::default()).unwrap())
}

/// The plate of [`half_shadowed_plate`] as one group. Some of its `q` visibility rays arrive
/// and some do not: a shared fraction would light the shadowed half by half as much as the lit
/// half, so in a strong shot its members take their own shadow rays and the lamp lights them
/// exactly as ungrouped. A weak shot (the lamp's, among the dim emitters) shares the
/// fraction, as the paper does; with the paper's one ray a delta area sees the group whole or
/// not at all.
#[test]
fn a_shadow_edge_across_a_directed_group_is_traced_member_by_member() {
    let lit_by_the_lamp = |scene: &Arc<Scene>, grouped: bool, q: u32| {
        let bvh = Arc::new(SceneBvh::build(scene));
        let members: Vec<PatchId> = scene.object(scene.object_by_name("plate").unwrap()).patch_ids().collect();
        let groups = if grouped {
            Groups::new(scene, vec![Group { name: "plate".into(), patches: members.clone() }]).unwrap()
        } else {
            Groups::none(scene)
        };
        let mut settings = Settings { mode: Mode::Directed, delta_areas: 4, eps: 0.0, ..Settings::preview() };
        settings.grouping.threshold = Threshold::SolidAngle(1.0);
        settings.grouping.group_rays = q;
        let mut solver = Solver::with_groups(scene.clone(), bvh, settings, groups).unwrap();
        let report = solver.step().unwrap();
        assert_eq!(report.shooter, Shooter::Patch(PatchId(0)));
        assert_eq!(
            report.grouped_patches,
            if grouped { members.len() } else { 0 },
            "the plate did not receive as a group"
        );
        let b = solver.patch_radiosity();
        let values: Vec<f64> = members.iter().map(|p| b[p.index()].x).collect();
        let dark: Vec<f64> =
            members.iter().zip(&values).filter(|(p, _)| scene.patch(**p).centroid.x < -0.03).map(|(_, v)| *v).collect();
        (values, dark.iter().sum::<f64>() / dark.len() as f64)
    };
    let (strong, weak) = (half_shadowed_plate(false), half_shadowed_plate(true));
    let (alone, alone_dark) = lit_by_the_lamp(&strong, false, 16);
    let (grouped, _) = lit_by_the_lamp(&strong, true, 16);
    let (paper, paper_dark) = lit_by_the_lamp(&strong, true, 1);
    let (_, weak_dark) = lit_by_the_lamp(&weak, true, 16);
    let lit = alone.iter().cloned().fold(0.0, f64::max);
    println!("lit {lit:.4}; shadowed half alone {alone_dark:.4}, q = 1 {paper_dark:.4}, weak shot {weak_dark:.4}");
    assert!(alone_dark < 1e-9 * lit, "the blocker casts no shadow");
    for (g, a) in grouped.iter().zip(&alone) {
        assert!((g - a).abs() <= 1e-9 * lit, "grouped {g} against alone {a}");
    }
    assert!(paper_dark > 0.1 * lit || paper.iter().all(|&v| v < 1e-9 * lit), "one ray shared a fraction");
    assert!(weak_dark > 0.2 * lit && weak_dark < 0.8 * lit, "the weak shot traced the members: {weak_dark}");
}

/// The plate of [`half_shadowed_plate`] as one group under an undirected shot of the lamp that
/// hits it about four times a member. Under the traced-hits rule (the default) the group acts
/// whole and its members' shares are form factors traced to the lamp: the members wholly in
/// the blocker's shadow get exactly nothing, and the lit ones share in the ratios of their exact
/// form factors. Kept whole (not adaptive), the group shares by a raster of itself from the
/// lamp's centre, which does not see the blocker: the shadowed members get light.
#[test]
fn an_undirected_group_hit_often_shares_by_form_factors_traced_past_what_shadows_it() {
    let scene = half_shadowed_plate(false);
    let members: Vec<PatchId> = scene.object(scene.object_by_name("plate").unwrap()).patch_ids().collect();
    let lamp: Vec<Vec3> = scene.corner_positions(PatchId(0)).collect();
    let lit_by_the_lamp = |adaptive: bool| {
        let bvh = Arc::new(SceneBvh::build(&scene));
        let groups = Groups::new(&scene, vec![Group { name: "plate".into(), patches: members.clone() }]).unwrap();
        let mut settings = Settings { rays_per_shot: 20_000, eps: 0.0, ..Settings::preview() };
        settings.grouping.adaptive = adaptive;
        assert_eq!(settings.grouping.threshold, Threshold::TracedHits(0.5));
        let mut solver = Solver::with_groups(scene.clone(), bvh, settings, groups).unwrap();
        let report = solver.step().unwrap();
        assert_eq!(report.shooter, Shooter::Patch(PatchId(0)));
        assert_eq!(report.grouped_patches, members.len(), "the plate did not receive as a group");
        let b = solver.patch_radiosity();
        members.iter().map(|p| (scene.patch(*p).centroid, b[p.index()].x)).collect::<Vec<_>>()
    };
    // Wholly shadowed: every line from the member to the lamp (|x| <= 0.025) crosses the blocker.
    let shadowed = |x: f32| x < -0.05;
    let lit = |x: f32| x > 0.025;
    let traced = lit_by_the_lamp(true);
    let reference = traced.iter().find(|(c, _)| lit(c.x)).unwrap();
    let exact = |c: Vec3| polygon_form_factor(c, Vec3::Y, &lamp);
    for &(c, b) in &traced {
        if shadowed(c.x) {
            assert_eq!(b, 0.0, "a member in the shadow at {c} got light");
        } else if lit(c.x) {
            let (ratio, want) = (b / reference.1, exact(c) / exact(reference.0));
            assert!((ratio / want - 1.0).abs() < 0.02, "member at {c}: {ratio} of the first lit one, exactly {want}");
        }
    }
    let raster = lit_by_the_lamp(false);
    let brightest = raster.iter().map(|&(_, b)| b).fold(0.0, f64::max);
    let leaked = raster.iter().filter(|(c, _)| shadowed(c.x)).map(|&(_, b)| b).fold(f64::INFINITY, f64::min);
    assert!(leaked > 0.2 * brightest, "the raster's shares lit the shadow by {leaked} of {brightest}");
}

/// The plate of [`half_shadowed_plate`] as one group under undirected shots of the lamp that
/// hit it about 16 times, a quarter hit a member: too few for shares traced at each shot (half
/// a hit a member), enough for shares the lamp and the plate keep. The first pass's shot traces
/// them (32 shadow rays a member) and shares its hits by them, shadowed members getting
/// nothing; the second pass's shot of the lamp uses them again without a shadow ray; after the
/// groups are set anew the third pass's does not (it traces them anew or, hit under 8 times,
/// receives member by member).
#[test]
fn a_weak_shot_that_recurs_keeps_its_traced_shares_for_the_later_passes() {
    let scene = half_shadowed_plate(false);
    let members: Vec<PatchId> = scene.object(scene.object_by_name("plate").unwrap()).patch_ids().collect();
    let bvh = Arc::new(SceneBvh::build(&scene));
    let groups = Groups::new(&scene, vec![Group { name: "plate".into(), patches: members.clone() }]).unwrap();
    let rays = 1250;
    let settings = Settings { rays_per_shot: rays, eps: 0.5, passes: Some(3), ..Settings::preview() };
    assert_eq!(settings.grouping.threshold, Threshold::TracedHits(0.5));
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, groups).unwrap();
    let first = solver.step().unwrap();
    assert_eq!((first.shooter, first.pass), (Shooter::Patch(PatchId(0)), 1));
    assert_eq!(first.grouped_patches, members.len(), "the plate did not receive as a group");
    assert_eq!(first.rays, rays as u64 + members.len() as u64 * 32, "the shares were not traced once");
    let b = solver.patch_radiosity();
    for &p in &members {
        let x = scene.patch(p).centroid.x;
        if x < -0.05 {
            assert_eq!(b[p.index()], DVec3::ZERO, "a member in the shadow at x = {x} got light");
        } else if x > 0.025 {
            assert!(b[p.index()].x > 0.0, "a lit member at x = {x} got nothing");
        }
    }
    let lamp_in_pass = |solver: &mut Solver, pass: u32| {
        std::iter::from_fn(|| solver.step())
            .find(|r| r.pass == pass && r.shooter == Shooter::Patch(PatchId(0)))
            .expect("every pass shoots the lamp")
    };
    let second = lamp_in_pass(&mut solver, 2);
    assert_eq!(second.grouped_patches, members.len(), "the kept shares were not used");
    assert_eq!(second.rays, rays as u64, "the kept shares were traced again");
    // Other groups (here the same one again, under a new id list) forget the kept shares.
    solver
        .set_groups(Groups::new(&scene, vec![Group { name: "plate".into(), patches: members.clone() }]).unwrap())
        .unwrap();
    let third = lamp_in_pass(&mut solver, 3);
    let kept_used = third.grouped_patches == members.len() && third.rays == rays as u64;
    assert!(!kept_used, "shares kept for other groups were used");
    assert!(third.grouped_patches == 0 || third.rays == rays as u64 + members.len() as u64 * 32);
}

/// Directed desk to `eps`, with the shipped keyboard and casing groups or without.
fn desk_directed(grouped: bool, eps: f64) -> (Arc<Scene>, Solver) {
    let scene = Arc::new(builtin::build("desk", &MeshSettings::default()).unwrap().unwrap());
    let groups = if grouped {
        Groups::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/desk-groups.json"), &scene).unwrap()
    } else {
        Groups::none(&scene)
    };
    let settings = Settings { eps, seed: 11, ..Settings::preview() }.with_mode(Mode::Directed);
    let bvh = Arc::new(SceneBvh::build(&scene));
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, groups).unwrap();
    assert_eq!(solver.run(|_, _| std::ops::ControlFlow::Continue(())), grouprad::solver::StopReason::Converged);
    (scene, solver)
}

/// Directed shooting, deterministic but for the group rays, to `eps = 0.1`, both with the
/// ambient term. The floor, which the groups shade, must agree within 1%, and the key tops'
/// mean within 3%. The desk under the groups agrees within 2.5%: grouped, the keyboard and the
/// casing light the desk beside them from their members (their near field), where ungrouped
/// their small patches still hold most of that light unshot. The ceiling, walls and lamp, lit by
/// later bounces, differ by 2.4 to 3.8%: at 10% unshot the two runs, shooting in different
/// orders, hold their unshot power in different places, which the uniform ambient term does
/// not put back where it belongs. The rest of the groups need not agree: the ungrouped run
/// still holds most of the keyboard's interreflection unshot (its small patches are rarely
/// chosen to shoot), and the keyboard's base top, two thirds covered by keys, reads its exposed
/// corners ungrouped but its visible fraction grouped.
#[test]
fn grouped_desk_stays_close_to_ungrouped_desk() {
    use grouprad::analysis::metrics::{mean_luminance, relative_rms};
    let (scene, ungrouped) = desk_directed(false, 0.1);
    let (_, grouped) = desk_directed(true, 0.1);
    // Both with the ambient term: at 10% unshot the two runs, shooting in different orders,
    // hold their unshot power in different places, which the term spreads alike.
    let estimate =
        |solver: &grouprad::solver::Solver| grouprad::solver::Solution::of(solver).patch_radiosity_with_ambient(&scene);
    let (a, b) = (&estimate(&grouped)[..], &estimate(&ungrouped)[..]);
    let in_object = |p: PatchId, names: &[&str]| names.contains(&scene.object(scene.patch(p).object).name.as_str());
    let floor: Vec<PatchId> = scene.patch_ids().filter(|&p| in_object(p, &["floor"])).collect();
    let desk: Vec<PatchId> = scene.patch_ids().filter(|&p| in_object(p, &["desk"])).collect();
    // Every patch of the keyboard facing up but the base's top, the largest.
    let mut key_tops: Vec<PatchId> =
        scene.patch_ids().filter(|&p| in_object(p, &["keyboard"]) && scene.patch(p).normal.y > 0.99).collect();
    key_tops.sort_by(|&x, &y| scene.patch(x).area.total_cmp(&scene.patch(y).area));
    key_tops.pop();
    assert_eq!(key_tops.len(), builtin::KEYBOARD_KEYS);
    let floor_error = relative_rms(&scene, floor.iter().copied(), a, b);
    let desk_error = relative_rms(&scene, desk.iter().copied(), a, b);
    let key_tops_ratio =
        mean_luminance(&scene, key_tops.iter().copied(), a) / mean_luminance(&scene, key_tops.iter().copied(), b);
    println!(
        "relative RMS floor {floor_error:.4}, desk {desk_error:.4}; key tops' mean, grouped/ungrouped: {key_tops_ratio:.4}"
    );
    for object in &scene.objects {
        println!("  {}: {:.4}", object.name, relative_rms(&scene, object.patch_ids(), a, b));
    }
    assert!(floor_error < 0.01, "the floor differs by {floor_error}");
    assert!(desk_error < 0.025, "the desk differs by {desk_error}");
    assert!((key_tops_ratio - 1.0).abs() < 0.03, "key tops' mean ratio {key_tops_ratio}");
}

#[test]
fn bounding_boxes_replace_each_group_by_six_faces_and_map_back_by_normal() {
    use grouprad::solver::Solution;
    use grouprad::solver::boxes::BoundingBoxes;
    let scene = furnace_with_cube(0.5);
    let cube = scene.object_by_name("cube").unwrap();
    let groups =
        Groups::new(&scene, vec![Group { name: "cube".into(), patches: scene.object(cube).patch_ids().collect() }])
            .unwrap();
    let boxes = BoundingBoxes::new(&scene, &groups);
    let proxy = boxes.proxy();
    let members = scene.object(cube).patch_count();
    assert_eq!(boxes.boxes(), 1);
    assert_eq!(proxy.patches.len(), scene.patches.len() - members + 6);
    let face = proxy.object(proxy.object_by_name("cube (box)").unwrap());
    assert_eq!(face.patch_count(), 6);
    // The box of a cube is the cube: same area, same reflectance.
    let area: f64 = face.patch_ids().map(|p| proxy.patch(p).area as f64).sum();
    let cube_area: f64 = scene.object(cube).patch_ids().map(|p| scene.patch(p).area as f64).sum();
    assert!((area - cube_area).abs() < 1e-4 * cube_area, "{area} vs {cube_area}");

    let settings = Settings { mode: Mode::Undirected, rays_per_shot: 20_000, seed: 3, ..Settings::preview() };
    let mut solver = Solver::new(proxy.clone(), settings).unwrap();
    solver.run(|_, _| std::ops::ControlFlow::Continue(()));
    assert!(solver.power().imbalance() < 1e-9);
    let solution = boxes.solution(&scene, &Solution::of(&solver));
    // Every member shows the radiosity of the box face that faces its way.
    for p in scene.object(cube).patch_ids() {
        let normal = scene.patch(p).normal;
        let facing = face
            .patch_ids()
            .max_by(|&x, &y| proxy.patch(x).normal.dot(normal).total_cmp(&proxy.patch(y).normal.dot(normal)))
            .unwrap();
        assert_eq!(solution.patch_radiosity[p.index()], solver.patch_radiosity()[facing.index()]);
    }
    // Patches outside the group keep their values, in order.
    let kept: Vec<DVec3> =
        scene.patch_ids().filter(|&p| groups.of(p).is_none()).map(|p| solution.patch_radiosity[p.index()]).collect();
    let proxy_kept: Vec<DVec3> = proxy
        .patch_ids()
        .filter(|&p| proxy.patch(p).object != proxy.object_by_name("cube (box)").unwrap())
        .map(|p| solver.patch_radiosity()[p.index()])
        .collect();
    assert_eq!(kept, proxy_kept);
}

/// A near source takes the casing apart into parts of its hierarchy; a part's members stay
/// hidden by the rest of the group. The monitor's stand top lies under the casing's body (the
/// two touch), so the light's shot leaves it dark ungrouped; grouped, it once took full light,
/// because the raster of its part held no member of the body above it.
#[test]
fn members_hidden_by_another_part_of_their_group_stay_dark() {
    let scene = Arc::new(builtin::desk(&MeshSettings::default()).unwrap());
    let bvh = Arc::new(SceneBvh::build(&scene));
    let settings = Settings {
        mode: Mode::Directed,
        delta_areas: 16,
        grouping: grouprad::solver::GroupingSettings { threshold: Threshold::SolidAngle(3e-3), ..Default::default() },
        ..Settings::preview()
    };
    let groups = Groups::automatic(&scene, &grouprad::solver::grouping::groups::AutoGrouping::default());
    let mut grouped = Solver::with_groups(scene.clone(), bvh.clone(), settings.clone(), groups).unwrap();
    let first = grouped.step().unwrap();
    assert!(matches!(first.shooter, Shooter::Patch(p) if scene.patch(p).is_emitter()));
    let casing = scene.object(scene.object_by_name("monitor_casing").unwrap());
    let facing_up = |p: &PatchId| scene.patch(*p).normal.y > 0.99;
    let (stand_top, body_top): (Vec<PatchId>, Vec<PatchId>) =
        casing.patch_ids().filter(facing_up).partition(|&p| scene.patch(p).centroid.y < 0.81);
    assert!(stand_top.len() >= 30 && body_top.len() >= 30, "{} {}", stand_top.len(), body_top.len());
    let brightest =
        |patches: &[PatchId]| patches.iter().map(|p| grouped.patch_radiosity()[p.index()].y).fold(0.0, f64::max);
    let (hidden, lit) = (brightest(&stand_top), brightest(&body_top));
    println!("stand top at most {hidden:.4}, body top at most {lit:.4}");
    assert!(hidden < 0.1 * lit, "the hidden stand top took {hidden} against the lit top's {lit}");
}

/// Directed grouping's default rule, the received share, follows the solve: the light's shot,
/// which carries all there is to shoot, takes the groups apart where it lights them strongly,
/// and the weak shots that follow use them ever more whole.
#[test]
fn directed_groups_act_whole_as_the_shots_weaken() {
    let scene = Arc::new(builtin::desk(&MeshSettings::default()).unwrap());
    let bvh = Arc::new(SceneBvh::build(&scene));
    let settings = Settings::preview().with_mode(Mode::Directed);
    assert_eq!(settings.grouping.threshold, Threshold::ReceivedShare(grouprad::solver::grouping::RECEIVED_SHARE));
    let groups = Groups::automatic(&scene, &grouprad::solver::grouping::groups::AutoGrouping::default());
    let members: usize = groups.ids().map(|g| groups.group(g).patches.len()).sum();
    let mut solver = Solver::with_groups(scene.clone(), bvh, settings, groups).unwrap();
    let first = solver.step().unwrap();
    assert!(matches!(first.shooter, Shooter::Patch(p) if scene.patch(p).is_emitter()));
    let reports: Vec<_> = (0..300).map(|_| solver.step().unwrap()).collect();
    let mean = |r: &[grouprad::solver::IterationReport]| {
        r.iter().map(|r| r.grouped_patches as f64).sum::<f64>() / r.len() as f64
    };
    let (early, late) = (mean(&reports[..50]), mean(&reports[250..]));
    println!(
        "grouped patches of {members}: the light's shot {}, shots 2 to 51 {early:.0}, 252 to 301 {late:.0}",
        first.grouped_patches
    );
    assert!((first.grouped_patches as f64) < 0.5 * late, "the light's shot grouped {}", first.grouped_patches);
    assert!(early < late, "{early} then {late}");
    assert!(late > 0.95 * members as f64, "late shots grouped {late} of {members}");
}

/// With no share tolerated, grouped receiving is ungrouped receiving: the light's shot lights
/// the desk exactly as it does without groups, every member acting alone.
#[test]
fn a_received_share_of_zero_receives_as_ungrouped() {
    let scene = Arc::new(builtin::desk(&MeshSettings::default()).unwrap());
    let bvh = Arc::new(SceneBvh::build(&scene));
    let mut settings = Settings::preview().with_mode(Mode::Directed);
    settings.grouping.threshold = Threshold::ReceivedShare(0.0);
    let groups = Groups::automatic(&scene, &grouprad::solver::grouping::groups::AutoGrouping::default());
    let mut grouped = Solver::with_groups(scene.clone(), bvh.clone(), settings.clone(), groups).unwrap();
    let mut alone = Solver::with_bvh(scene.clone(), bvh, settings).unwrap();
    let (g, a) = (grouped.step().unwrap(), alone.step().unwrap());
    assert_eq!((g.shooter, g.grouped_patches), (a.shooter, 0));
    assert_eq!(grouped.patch_radiosity(), alone.patch_radiosity());
    assert_eq!(grouped.vertex_radiosity(), alone.vertex_radiosity());
}

/// A group shooting as one lights what stands beside it as its members would. A grey tile
/// 10 cm wide lies under a panel, in 16 patches grouped, and a fence 2 cm high stands 1 cm
/// from its edge, facing it. The panel shoots first; then the tile shoots as one what it
/// holds. From the points around the tile, which stand in for its members only at a distance,
/// the fence got 0.3% of that light (the point at the tile's edge faces up); within the group's
/// near field (`dissolve_radii` of its radii) the members shoot themselves, and the fence gets
/// within 2% of a brute-force integration of each member's exact form factor over it, times
/// what the member held (nothing stands between them).
#[test]
fn a_group_shooting_as_one_lights_what_stands_beside_it_as_its_members_would() {
    let mut b = MeshBuilder::new("tile and fence");
    let grey = Material::diffuse(RHO, RHO, RHO);
    let light = b.object("light");
    let s = 0.25;
    let panel = [Vec3::new(-s, 0.6, -s), Vec3::new(s, 0.6, -s), Vec3::new(s, 0.6, s), Vec3::new(-s, 0.6, s)];
    b.polygon(light, &panel, Material::emitter(Vec3::ZERO, Vec3::ONE));
    let tile = b.object("tile");
    let (t, y) = (0.05f32, 0.001f32);
    let corners = [Vec3::new(-t, y, -t), Vec3::new(-t, y, t), Vec3::new(t, y, t), Vec3::new(t, y, -t)];
    b.grid_max_edge(tile, corners, 0.025, grey);
    let fence = b.object("fence");
    let (x, h) = (t + 0.01, 0.02f32);
    let outline = [Vec3::new(x, y, -t), Vec3::new(x, y, t), Vec3::new(x, y + h, t), Vec3::new(x, y + h, -t)];
    b.grid_max_edge(fence, outline, 0.005, grey);
    let scene = Arc::new(b.build(&MeshSettings::default()).unwrap());
    let members: Vec<PatchId> = scene.object(scene.object_by_name("tile").unwrap()).patch_ids().collect();
    assert_eq!(members.len(), 16);
    let groups = Groups::new(&scene, vec![Group { name: "tile".into(), patches: members.clone() }]).unwrap();
    // Most of the panel's light leaves the open scene: go on well past what it leaves unshot.
    let mut settings = Settings { delta_areas: 4, eps: 1e-9, ..Settings::preview() }.with_mode(Mode::Directed);
    settings.grouping.threshold = Threshold::SolidAngle(1.0);
    let mut solver = Solver::with_groups(scene.clone(), Arc::new(SceneBvh::build(&scene)), settings, groups).unwrap();
    assert!(matches!(solver.step().unwrap().shooter, Shooter::Patch(p) if scene.patch(p).is_emitter()));

    let fence = scene.object(scene.object_by_name("fence").unwrap());
    let received = |solver: &Solver| -> f64 {
        fence.patch_ids().map(|p| solver.patch_radiosity()[p.index()].x * scene.patch(p).area as f64 / RHO as f64).sum()
    };
    let held: Vec<f64> = members.iter().map(|p| solver.patch_unshot()[p.index()].x).collect();
    let before = received(&solver);
    let report = solver.step().unwrap();
    assert_eq!(report.shooter, Shooter::Group(grouprad::solver::GroupId(0)), "the tile should shoot as one");
    let got = received(&solver) - before;
    let (n, m) = (100, 40);
    let mut exact = 0.0;
    for (&member, &unshot) in members.iter().zip(&held) {
        let polygon: Vec<Vec3> = scene.corner_positions(member).collect();
        let mut factor = 0.0;
        for i in 0..n {
            for k in 0..m {
                let point =
                    Vec3::new(x, y + h * (k as f32 + 0.5) / m as f32, -t + 2.0 * t * (i as f32 + 0.5) / n as f32);
                factor += polygon_form_factor(point, Vec3::NEG_X, &polygon);
            }
        }
        exact += unshot * factor / (n * m) as f64 * (2.0 * t * h) as f64;
    }
    println!("the fence received {got:.5e} W from the tile's shot; brute force {exact:.5e} W");
    assert!((got / exact - 1.0).abs() < 0.02, "{got} vs {exact}");
}

/// Directed, a group too wide to shoot as one (a room's walls) ranks its members alone: ranked
/// by their sum it would outrank every group that can (the keyboard), and lend every shot to a
/// member of its own. With every object of desk a group, the keyboard shoots as one among the
/// first shots, where it never did in 60 s when the walls, floor and ceiling ranked by their
/// sums.
#[test]
fn a_group_too_wide_to_shoot_as_one_does_not_outrank_one_that_can() {
    let scene = Arc::new(builtin::desk(&MeshSettings::default()).unwrap());
    let groups = Groups::by_object(&scene);
    let keyboard =
        groups.of(scene.object(scene.object_by_name("keyboard").unwrap()).patch_ids().next().unwrap()).unwrap();
    let settings = Settings { max_iterations: Some(10), ..Settings::preview() }.with_mode(Mode::Directed);
    let mut solver = Solver::with_groups(scene.clone(), Arc::new(SceneBvh::build(&scene)), settings, groups).unwrap();
    let mut shots = Vec::new();
    solver.run(|_, report| {
        shots.push(report.shooter);
        std::ops::ControlFlow::Continue(())
    });
    assert!(shots.contains(&Shooter::Group(keyboard)), "the keyboard did not shoot as one: {shots:?}");
}
