//! Properties over random closed scenes, with and without random groups: energy is
//! conserved (undirected shooting loses nothing from a closed room, and every iteration keeps
//! the invariants of [`crate::common::run_checked`]), and a solve is the same whatever the thread
//! count. A fixed number of cases from a fixed seed keeps the time bounded and a failure
//! repeatable.

use std::sync::Arc;

use glam::{DVec3, Vec3};
use grouprad::scene::mesh::{BoxFace, Cuboid};
use grouprad::scene::{Material, MeshBuilder, MeshSettings, Scene};
use grouprad::solver::{Group, Groups, Mode, Settings, Solver};
use grouprad::trace::SceneBvh;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// One box in the room: where its centre lies (as fractions of the room), its half size,
/// its reflectance and whether it is a group.
#[derive(Clone, Debug)]
struct Block {
    at: Vec3,
    half: f32,
    rho: f32,
    grouped: bool,
}

#[derive(Clone, Debug)]
struct Room {
    size: Vec3,
    rho: f32,
    blocks: Vec<Block>,
}

fn room() -> impl Strategy<Value = Room> {
    let block = ((0.0f32..1.0, 0.0f32..1.0, 0.0f32..1.0), 0.05f32..0.3, 0.0f32..0.9, any::<bool>())
        .prop_map(|((x, y, z), half, rho, grouped)| Block { at: Vec3::new(x, y, z), half, rho, grouped });
    ((1.0f32..3.0, 1.0f32..3.0, 1.0f32..3.0), 0.0f32..0.9, prop::collection::vec(block, 1..4))
        .prop_map(|((x, y, z), rho, blocks)| Room { size: Vec3::new(x, y, z), rho, blocks })
}

/// The room (walls cut into cells of at most 0.5), a light in the middle of its ceiling, and
/// the blocks inside it (they may cut into each other), with the blocks' groups.
fn build(room: &Room) -> (Arc<Scene>, Vec<Vec<usize>>) {
    let mut b = MeshBuilder::new("random");
    let walls = b.object("walls");
    let grey = Material::diffuse(room.rho, room.rho, room.rho);
    b.room(walls, Cuboid::from_min_max(Vec3::ZERO, room.size), 0.5, |_| grey);
    let light = b.object("light");
    let (c, s) = (room.size * Vec3::new(0.5, 0.999, 0.5), Vec3::new(0.1, 0.0, 0.1));
    let lamp = Material::emitter(Vec3::splat(0.3), Vec3::splat(5.0));
    b.polygon(light, &Cuboid::from_min_max(c - s, c + s).face_corners(BoxFace::NegY), lamp);
    let mut objects = Vec::new();
    for (i, block) in room.blocks.iter().enumerate() {
        let object = b.object(&format!("block{i}"));
        let half = Vec3::splat(block.half);
        // Inside the room, below the light.
        let centre = half + 0.01 + block.at * (room.size - 2.0 * half - Vec3::new(0.02, 0.2, 0.02)).max(Vec3::ZERO);
        let material = Material::diffuse(block.rho, block.rho, block.rho);
        b.cuboid(object, Cuboid::new(centre, half), &BoxFace::ALL, Some(0.1), material);
        objects.push((object, block.grouped));
    }
    let scene = Arc::new(b.build(&MeshSettings::default()).unwrap());
    let groups = objects
        .iter()
        .filter(|(_, grouped)| *grouped)
        .map(|(object, _)| scene.object(*object).patch_ids().map(|p| p.index()).collect())
        .collect();
    (scene, groups)
}

fn settings(mode: Mode) -> Settings {
    Settings { rays_per_shot: 2000, delta_areas: 4, max_iterations: Some(40), ..Settings::preview() }.with_mode(mode)
}

/// The patch radiosities after the solve, on a pool of `threads`.
fn solve(scene: &Arc<Scene>, groups: &Groups, mode: Mode, threads: usize) -> (Vec<DVec3>, Solver) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let bvh = Arc::new(SceneBvh::build(scene));
        let mut solver = Solver::with_groups(scene.clone(), bvh, settings(mode), groups.clone()).unwrap();
        crate::common::run_checked(&mut solver);
        (solver.patch_radiosity().to_vec(), solver)
    })
}

proptest! {
    #![proptest_config(Config { cases: 24, rng_seed: RngSeed::Fixed(1993), failure_persistence: None, ..Config::default() })]

    #[test]
    fn random_closed_rooms_conserve_energy_and_solve_alike_on_any_thread_count(room in room(), use_groups in any::<bool>()) {
        let (scene, block_groups) = build(&room);
        let groups = if use_groups {
            let list = block_groups
                .iter()
                .enumerate()
                .map(|(i, ids)| Group { name: format!("g{i}"), patches: ids.iter().map(|&p| grouprad::scene::PatchId(p as u32)).collect() })
                .collect();
            Groups::new(&scene, list).unwrap()
        } else {
            Groups::none(&scene)
        };
        for mode in [Mode::Undirected, Mode::Directed] {
            let (one, solver) = solve(&scene, &groups, mode, 1);
            let (two, _) = solve(&scene, &groups, mode, 2);
            prop_assert!(one == two, "{:?}: one thread and two differ", mode);
            if mode == Mode::Undirected {
                prop_assert_eq!(solver.power().escaped, DVec3::ZERO, "light left the closed room");
            }
        }
    }
}
