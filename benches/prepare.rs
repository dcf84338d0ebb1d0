//! What making a scene ready costs against its size: loading it, refining its mesh (first
//! open) or reading the kept refinement (every open after), and building the solver's BVH, with
//! the most memory preparing held at once and what the refined scene keeps. Scenes: desk,
//! plant, office, and a plant of 250 000 leaves (over 500 000 patches; past the patch cap of
//! refinement, so only cut and probed). Each time is the best of `RUNS` (one for the largest);
//! the kept refinement lives in a temporary folder. Prints a table; run with
//! `cargo bench --no-default-features --bench prepare` (on as many threads as rayon finds:
//! `RAYON_NUM_THREADS=2` for the figures in `docs/results.md`); `-- office` measures only the scenes whose
//! names hold a word given.

mod counting;

use std::time::Instant;

use counting::{kept, transient};
use grouprad::prepare::prepare;
use grouprad::refine::kept::KeptMeshes;
use grouprad::refine::{RefineSettings, quietly};
use grouprad::scene::{MeshSettings, Scene, builtin};
use grouprad::trace::SceneBvh;

const RUNS: usize = 3;

/// `make`'s result, the best of `runs` times, and the most it held at once beyond what was
/// live when it began.
fn measured<T>(runs: usize, make: impl Fn() -> T) -> (T, f64, usize) {
    let (mut best, mut peak, mut made) = (f64::INFINITY, 0, None);
    for _ in 0..runs {
        drop(made.take());
        let start = Instant::now();
        peak = peak.max(transient(|| made = Some(make())));
        best = best.min(start.elapsed().as_secs_f64());
    }
    (made.expect("at least one run"), best, peak)
}

fn main() {
    rayon::broadcast(|_| ());
    let dir = tempfile::tempdir().expect("a temporary folder");
    let store = KeptMeshes::new(Some(dir.path()));
    let (mesh, refine) = (MeshSettings::default(), RefineSettings::default());
    println!(
        "preparation against size ({} threads; seconds, best of {RUNS} but one for the largest)\n",
        rayon::current_num_threads()
    );
    println!(
        "| scene | patches built | patches refined | load | refine (first open) | kept mesh read | BVH | first open | open again | most held, first open | refined scene | kept file |"
    );
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    let large = "plant of 250 000 leaves";
    // `cargo bench --bench prepare -- office` measures only the scenes whose names hold a word given.
    let only: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    for name in ["desk", "plant", "office", large] {
        if !only.is_empty() && !only.iter().any(|w| name.contains(w.as_str())) {
            continue;
        }
        let runs = if name == large { 1 } else { RUNS };
        let load = || -> Scene {
            match name {
                n if n == large => builtin::plant(250_000, &mesh).expect("builds"),
                n => builtin::build(n, &mesh).expect("a built-in").expect("builds"),
            }
        };
        let (coarse, load_s, _) = measured(runs, load);
        let (fresh, refine_s, peak) =
            measured(runs, || store.refine(&coarse, &refine, &mesh, true, &quietly).expect("refines"));
        let (again, read_s, _) =
            measured(runs, || store.refine(&coarse, &refine, &mesh, false, &quietly).expect("reads"));
        assert_eq!(again.scene.mesh_hash(), fresh.scene.mesh_hash(), "the kept mesh is the mesh refined");
        let (_, bvh_s, _) = measured(runs, || SceneBvh::build(&fresh.scene));
        let file = std::fs::metadata(store.path(&coarse, &refine, &mesh)).map_or(0, |m| m.len());
        let scene_bytes = kept(|| again.scene.clone()).1;
        let mb = |b: f64| format!("{:.0} MB", b / 1e6);
        println!(
            "| {name} | {} | {} | {load_s:.3} | {refine_s:.2} | {read_s:.3} | {bvh_s:.3} | {:.2} | {:.2} | {} | {} | {} |",
            coarse.patches.len(),
            fresh.scene.patches.len(),
            load_s + refine_s + bvh_s,
            load_s + read_s + bvh_s,
            mb(peak as f64),
            mb(scene_bytes as f64),
            mb(file as f64)
        );
        // `prepare` is what the front ends call: the same, through a name, for the built-ins.
        if name != large {
            let p = prepare(name, &mesh, Some(&refine), &store, false, &quietly).expect("prepares");
            assert!(p.preparation.kept_mesh);
        }
    }
}
