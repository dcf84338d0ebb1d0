//! Reference solutions: their accuracy where the answer is known, the file that keeps them and
//! what it refuses, and the error measures taken against them.

use std::sync::Arc;

use crate::common::scratch;
use glam::DVec3;
use grouprad::analysis::discrete::GatherMethod;
use grouprad::analysis::metrics::{self, PatchError};
use grouprad::analysis::reference::{self, DirectedMethod, Method, Reference, ReferenceError};
use grouprad::analysis::render::Picture;
use grouprad::refine::{self, RefineSettings};
use grouprad::scene::{MeshSettings, PatchId, Scene, builtin};
use grouprad::trace::SceneBvh;

fn furnace(rho: f32) -> Arc<Scene> {
    Arc::new(builtin::furnace(rho, &MeshSettings::default()).unwrap())
}

fn quick() -> DirectedMethod {
    DirectedMethod { delta_areas: 16, emitter_delta_areas: 64, eps: 1e-4, max_seconds: None, seed: 3 }
}

fn solve_reference(scene: &Arc<Scene>, method: &Method) -> Reference {
    let bvh = Arc::new(SceneBvh::build(scene));
    Reference::compute(scene.clone(), bvh, method, |_, _| {}).unwrap()
}

/// The furnace keeps `Phi / (1 - rho)` at convergence; the reference, with what little is still
/// unshot spread by the ambient term, holds it to 0.1%, and undirected shooting lands on it
/// but for its noise.
#[test]
fn a_furnace_reference_keeps_phi_over_one_minus_rho() {
    let scene = furnace(0.5);
    let made = solve_reference(&scene, &Method::Directed(quick()));
    assert!(made.converged && made.unshot_fraction < 1e-4, "unshot {}", made.unshot_fraction);
    let kept: f64 = scene.patches.iter().zip(&made.patch_radiosity).map(|(p, b)| b.x * p.area as f64).sum();
    let exact = scene.emitted_power().x / 0.5;
    println!("reference of furnace-0.5: sum B A {kept:.6} (exact {exact}), {} iterations", made.iterations);
    assert!((kept / exact - 1.0).abs() < 1e-3, "sum B A {kept} vs {exact}");
    assert!(made.patch_radiosity.iter().chain(&made.vertex_radiosity).all(|b| b.is_finite() && b.min_element() >= 0.0));

    // Undirected shooting lies from it by its ray noise, which halves with four times the
    // rays (a bias, in either, would not).
    let bvh = Arc::new(SceneBvh::build(&scene));
    let noise: Vec<f64> = [20_000, 80_000]
        .into_iter()
        .map(|rays| reference::check(scene.clone(), bvh.clone(), &made, rays, 1e-2).unwrap().relative_rms)
        .collect();
    println!(
        "undirected 20000 and 80000 rays to 1e-2: {:.3}% and {:.3}% RMS from the reference",
        noise[0] * 100.0,
        noise[1] * 100.0
    );
    assert!(noise[1] < 0.7 * noise[0] && noise[1] < 0.02, "{noise:?}");
}

/// The gathered reference of the furnace: the closed form within its own error bar (the
/// gathered form factors are unbiased but not reciprocal, so the total is only as exact as the
/// estimate), the directed reference within the quadrature's error of it, an error bar that
/// says how far another seed lands, and the same numbers on one thread as on two.
#[test]
fn a_gathered_reference_is_unbiased_says_its_error_and_agrees_with_directed() {
    let scene = furnace(0.5);
    let method =
        |seed| Method::Gathered(GatherMethod { rays_per_patch: 8192, direct_points: 32, emitter_cells: 64, seed });
    let made = solve_reference(&scene, &method(1));
    let bar = made.relative_error_bar.expect("a gathered reference has an error bar");
    let kept: f64 = scene.patches.iter().zip(&made.patch_radiosity).map(|(p, b)| b.x * p.area as f64).sum();
    let exact = scene.emitted_power().x / 0.5;
    println!("gathered furnace-0.5: sum B A {kept:.5} (exact {exact}), error bar {:.3}% RMS", bar * 100.0);
    assert!(made.converged && made.unshot_fraction == 0.0);
    // The total is a mean over 150 patches' estimates, each of standard error about `bar`.
    assert!((kept / exact - 1.0).abs() < 4.0 * bar / (150f64).sqrt() + 1e-4, "sum B A {kept} vs {exact}");

    // Another seed lies sqrt(2) error bars away, RMS: held to within a factor 1.5 of it.
    let other = solve_reference(&scene, &method(2));
    let apart = metrics::relative_rms(&scene, scene.patch_ids(), &other.patch_radiosity, &made.patch_radiosity);
    println!("seeds 1 and 2: {:.3}% RMS apart, sqrt(2) error bars {:.3}%", apart * 100.0, 2f64.sqrt() * bar * 100.0);
    assert!(apart > 2f64.sqrt() * bar / 1.5 && apart < 2f64.sqrt() * bar * 1.5, "{apart} vs bar {bar}");

    // Directed shooting, with no noise, lies within the gathered estimate's noise and its own
    // quadrature error (about 0.1% a bounce here) of it.
    let directed = solve_reference(&scene, &Method::Directed(quick()));
    let gap = metrics::relative_rms(&scene, scene.patch_ids(), &directed.patch_radiosity, &made.patch_radiosity);
    println!("directed against gathered: {:.3}% RMS", gap * 100.0);
    assert!(gap < 2.0 * bar + 2e-3, "{gap} vs bar {bar}");

    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let alone = one_thread.install(|| solve_reference(&scene, &method(1)));
    assert!(alone.patch_radiosity == made.patch_radiosity, "one thread and two differ");
}

#[test]
fn a_saved_reference_reads_back_equal_and_another_mesh_or_method_is_refused() {
    let dir = scratch("file");
    let scene = furnace(0.5);
    let method = Method::Directed(quick());
    let made = solve_reference(&scene, &method);
    let path = Reference::cache_path(Some(&dir), &scene, &method);
    assert!(path.file_name().unwrap().to_string_lossy().starts_with("furnace-0.5-"), "{}", path.display());
    made.save(&path).unwrap();
    // Bit for bit: the file keeps every f64 exactly.
    assert!(Reference::load(&path, &scene, Some(&method)).unwrap() == made, "the reference read back differs");

    // Another mesh of the same scene: refused, naming both meshes.
    let finer = builtin::furnace(0.5, &MeshSettings { max_edge: Some(0.1), ..MeshSettings::default() }).unwrap();
    let error = Reference::load(&path, &finer, None).unwrap_err();
    assert!(matches!(error, ReferenceError::OtherMesh(_)), "{error}");
    let message = error.to_string();
    assert!(
        message.contains("150 patches") && message.contains(&format!("{} patches", finer.patches.len())),
        "{message}"
    );
    assert_ne!(Reference::cache_path(Some(&dir), &finer, &method), path, "another mesh, another cache file");

    // Another reflectance, same geometry: another mesh hash.
    let darker = furnace(0.4);
    assert!(matches!(Reference::load(&path, &darker, None), Err(ReferenceError::OtherMesh(_))));

    // Another method: refused when one is asked for, and kept under another name.
    let other = Method::Directed(DirectedMethod { eps: 1e-3, ..quick() });
    let error = Reference::load(&path, &scene, Some(&other)).unwrap_err();
    assert!(matches!(error, ReferenceError::OtherMethod { .. }), "{error}");
    assert!(error.to_string().contains("eps 0.0001") && error.to_string().contains("eps 0.001"), "{error}");
    assert_ne!(Reference::cache_path(Some(&dir), &scene, &other), path);
}

/// A reference of a refined mesh measures solves of the mesh it was refined from, on that
/// mesh's patches: each coarse patch reads the area mean of its pieces, one wholly covered (the
/// floor under cornell's blocks) reads NaN and plays no part in any error, and a third mesh is
/// refused.
#[test]
fn a_refined_reference_reads_as_area_means_on_the_mesh_it_was_refined_from() {
    let coarse = builtin::cornell(&MeshSettings::default()).unwrap();
    let bvh = SceneBvh::build(&coarse);
    let (refined, _) = refine::refine(&coarse, &bvh, &RefineSettings::default(), &MeshSettings::default()).unwrap();
    let refined = Arc::new(refined);
    let method = Method::Gathered(GatherMethod { rays_per_patch: 256, direct_points: 4, emitter_cells: 16, seed: 5 });
    let made = solve_reference(&refined, &method);
    let dir = scratch("coarse");
    let path = dir.join("refined.reference.json");
    made.save(&path).unwrap();
    let seen = Reference::load(&path, &coarse, Some(&method)).unwrap();
    assert_eq!((seen.patches, seen.vertices), (coarse.patches.len(), coarse.vertices.len()));
    assert!(seen.describe_method().contains("measured on the area means"), "{}", seen.describe_method());

    let parent = &refined.refinement.as_ref().unwrap().parent;
    let mut sums = vec![(DVec3::ZERO, 0.0f64); coarse.patches.len()];
    for ((patch, b), c) in refined.patches.iter().zip(&made.patch_radiosity).zip(parent) {
        sums[c.index()].0 += *b * patch.area as f64;
        sums[c.index()].1 += patch.area as f64;
    }
    let mut covered = 0;
    for (c, (sum, area)) in sums.iter().enumerate() {
        if *area == 0.0 {
            covered += 1;
            assert!(seen.patch_radiosity[c].is_nan(), "patch {c} is wholly covered");
        } else {
            let want = *sum / *area;
            assert!((seen.patch_radiosity[c] - want).abs().max_element() <= 1e-12 * want.max_element(), "patch {c}");
        }
    }
    assert!(covered > 0, "cornell's blocks cover whole floor patches");
    assert!(seen.vertex_radiosity.iter().all(|v| v.is_finite()));

    // The means themselves measure 0, whatever a covered patch holds; a change elsewhere does not.
    let mut solution: Vec<DVec3> =
        seen.patch_radiosity.iter().map(|b| if b.is_finite() { *b } else { DVec3::splat(1e3) }).collect();
    assert_eq!(metrics::relative_rms(&coarse, coarse.patch_ids(), &solution, &seen.patch_radiosity), 0.0);
    let lit =
        (0..coarse.patches.len()).find(|&c| sums[c].1 > 0.0 && coarse.patches[c].emission == glam::Vec3::ZERO).unwrap();
    solution[lit] *= 2.0;
    assert!(metrics::relative_rms(&coarse, coarse.patch_ids(), &solution, &seen.patch_radiosity) > 0.0);

    let finer = builtin::cornell(&MeshSettings { max_edge: Some(0.05), ..MeshSettings::default() }).unwrap();
    assert!(finer.patches.len() > coarse.patches.len());
    assert!(matches!(Reference::load(&path, &finer, None), Err(ReferenceError::OtherMesh(_))));
}

#[test]
fn foreign_and_damaged_files_are_refused_with_the_path() {
    let dir = scratch("foreign");
    let scene = furnace(0.5);
    let made = solve_reference(&scene, &Method::Directed(DirectedMethod { eps: 1e-2, ..quick() }));
    let good = dir.join("good.json");
    made.save(&good).unwrap();
    let text = std::fs::read(&good).unwrap();
    let cases: [(&str, Vec<u8>); 4] = [
        ("groups.json", br#"{"scene":"furnace-0.5","groups":[]}"#.to_vec()),
        ("truncated.json", text[..text.len() / 2].to_vec()),
        ("binary.json", vec![0xff, 0xfe, 0x00, 0x80]),
        ("other-format.json", br#"{"format":"grouprad-reference-0"}"#.to_vec()),
    ];
    for (name, bytes) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let error = Reference::load(&path, &scene, None).unwrap_err();
        assert!(matches!(error, ReferenceError::Foreign { .. }), "{name}: {error}");
        assert!(error.to_string().starts_with(&path.display().to_string()), "{name}: {error}");
    }
    let missing = Reference::load(&dir.join("missing.json"), &scene, None).unwrap_err();
    assert!(matches!(missing, ReferenceError::Read { .. }), "{missing}");
}

/// The measures on cases worked by hand: every patch 10% bright, one patch wrong.
#[test]
fn error_measures_match_hand_worked_cases() {
    let scene = furnace(0.5);
    // Measured on B - E: the emitter's emission is added to both and changes nothing.
    let emission = |i: usize| scene.patches[i].emission.as_dvec3();
    let reflected: Vec<DVec3> = (0..scene.patches.len()).map(|i| DVec3::splat(1.0 + (i % 3) as f64)).collect();
    let reference: Vec<DVec3> = reflected.iter().enumerate().map(|(i, b)| *b + emission(i)).collect();
    let bright: Vec<DVec3> = reflected.iter().enumerate().map(|(i, b)| *b * 1.1 + emission(i)).collect();
    let e = metrics::patch_error(&scene, scene.patch_ids(), &bright, &reference);
    assert!((e.relative_rms - 0.1).abs() < 1e-12 && (e.power - 0.1).abs() < 1e-12, "{e:?}");

    // All patches of the furnace have one area (to f32 rounding, hence 1e-6), so RMS(ref) =
    // sqrt(mean of 1, 4, 9) and one patch off by 1 gives RMS error sqrt(1/n)/RMS(ref), largest
    // 1/RMS(ref).
    let mut one_off = reference.clone();
    one_off[7] += DVec3::ONE;
    let n = scene.patches.len() as f64;
    let rms_ref = (reflected.iter().map(|b| b.x * b.x).sum::<f64>() / n).sqrt();
    let e: PatchError = metrics::patch_error(&scene, scene.patch_ids(), &one_off, &reference);
    assert!((e.relative_rms - (1.0 / n).sqrt() / rms_ref).abs() < 1e-6, "{e:?}");
    assert!((e.largest - 1.0 / rms_ref).abs() < 1e-6 && e.largest_patch == Some(PatchId(7)), "{e:?}");

    let same = metrics::compare(&scene, &reference, &reference);
    assert_eq!(same.scene.relative_rms, 0.0);
    assert_eq!(same.objects.len(), scene.objects.len());
    assert!(same.objects.iter().all(|(_, e)| same.share(e) == 0.0), "an exact scene has no error to share");

    // One patch off by 2 and another by 1 (all areas equal): the first holds 4/5 of the
    // squared error, the second 1/5, and the parts of a partition sum to one.
    let mut two_off = reference.clone();
    two_off[0] += DVec3::splat(2.0);
    two_off[7] += DVec3::ONE;
    let two = metrics::compare(&scene, &two_off, &reference);
    let part = |patches: &[usize]| {
        two.share(&metrics::patch_error(&scene, patches.iter().map(|&i| PatchId(i as u32)), &two_off, &reference))
    };
    assert!((part(&[0]) - 0.8).abs() < 1e-6 && (part(&[7]) - 0.2).abs() < 1e-6, "{two:?}");
    let (even, odd): (Vec<usize>, Vec<usize>) = (0..scene.patches.len()).partition(|i| i % 2 == 0);
    assert!((part(&even) + part(&odd) - 1.0).abs() < 1e-12 && (part(&odd) - 0.2).abs() < 1e-6);
    let objects: f64 = two.objects.iter().map(|(_, e)| two.share(e)).sum();
    assert!((objects - 1.0).abs() < 1e-12, "the objects' parts sum to {objects}");

    assert_eq!(same.errors(), metrics::Errors { scene: 0.0, worst_object: 0.0 });

    let picture = |v: f32| Picture { width: 4, height: 2, pixels: vec![glam::Vec3::splat(v); 8] };
    assert_eq!(metrics::image_rmse(&picture(0.3), &picture(0.3)), 0.0);
    // Under the reference's exposure (0.9 / 0.3) the reference shows 0.9, the other clips at 1.
    let levels = |v: f32| (grouprad::analysis::render::linear_to_srgb(v) * 255.0 + 0.5).floor() as f64;
    assert_eq!(metrics::image_rmse(&picture(0.6), &picture(0.3)), levels(1.0) - levels(0.9));
}

/// The worst object is the one whose own error is largest, not the one holding most of the
/// scene's: on the Cornell box with every patch's reflected light 1, a small object 30% bright
/// is worst (30%) though a large one 10% bright holds more of the scene's squared error.
#[test]
fn the_worst_object_is_the_one_farthest_off_in_its_own_light() {
    let scene = builtin::build("cornell", &MeshSettings::default()).unwrap().unwrap();
    let emission = |i: usize| scene.patches[i].emission.as_dvec3();
    let reference: Vec<DVec3> = (0..scene.patches.len()).map(|i| DVec3::ONE + emission(i)).collect();
    let area = |o: &grouprad::scene::Object| o.patch_ids().map(|p| scene.patch(p).area as f64).sum::<f64>();
    let mut by_area: Vec<&grouprad::scene::Object> = scene.objects.iter().collect();
    by_area.sort_by(|a, b| area(a).total_cmp(&area(b)));
    let (small, large) = (by_area[0], by_area[by_area.len() - 1]);
    assert!(area(large) * 0.01 > area(small) * 0.09, "the large object holds more of the squared error");
    let mut solution = reference.clone();
    for (object, bright) in [(small, 1.3), (large, 1.1)] {
        for p in object.patch_ids() {
            solution[p.index()] = DVec3::splat(bright) + emission(p.index());
        }
    }
    let comparison = metrics::compare(&scene, &solution, &reference);
    let (worst, error) = comparison.worst_object().unwrap();
    assert_eq!(worst, small.name);
    assert!((error.relative_rms - 0.3).abs() < 1e-9, "{error:?}");
    let large_error = &comparison.objects.iter().find(|(n, _)| *n == large.name).unwrap().1;
    assert!(comparison.share(large_error) > comparison.share(error), "{comparison:?}");
    assert_eq!(
        comparison.errors(),
        metrics::Errors { scene: comparison.scene.relative_rms, worst_object: error.relative_rms }
    );
    // The scene's error is a mean of its objects', weighted by their reference's squares.
    assert!(comparison.scene.relative_rms < error.relative_rms, "{comparison:?}");
}

/// `--runs` takes runs of the matrix by their files' names, in the matrix's order whatever
/// the order asked; no names is the whole matrix, and an unknown name is refused with the list.
#[test]
fn a_report_runs_what_is_named_and_refuses_unknown_names() {
    use grouprad::analysis::report::{self, Grouping, Run, Shooting};
    let names = |n: &[&str]| n.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let picked = report::runs_named(&names(&["directed-auto", "by-power-ungrouped"])).unwrap();
    assert_eq!(
        picked,
        [
            Run { shooting: Shooting::Directed, grouping: Grouping::Auto },
            Run { shooting: Shooting::ByPower, grouping: Grouping::None }
        ]
    );
    assert_eq!(report::runs_named(&[]).unwrap(), report::default_runs());
    let error = report::runs_named(&names(&["directed-auto", "directed auto"])).unwrap_err();
    assert!(error.starts_with("no run 'directed auto': the runs are undirected-ungrouped, "), "{error}");
    assert!(error.contains("directed-objects-visible"), "{error}");
}

/// A report of two runs on the furnace: every file written, one CSV row per run and
/// iteration, errors that fall, a summary with the cost of each error level, the final
/// errors and ledger, and the speed-up row of the grouped run.
#[test]
fn a_report_writes_rows_plots_pictures_and_a_summary() {
    use grouprad::analysis::report::{self, Grouping, ReportSettings, Run};
    let by = |shooting| Run { shooting, grouping: Grouping::None };
    let dir = scratch("report");
    let scene = furnace(0.5);
    let bvh = Arc::new(SceneBvh::build(&scene));
    let reference = solve_reference(&scene, &Method::Directed(DirectedMethod { eps: 1e-3, ..quick() }));
    let settings = ReportSettings {
        rays_per_shot: 2000,
        eps: 0.01,
        // Passes by power go on to the cap.
        max_seconds: 2.0,
        picture: (64, 48),
        ..ReportSettings::default()
    };
    let runs = [
        by(report::Shooting::Undirected),
        Run {
            shooting: report::Shooting::Undirected,
            grouping: Grouping::Objects(grouprad::solver::Weighting::Visible),
        },
        by(report::Shooting::ByPower),
        by(report::Shooting::Gathered),
    ];
    let truth = report::reference_picture(&scene, &bvh, &reference, &settings);
    let results: Vec<_> = runs
        .iter()
        .map(|&run| report::solve(&scene, &bvh, &reference, &truth, run, &settings, |_, _| {}).unwrap())
        .collect();
    for result in &results {
        let errors: Vec<f64> = result.rows.iter().map(|r| r.error).collect();
        assert!(errors.iter().all(|e| e.is_finite() && *e >= 0.0), "{errors:?}");
        // The first iteration, then a row each time the solve's time grew by the step, and
        // the last.
        let rows = &result.rows;
        assert_eq!(rows[0].iteration, 1);
        assert!(rows.windows(2).all(|w| w[1].iteration > w[0].iteration && w[1].rays > w[0].rays));
        let inner = &rows[..rows.len() - 1];
        assert!(inner.windows(2).all(|w| w[1].seconds >= w[0].seconds * (1.0 + report::ROW_STEP)), "{rows:?}");
    }
    // Ungrouped, the error ends below where it began, at the noise of the light's own shot,
    // which no later shot takes back (the whole furnace as one group need not fall at all).
    let ungrouped: Vec<f64> = results[0].rows.iter().map(|r| r.error).collect();
    assert!(ungrouped.last().unwrap() < &ungrouped[0], "{ungrouped:?}");
    let made = report::Made { command: "grouprad report furnace", preparation: Default::default() };
    report::write(&dir, &scene, &reference, &truth, &settings, &results, &made).unwrap();
    for file in [
        "runs.csv",
        "summary.md",
        "error-vs-time.svg",
        "error-vs-time.png",
        "error-vs-rays.svg",
        "error-vs-rays.png",
        "worst-object-vs-time.svg",
        "worst-object-vs-time.png",
        "reference.png",
        "pictures.png",
        "undirected-ungrouped.png",
        "undirected-objects-visible.png",
        "by-power-ungrouped.png",
        "gathered-ungrouped.png",
    ] {
        assert!(dir.join(file).is_file(), "{file} missing");
    }
    let csv = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let rows: usize = results.iter().map(|r| r.rows.len()).sum();
    assert_eq!(csv.lines().count(), rows + 1);
    assert_eq!(csv.lines().next(), Some(report::RUNS_HEADER));
    // The furnace is one object: its worst object's error is the scene's, row by row.
    for result in &results {
        assert!(result.rows.iter().all(|r| r.worst_object == r.error), "{:?}", result.rows);
    }
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("Made by `grouprad report furnace`"), "{summary}");
    assert!(
        summary.contains("| undirected ungrouped |")
            && summary.contains("| undirected objects/visible |")
            && summary.contains("| by-power ungrouped |"),
        "{summary}"
    );
    // Gathering is measured against shooting by power with the same groups, in this report.
    let gathering = summary.split("## Speed-up of gathering").nth(1).expect("a table of gathering's speed-up");
    assert!(gathering.contains("| gathered ungrouped |"), "{summary}");
    // The ledger of each run: balanced, and in the closed furnace undirected rays never escape.
    for result in &results {
        assert!(result.power.imbalance().abs() < 1e-9, "{:?}", result.power);
        assert_eq!(result.power.escaped.element_sum(), 0.0, "{:?}", result.power);
    }
    let row = summary.lines().find(|l| l.starts_with("| undirected ungrouped |")).unwrap();
    assert_eq!(row.matches('|').count(), 16, "{row}");
    assert!(row.contains(" | box "), "the worst object named: {row}");
    assert!(row.ends_with("| 0.00% |"), "{row}");
    let svg = std::fs::read_to_string(dir.join("error-vs-rays.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.matches("<polyline").count() >= 3);
    // By power, passes go on to the time cap.
    assert_eq!(results[2].stopped_by, grouprad::solver::StopReason::TimeCap);
}

/// Every run of the report's matrix has settings a solver takes: its objects-as-groups rows
/// compare the weightings under a rule that uses them (expected hits, undirected), not under
/// traced hits, which traces its shares and refuses a weighting.
#[test]
fn every_report_run_compares_what_it_names() {
    use grouprad::analysis::report::{self, Grouping, ReportSettings};
    use grouprad::solver::{Mode, Threshold};
    let settings = ReportSettings::default();
    for run in report::default_runs() {
        let s = report::run_settings(run, &settings);
        s.validate().unwrap_or_else(|e| panic!("{}: {e}", run.name()));
        if let Grouping::Objects(weighting) = run.grouping {
            assert_eq!(s.grouping.weighting, weighting, "{}", run.name());
            if s.mode == Mode::Undirected {
                assert!(matches!(s.grouping.threshold, Threshold::ExpectedHits(_)), "{}", run.name());
            }
        }
    }
}
