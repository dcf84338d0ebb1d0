//! The memory each patch takes, measured by counting every allocation: the scene, its BVH, a
//! solver (without groups and with automatic groups), and the most a first iteration holds
//! on top in each mode, on the plants `growth` times, from about 3 000 to about a million
//! patches. Prints a table; run with `cargo bench --no-default-features --bench memory`.

mod counting;

use std::sync::Arc;

use counting::{kept, transient};
use grouprad::scene::{MeshSettings, builtin};
use grouprad::solver::grouping::groups::{AutoGrouping, Groups};
use grouprad::solver::grouping::{DIRECTED_SOLID_ANGLE, Threshold};
use grouprad::solver::{Mode, Settings, Solver};
use grouprad::trace::SceneBvh;

fn main() {
    // Warm rayon's pool first, so its threads' stacks and queues count for no scene.
    rayon::broadcast(|_| ());
    println!("bytes per patch (plant, MeshSettings::default(), preview settings)\n");
    println!(
        "| patches | vertices | scene | BVH | solver | auto groups | solver, auto groups | undirected shot, transient | directed shot, transient | all, kept |"
    );
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for leaves in [500, 5_000, 50_000, 500_000] {
        let (scene, scene_bytes) = kept(|| Arc::new(builtin::plant(leaves, &MeshSettings::default()).unwrap()));
        let (bvh, bvh_bytes) = kept(|| Arc::new(SceneBvh::build(&scene)));
        let settings = |mode| {
            let mut s = Settings { mode, ..Settings::preview() };
            s.grouping.threshold = Threshold::SolidAngle(DIRECTED_SOLID_ANGLE);
            s
        };
        let (solver, solver_bytes) =
            kept(|| Solver::with_bvh(scene.clone(), bvh.clone(), settings(Mode::Directed)).unwrap());
        drop(solver);
        let (auto, groups_bytes) = kept(|| Groups::automatic(&scene, &AutoGrouping::default()));
        let (grouped, grouped_bytes) =
            kept(|| Solver::with_groups(scene.clone(), bvh.clone(), settings(Mode::Directed), auto.clone()).unwrap());
        drop(grouped);
        let shot = |mode| {
            let mut solver = Solver::with_bvh(scene.clone(), bvh.clone(), settings(mode)).unwrap();
            transient(|| {
                solver.step().unwrap();
            })
        };
        let (undirected, directed) = (shot(Mode::Undirected), shot(Mode::Directed));
        let n = scene.patches.len() as f64;
        let per = |bytes: usize| format!("{:.0}", bytes as f64 / n);
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            scene.patches.len(),
            scene.vertices.len(),
            per(scene_bytes),
            per(bvh_bytes),
            per(solver_bytes),
            per(groups_bytes),
            per(grouped_bytes),
            per(undirected),
            per(directed),
            per(scene_bytes + bvh_bytes + solver_bytes),
        );
    }
}
