//! The command line, through the real binary.

use std::process::Output;

use assert_cmd::cargo::cargo_bin_cmd;
use predicates::prelude::*;
use predicates::str::{contains, starts_with};

use crate::common::scratch;

/// The binary run with `args`, for assert_cmd's checks (which, when they fail, show the
/// command, its status and what it printed).
fn grouprad(args: &[&str]) -> assert_cmd::assert::Assert {
    cargo_bin_cmd!("grouprad").env("GROUPRAD_CACHE", kept()).args(args).assert()
}

/// Where the tests' runs keep meshes and references: a folder of the build's own, not the
/// user's cache, so no mesh kept by another build answers for this one.
fn kept() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("kept")
}

/// Runs it, requiring success; what it printed.
fn succeeds(args: &[&str]) -> Output {
    grouprad(args).success().get_output().clone()
}

/// Runs it, requiring a failure that says `message` on stderr.
fn fails_saying(args: &[&str], message: &str) {
    grouprad(args).failure().stderr(contains(message));
}

/// What `info` says of the scene itself: past its first line (the name, which the file's
/// differs in), without what refining did, its mesh's hash and what preparing took, which are
/// the built-in's alone.
fn scene_lines(o: &Output) -> String {
    let text = stdout(o);
    let lines = text.lines().skip(1).filter(|l| !l.starts_with("mesh") && !l.starts_with("prepared"));
    lines.collect::<Vec<_>>().join("\n")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn scenes_lists_every_built_in() {
    let out = succeeds(&["scenes"]);
    for name in grouprad::scene::builtin::NAMES {
        assert!(stdout(&out).lines().any(|l| l.starts_with(name)), "{name} missing");
    }
}

#[test]
fn info_desk_shows_the_keyboard_with_496_quads() {
    let out = succeeds(&["info", "desk", "--fixed-mesh"]);
    let text = stdout(&out);
    let keyboard = text.lines().find(|l| l.trim_start().starts_with("keyboard")).expect("a keyboard line");
    assert!(keyboard.contains("496 patches (496 quads, 0 triangles)"), "{keyboard}");
    for field in ["patches", "vertices", "objects", "emitters", "total area", "bounds", "warnings"] {
        assert!(text.contains(field), "no {field} in\n{text}");
    }
}

/// Refined (the default), the keyboard loses exactly what is covered: the base's bottom on the
/// desk (0.30 x 0.14 m) and the 98 key footprints (16 x 14 mm) on its top, 0.063952 m^2 of its
/// 0.170592; its base top is cut along the keys' edges, so it has more patches than 496.
#[test]
fn info_desk_is_refined_and_drops_what_the_keys_cover() {
    let out = succeeds(&["info", "desk"]);
    let text = stdout(&out);
    let keyboard = text.lines().find(|l| l.trim_start().starts_with("keyboard")).expect("a keyboard line");
    assert!(keyboard.ends_with("area 0.1066"), "{keyboard}");
    let patches: usize = keyboard.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!(patches > 496, "{keyboard}");
    let mesh = text.lines().find(|l| l.starts_with("mesh ") && l.contains("refined")).expect("a mesh line");
    assert!(mesh.contains("refined 2807 patches into"), "{mesh}");

    // The ramps overlooked from beside (the desk at the mouth of the gap under the casing) are
    // split by default, and only with `off` left whole.
    let desk_patches = |text: &str| -> usize {
        let desk = text.lines().find(|l| l.trim_start().starts_with("desk ")).expect("a desk line");
        desk.split_whitespace().nth(1).unwrap().parse().unwrap()
    };
    let off = succeeds(&["info", "desk", "--refine-near-spread", "off"]);
    let (split, whole) = (desk_patches(&text), desk_patches(&stdout(&off)));
    assert!(split > whole, "desk: {split} patches by default, {whole} with the ramps left whole");
}

#[test]
fn info_on_bad_files_fails_with_the_problem_and_its_place() {
    let dir = scratch("bad");
    let nan = dir.join("nan.obj");
    std::fs::write(&nan, "v 0 0 0\nv 1 0 0\nv 0 NaN 1\nf 1 2 3\n").unwrap();
    fails_saying(&["info", nan.to_str().unwrap()], "nan.obj:3: vertex 3 has a non-finite coordinate (0 NaN 1)");

    std::fs::write(dir.join("hot.mtl"), "newmtl hot\nKd 1.5 0.5 0.5\n").unwrap();
    let hot = dir.join("hot.obj");
    std::fs::write(&hot, "mtllib hot.mtl\nusemtl hot\nv 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 3 2\n").unwrap();
    fails_saying(
        &["info", hot.to_str().unwrap()],
        "hot.mtl: material 'hot': reflectance Kd 1.5 0.5 0.5 is outside [0, 1)",
    );
    grouprad(&["info", "no-such-scene"]).failure().stderr(starts_with("error: unknown scene 'no-such-scene'"));
}

#[test]
fn export_writes_obj_and_mtl_that_info_reads_back() {
    let dir = scratch("export");
    let obj = dir.join("cornell.obj");
    succeeds(&["export", "cornell", obj.to_str().unwrap()]);
    assert!(dir.join("cornell.mtl").exists());
    // The file holds the refined mesh; read back as it is, it is the same scene.
    let from_file = succeeds(&["info", obj.to_str().unwrap(), "--fixed-mesh"]);
    let built_in = succeeds(&["info", "cornell"]);
    assert_eq!(scene_lines(&from_file), scene_lines(&built_in));
    assert!(stdout(&built_in).contains("refined 899 patches into"), "{}", stdout(&built_in));
}

/// Written as glTF and read back, a scene is the same; a baked export needs a file kind it
/// knows, asked before the solve.
#[test]
fn export_writes_glb_that_info_reads_back_and_solve_exports_baked_light() {
    let dir = scratch("export-glb");
    let glb = dir.join("cornell.glb");
    succeeds(&["export", "cornell", glb.to_str().unwrap()]);
    let from_file = succeeds(&["info", glb.to_str().unwrap(), "--fixed-mesh"]);
    let built_in = succeeds(&["info", "cornell"]);
    assert_eq!(scene_lines(&from_file), scene_lines(&built_in));
    fails_saying(
        &["export", "cornell", dir.join("c.stl").to_str().unwrap()],
        "c.stl: the file to write must end in .obj or .glb",
    );
    fails_saying(
        &["solve", "cornell", "--export", dir.join("c.obj").to_str().unwrap()],
        "c.obj: the file must end in .glb or .ply",
    );
    let baked = dir.join("baked.ply");
    let out = succeeds(&[
        "solve",
        glb.to_str().unwrap(),
        "--fixed-mesh",
        "--max-iterations",
        "5",
        "--export",
        baked.to_str().unwrap(),
    ]);
    assert!(stdout(&out).contains("(light baked into vertex colours, exposure "), "{}", stdout(&out));
    assert!(std::fs::read_to_string(&baked).unwrap().starts_with("ply\n"));
}

#[test]
fn bad_options_are_refused() {
    fails_saying(&["info", "desk", "--max-edge", "-1"], "--max-edge -1: must be a positive length");
    fails_saying(&["info", "desk", "--refine-tolerance", "-1"], "--refine-tolerance -1: must be a positive fraction");
    fails_saying(&["info", "desk", "--refine-near-spread", "0"], "'0': expected a positive fraction, or off");
    fails_saying(
        &["info", "desk", "--fixed-mesh", "--refine-depth", "3"],
        "the argument '--fixed-mesh' cannot be used with '--refine-depth <LEVELS>'",
    );
}

#[test]
fn solve_furnace_writes_a_balanced_ledger_and_the_closed_form() {
    let dir = scratch("solve");
    let (json, csv, png) = (dir.join("r.json"), dir.join("r.csv"), dir.join("f.png"));
    let out = succeeds(&[
        "solve",
        "furnace",
        "--fixed-mesh",
        "--eps",
        "2e-3",
        "--rays",
        "2000",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--image",
        png.to_str().unwrap(),
        "--size",
        "64x48",
    ]);
    // Given no stop, a solve runs passes until their estimated error meets the default target,
    // and says so.
    let said = stdout(&out);
    let estimate = said.split("stopped by   the target error 2% (estimated ").nth(1).expect(&said);
    let estimate: f64 = estimate.split('%').next().unwrap().parse().unwrap();
    assert!(estimate > 0.0 && estimate <= 2.0, "{said}");

    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(result["scene"], "furnace");
    assert_eq!(result["stopped_by"], "converged");
    assert_eq!(result["settings"]["rays_per_shot"], 2000);
    assert!(result["errors"].is_null(), "no reference, no errors: {}", result["errors"]);
    let channel = |v: &serde_json::Value| v[0].as_f64().unwrap();
    let power = &result["power"];
    let (emitted, unshot, absorbed, escaped) = (
        channel(&power["emitted"]),
        channel(&power["unshot"]),
        channel(&power["absorbed"]),
        channel(&power["escaped"]),
    );
    assert!((emitted - (unshot + absorbed + escaped)).abs() < 1e-12 * emitted, "ledger {power}");
    assert_eq!(escaped, 0.0);
    let patches = result["patches"].as_array().unwrap();
    assert_eq!(patches.len(), 150);
    let kept: f64 = patches.iter().map(|p| channel(&p["radiosity"]) * p["area"].as_f64().unwrap()).sum();
    // Phi / (1 - rho) = 2, less rho * eps = 0.1% left unshot.
    assert!((kept / 2.0 - 1.0).abs() < 0.01, "sum B A = {kept}");
    assert_eq!(result["vertices"].as_array().unwrap().len(), 220);
    assert_eq!(patches[0]["object"], "box");

    let rows = std::fs::read_to_string(&csv).unwrap();
    let mut lines = rows.lines();
    assert_eq!(
        lines.next(),
        Some("iteration,wall_seconds,prepared_seconds,rays,unshot_fraction,shooter,grouped_patches,active_groups")
    );
    assert_eq!(lines.count() as u64, result["iterations"].as_u64().unwrap());

    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
    let info = decoder.read_info().unwrap().info().clone();
    assert_eq!((info.width, info.height), (64, 48));
}

#[test]
fn solve_refuses_settings_it_cannot_run() {
    fails_saying(&["solve", "furnace", "--rays", "0"], "rays per shot 0: must be at least 1");
    fails_saying(&["solve", "furnace", "--eps", "-1"], "eps -1: must be in [0, 1)");
    fails_saying(&["solve", "furnace", "--size", "10by10"], "expected WIDTHxHEIGHT");
    for (args, message) in [
        (&["--anytime"][..], "--anytime goes on until stopped: give --max-seconds"),
        (&["--passes", "0"], "passes 0: must be at least 1"),
        (&["--passes", "1", "--target-error", "0.01"], "target error with one pass"),
        (&["--mode", "directed", "--passes", "2"], "passes in directed mode"),
        (&["--mode", "directed", "--traced-hits", "0.5"], "--traced-hits is for undirected shooting"),
        (&["--traced-hits=-1"], "group threshold -1: must be a non-negative number"),
        (&["--traced-hits", "1", "--expected-hits", "10"], "cannot be used with"),
        (&["--received-share", "1e-4"], "--received-share is for directed shooting"),
        (&["--mode", "directed", "--received-share", "1e-4", "--threshold", "3e-3"], "cannot be used with"),
        (&["--mode", "directed", "--received-share=-1"], "group threshold -1: must be a non-negative number"),
    ] {
        fails_saying(&[&["solve", "furnace"][..], args].concat(), message);
    }
}

/// Directed grouping's rule is the received share unless the paper's solid angle is asked for,
/// and both the printed summary and the result's settings say which.
#[test]
fn directed_solves_record_their_grouping_rule() {
    let dir = scratch("directed-rule");
    let threshold = |extra: &[&str], printed: &str| {
        let json = dir.join("r.json");
        let base = ["solve", "desk", "--fixed-mesh", "--mode", "directed", "--groups", "auto", "--max-iterations", "2"];
        let text = stdout(&succeeds(&[&base[..], extra, &["--json", json.to_str().unwrap()]].concat()));
        assert!(text.contains(&format!("(visible weighting, adaptive by {printed})")), "{text}");
        let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        result["settings"]["grouping"]["threshold"].clone()
    };
    assert_eq!(threshold(&[], "received share 0.0003"), serde_json::json!({ "received_share": 3e-4 }));
    let finer = threshold(&["--received-share", "1e-5"], "received share 0.00001");
    assert_eq!(finer, serde_json::json!({ "received_share": 1e-5 }));
    assert_eq!(threshold(&["--threshold", "3e-3"], "solid angle 0.003"), serde_json::json!({ "solid_angle": 3e-3 }));
}

/// Directed solves group automatically unless told (their shots cost the same whatever they
/// carry, and ungrouped the small patches hardly ever shoot); undirected ones do not.
#[test]
fn directed_solves_group_automatically_unless_told() {
    let dir = scratch("default-groups");
    let groups = |extra: &[&str]| {
        let json = dir.join("r.json");
        let base = ["solve", "desk", "--fixed-mesh", "--max-iterations", "1", "--json", json.to_str().unwrap()];
        succeeds(&[&base[..], extra].concat());
        let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        result["groups"].as_u64().unwrap()
    };
    assert!(groups(&["--mode", "directed"]) > 0, "directed without --groups should group");
    assert_eq!(groups(&["--mode", "directed", "--groups", "none"]), 0);
    assert_eq!(groups(&[]), 0, "undirected without --groups should not group");
}

/// A budget given is spent in passes, the small pieces gathered at each pass's end, whatever
/// the preset, unless the passes are counted; counted as one, nothing gathers; directed
/// shooting keeps its one pass, with the default delta areas.
#[test]
fn a_budget_is_spent_in_passes_unless_one_is_asked_for() {
    let dir = scratch("budget");
    let json = dir.join("r.json");
    let settings = |args: &[&str]| {
        let base = ["solve", "furnace", "--fixed-mesh", "--json", json.to_str().unwrap()];
        succeeds(&[&base[..], args].concat());
        let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let s = &result["settings"];
        (s["passes"].as_u64(), !s["gather"].is_null(), s["delta_areas"].as_u64().unwrap(), result["passes"].as_u64())
    };
    let (passes, gathers, _, done) = settings(&["--max-iterations", "3000"]);
    assert_eq!((passes, gathers), (None, true));
    assert!(done.unwrap() > 1, "3000 iterations of the furnace hold more than one pass: {done:?}");
    let paper = settings(&["--preset", "paper", "--max-iterations", "10"]).0;
    assert_eq!(paper, None, "a budget is spent in passes whatever the preset");
    assert!(!settings(&["--max-seconds", "0.2", "--no-gather"]).1, "--no-gather gathers nothing");
    let (passes, gathers, _, _) = settings(&["--max-iterations", "3000", "--passes", "1"]);
    assert_eq!((passes, gathers), (Some(1), false), "one pass asked for gathers nothing");
    let (passes, gathers, delta_areas, _) = settings(&["--max-iterations", "100", "--mode", "directed"]);
    assert_eq!((passes, gathers, delta_areas), (Some(1), false, 16));
    let shapes = "--gather-cells, --gather-share and --gather-below shape the gathering";
    fails_saying(&["solve", "desk", "--passes", "1", "--gather-cells", "16"], shapes);
    fails_saying(&["solve", "desk", "--mode", "directed", "--gather-below", "1"], shapes);
    fails_saying(&["solve", "furnace", "--fixed-mesh", "--gather-below=-1"], "gathering below -1");
    // A target given is met in passes, and named as given.
    let met = stdout(&succeeds(&["solve", "furnace", "--fixed-mesh", "--target-error", "0.07"]));
    assert!(met.contains("stopped by   the target error 7% (estimated "), "{met}");
}

/// Passes are counted, their error estimated and printed, and kept in the result's settings.
#[test]
fn solve_in_passes_prints_their_estimated_error() {
    let dir = scratch("passes");
    let json = dir.join("r.json");
    let out = succeeds(&["solve", "furnace", "--fixed-mesh", "--passes", "3", "--json", json.to_str().unwrap()]);
    let text = stdout(&out);
    assert!(text.contains("mode         undirected (200000 rays by power"), "{text}");
    assert!(text.contains("passes       3 (estimated standard error "), "{text}");
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(result["settings"]["passes"], 3);
    assert_eq!(result["passes"], 3);
    assert!(result["standard_error"].as_f64().is_some_and(|e| e > 0.0 && e < 0.1), "{}", result["standard_error"]);
    assert_eq!(result["stopped_by"], "converged");
}

#[test]
fn groups_files_are_written_from_objects_and_used_by_solve() {
    let dir = scratch("groups");
    let file = dir.join("desk-groups.json");
    succeeds(&[
        "groups",
        "desk",
        "--fixed-mesh",
        "--objects",
        "keyboard,monitor_casing",
        "--out",
        file.to_str().unwrap(),
    ]);
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(written["scene"], "desk");
    assert_eq!(written["groups"][0]["name"], "keyboard");
    assert_eq!(written["groups"][0]["patches"].as_array().unwrap().len(), 496);

    let json = dir.join("r.json");
    succeeds(&[
        "solve",
        "desk",
        "--fixed-mesh",
        "--groups",
        file.to_str().unwrap(),
        "--rays",
        "2000",
        "--max-iterations",
        "3",
        "--json",
        json.to_str().unwrap(),
    ]);
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let in_keyboard = result["patches"].as_array().unwrap().iter().filter(|p| p["group"] == "keyboard").count();
    assert_eq!(in_keyboard, 496);
    assert_eq!(result["groups"], 2);

    fails_saying(&["groups", "desk", "--objects", "sofa", "--out", file.to_str().unwrap()], "no object 'sofa' in desk");
    fails_saying(&["solve", "cornell", "--groups", file.to_str().unwrap()], "made for scene 'desk'");
}

#[test]
fn a_groups_source_that_is_not_one_is_refused_by_name() {
    for (source, why) in
        [("bbox:bbox", "'bbox:bbox': bounding boxes of bounding boxes"), ("bbox:none", "'bbox:none': no groups to box")]
    {
        fails_saying(&["solve", "desk", "--fixed-mesh", "--groups", source, "--max-iterations", "1"], why);
    }
    fails_saying(
        &["solve", "desk", "--fixed-mesh", "--groups", "no-such-groups.json", "--max-iterations", "1"],
        "no-such-groups.json: cannot read",
    );
}

#[test]
fn solve_with_bounding_boxes_reports_the_real_patches() {
    let dir = scratch("bbox");
    let json = dir.join("bbox.json");
    let groups = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/desk-groups.json");
    let source = format!("bbox:{groups}");
    let out = succeeds(&[
        "solve",
        "desk",
        "--fixed-mesh",
        "--groups",
        &source,
        "--max-iterations",
        "3",
        "--roughness",
        "keyboard",
        "--json",
        json.to_str().unwrap(),
    ]);
    let text = stdout(&out);
    // 2807 patches less 496 + 588 members, plus two boxes of six faces.
    assert!(text.contains("as 2 bounding boxes (1735 patches solved)"), "{text}");
    // Every key face shows one of the box's faces: seen side by side, the keys are all alike.
    assert!(text.contains("roughness    keyboard: 0.00%"), "{text}");
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(result["bounding_boxes"], true);
    assert_eq!(result["patches"].as_array().unwrap().len(), 2807);
    assert_eq!(result["patches"][2307]["group"], "keyboard");

    fails_saying(
        &["solve", "desk", "--roughness", "chair", "--max-iterations", "1"],
        "--roughness: no object 'chair' in desk",
    );
}

/// The paper's groups file names patches of the mesh as built; on the refined desk each group
/// takes every piece of its patches (the keyboard all of its refined patches, the covered ones
/// dropped), and a solve runs with them.
#[test]
fn a_groups_file_of_the_mesh_as_built_serves_the_refined_mesh() {
    let dir = scratch("groups-refined");
    let json = dir.join("r.json");
    let groups = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/desk-groups.json");

    succeeds(&["solve", "desk", "--groups", groups, "--max-iterations", "2", "--json", json.to_str().unwrap()]);
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let patches = result["patches"].as_array().unwrap();
    assert!(patches.len() > 2807, "the refined desk: {} patches", patches.len());
    for (group, object) in [("keyboard", "keyboard"), ("monitor_casing", "monitor_casing")] {
        let members = patches.iter().filter(|p| p["group"] == group).count();
        let of_object = patches.iter().filter(|p| p["object"] == object).count();
        assert_eq!(members, of_object, "{group}: every refined patch of the object");
    }
    assert_eq!(result["groups"], 2);
}

/// `grouprad reference` computes once and finds it the second time; `solve --reference` then
/// measures against it, scene and objects, and writes the error per iteration; a reference of
/// another mesh is refused with both meshes named.
#[test]
fn reference_is_kept_and_solves_are_measured_against_it() {
    let dir = scratch("reference");
    let cache = dir.join("cache");
    let cache = cache.to_str().unwrap();
    let method = ["--rays-per-patch", "4096", "--direct-points", "8", "--emitter-cells", "16"];
    let first = succeeds(&[&["reference", "furnace", "--cache", cache][..], &method].concat());
    assert!(stdout(&first).contains("wrote"), "{}", stdout(&first));
    assert!(stdout(&first).contains("gathered discrete solution, 4096 rays a patch"), "{}", stdout(&first));
    assert!(stdout(&first).contains("standard error"), "{}", stdout(&first));
    let second = succeeds(&[&["reference", "furnace", "--cache", cache][..], &method].concat());
    assert!(stdout(&second).starts_with("kept"), "{}", stdout(&second));
    let kept: Vec<_> = std::fs::read_dir(dir.join("cache")).unwrap().collect();
    assert_eq!(kept.len(), 1, "one file in the cache");
    let file = kept[0].as_ref().unwrap().path();

    let (csv, json) = (dir.join("run.csv"), dir.join("run.json"));
    let solve = succeeds(&[
        "solve",
        "furnace",
        "--rays",
        "2000",
        "--eps",
        "0.05",
        "--reference",
        file.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--size",
        "64x48",
    ]);
    let text = stdout(&solve);
    for line in [
        "error        scene: RMS",
        "error        worst object: box, RMS",
        "error        box: RMS",
        "error        image: RMSE",
    ] {
        assert!(text.contains(line), "no '{line}' in\n{text}");
    }
    let rows = std::fs::read_to_string(&csv).unwrap();
    let mut lines = rows.lines();
    assert!(lines.next().unwrap().ends_with(",active_groups,error,worst_object_error"));
    let columns = |l: &str| -> (f64, f64) {
        let mut last = l.rsplit(',').map(|c| c.parse::<f64>().unwrap());
        let worst = last.next().unwrap();
        (last.next().unwrap(), worst)
    };
    let pairs: Vec<(f64, f64)> = lines.map(columns).collect();
    // The furnace is one object, its worst.
    assert!(pairs.iter().all(|(scene, worst)| scene == worst), "{pairs:?}");
    let errors: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let scene_error = result["errors"]["scene"].as_f64().unwrap();
    assert!(text.contains(&format!("error        scene: RMS {:.3}%", scene_error * 100.0)), "{text}");
    assert_eq!(result["errors"]["worst_object"]["name"], "box");
    assert_eq!(result["errors"]["worst_object"]["relative_rms"], result["errors"]["objects"][0]["relative_rms"]);
    assert!(errors.len() > 3 && errors.iter().all(|e| e.is_finite() && *e >= 0.0));
    assert!(errors.last().unwrap() < &errors[0], "the error falls as the solve goes: {errors:?}");

    // The cached one is looked up by `--reference` alone, but only with the default method (for
    // the default mesh, grouprad keeps one of its own: not for the mesh as built).
    fails_saying(
        &["solve", "furnace", "--fixed-mesh", "--max-iterations", "1", "--reference", "--cache", cache],
        "no reference of this mesh of 'furnace' is kept in",
    );
    let own = succeeds(&["solve", "furnace", "--max-iterations", "1", "--reference", "--cache", cache]);
    assert!(stdout(&own).contains("error        scene: RMS"), "{}", stdout(&own));

    grouprad(&["solve", "furnace", "--max-edge", "0.1", "--reference", file.to_str().unwrap()])
        .failure()
        .stderr(contains("a reference of 'furnace' with 171 patches").and(contains("compute one")));
}

/// A refined mesh is a mesh like any other: its reference is computed on it and a refined solve
/// is measured against it; a solve of the mesh as built is measured on its patches' area means,
/// and one of a third mesh is refused.
#[test]
fn a_refined_reference_measures_refined_and_fixed_solves() {
    let dir = scratch("refined");
    let file = dir.join("cornell.reference.json");
    let method = ["--rays-per-patch", "2048", "--direct-points", "8", "--emitter-cells", "16"];
    succeeds(&[&["reference", "cornell", "--out", file.to_str().unwrap()][..], &method].concat());
    let solve = succeeds(&[
        "solve",
        "cornell",
        "--mode",
        "directed",
        "--max-iterations",
        "20",
        "--reference",
        file.to_str().unwrap(),
    ]);
    assert!(stdout(&solve).contains("error        scene: RMS"), "{}", stdout(&solve));
    // The paper's fixed mesh is measured on its patches' area means of the refined reference.
    let fixed =
        succeeds(&["solve", "cornell", "--fixed-mesh", "--max-iterations", "1", "--reference", file.to_str().unwrap()]);
    assert!(stdout(&fixed).contains("measured on the area means of this mesh's patches"), "{}", stdout(&fixed));
    assert!(stdout(&fixed).contains("error        scene: RMS"), "{}", stdout(&fixed));
    // A mesh that is neither: refused.
    fails_saying(
        &["solve", "cornell", "--max-edge", "0.05", "--max-iterations", "1", "--reference", file.to_str().unwrap()],
        "not of this mesh of 'cornell'",
    );
}

/// The result records the settings themselves: they read back as the settings the solve used,
/// the emitter delta areas of a directed reference preset among them, beside what the solve
/// resolved (overshooting, the groups).
#[test]
fn the_result_records_the_settings_the_solve_used() {
    use grouprad::solver::{Mode, Preset, Settings};
    let dir = scratch("settings-record");
    let json = dir.join("r.json");
    let args = ["solve", "cornell", "--fixed-mesh", "--preset", "reference", "--mode", "directed"];
    succeeds(&[&args[..], &["--max-iterations", "1", "--json", json.to_str().unwrap()]].concat());
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(result["settings"]["emitter_delta_areas"], 1024);
    let recorded: Settings = serde_json::from_value(result["settings"].clone()).unwrap();
    let expected = Settings { max_iterations: Some(1), ..Settings::preset(Preset::Reference, Mode::Directed) };
    assert_eq!(recorded, expected);
    assert_eq!(result["settings"]["mode"], "directed");
    assert_eq!((result["overshooting"].as_bool(), result["groups"].as_u64()), (Some(false), Some(0)));
}

/// A weighting means nothing to the traced-hits rule, which traces its shares: asked for
/// together they are refused by name, not solved as groups acting whole.
#[test]
fn a_weighting_under_traced_hits_is_refused_by_name() {
    for weighting in ["sum", "paper"] {
        fails_saying(
            &["solve", "desk", "--fixed-mesh", "--groups", "objects", "--weighting", weighting],
            &format!("the {weighting} weighting under the traced-hits rule: that rule shares"),
        );
    }
    let ok = ["solve", "desk", "--fixed-mesh", "--groups", "objects", "--max-iterations", "2"];
    succeeds(&[&ok[..], &["--weighting", "sum", "--expected-hits", "10"]].concat());
    succeeds(&[&ok[..], &["--weighting", "visible"]].concat());
}

/// `--csv`'s help names every column the file has, from the header the code writes.
#[test]
fn the_csv_help_names_the_columns_the_file_has() {
    let help = stdout(&succeeds(&["solve", "--help"]));
    let header = grouprad::analysis::records::CSV_HEADER;
    assert!(help.replace(['\n', ' '], "").contains(header), "{help}");
    let dir = scratch("csv-columns");
    let csv = dir.join("r.csv");
    succeeds(&["solve", "cornell", "--fixed-mesh", "--max-iterations", "2", "--csv", csv.to_str().unwrap()]);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().next(), Some(header));
    assert!(text.lines().skip(1).all(|row| row.split(',').count() == header.split(',').count()), "{text}");
}

/// The help names every scene format the command line reads, and groups `solve`'s options
/// under headings.
#[test]
fn the_help_names_every_scene_format_and_heads_the_options() {
    let help = stdout(&succeeds(&["--help"]));
    for format in ["OBJ", "glTF", "MGF"] {
        assert!(help.contains(format), "no {format} in\n{help}");
    }
    let solve = stdout(&succeeds(&["solve", "--help"]));
    for heading in ["Sampling:", "Stopping:", "Grouping:", "Measuring:", "Output:", "Mesh:"] {
        assert!(solve.lines().any(|l| l == heading), "no {heading} in\n{solve}");
    }
    // Defaults shown come from the constants the code uses.
    let defaults = grouprad::solver::GroupingSettings::default();
    assert!(solve.contains(&format!("(default {};", defaults.group_rays)), "{solve}");
    assert!(solve.contains(&format!("(default {})", defaults.group_sources)), "{solve}");
    // The mesh's heading ends with its options: a command's own come under "Options".
    let report = stdout(&succeeds(&["report", "--help"]));
    let (_, after_mesh) = report.split_once("Mesh:").expect("a Mesh heading");
    assert!(!after_mesh.contains("--out"), "report's --out under the mesh's heading:\n{report}");
}

/// Built without the viewer, `view` (and the bare command, which opens it) fails and says why.
#[cfg(not(feature = "viewer"))]
#[test]
fn view_without_the_viewer_fails_and_says_why() {
    fails_saying(&["view", "desk"], "this grouprad was built without the viewer");
    grouprad(&[]).failure().stderr(contains("built without the viewer")).stdout(contains("Usage:"));
}

/// A scene's refined mesh is kept: the second `info` reads it (and says so) and prints the
/// same mesh; `--remesh` refines again; a solve's JSON and summary give what preparing took.
#[test]
fn a_refined_mesh_is_kept_and_the_preparation_is_told() {
    let dir = scratch("kept-mesh");
    let run = |args: &[&str]| {
        let out = cargo_bin_cmd!("grouprad").env("GROUPRAD_CACHE", &*dir).args(args).assert().success();
        stdout(out.get_output())
    };
    let line = |text: &str, start: &str| text.lines().find(|l| l.starts_with(start)).unwrap_or_default().to_string();
    let first = run(&["info", "cornell"]);
    let again = run(&["info", "cornell"]);
    let fresh = run(&["info", "cornell", "--remesh"]);
    assert!(!line(&first, "prepared").contains("kept") && line(&again, "prepared").contains("kept"), "{again}");
    assert!(!line(&fresh, "prepared").contains("kept"), "{fresh}");
    assert_eq!(line(&first, "mesh hash"), line(&again, "mesh hash"));
    assert_eq!(line(&first, "mesh  "), line(&again, "mesh  "), "what refining did is kept too");
    assert!(std::fs::read_dir(&*dir).unwrap().any(|f| f.unwrap().file_name().to_string_lossy().ends_with(".mesh")));

    let json = dir.join("cornell.json");
    let summary = run(&["solve", "cornell", "--max-iterations", "3", "--json", json.to_str().unwrap()]);
    assert!(line(&summary, "prepared").contains("kept"), "{summary}");
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(result["preparation"]["kept_mesh"], true);
    assert!(result["preparation"]["bvh_seconds"].as_f64().unwrap() > 0.0, "{}", result["preparation"]);
}

/// Ctrl-C stops a solve after the iteration under way, and what was asked for is written from
/// the solution so far, whole: the CSV a row for every iteration, the JSON saying so, no
/// temporary file left. Until then nothing is in place.
#[cfg(unix)]
#[test]
fn an_interrupted_solve_writes_what_was_asked_for_whole() {
    let dir = scratch("interrupt");
    let (csv, json) = (dir.join("run.csv"), dir.join("run.json"));
    let child = std::process::Command::new(assert_cmd::cargo::cargo_bin!("grouprad"))
        .env("GROUPRAD_CACHE", kept())
        .args(["solve", "desk", "--fixed-mesh", "--max-seconds", "120", "--csv", csv.to_str().unwrap()])
        .args(["--json", json.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Under way once its CSV's rows are being written, beside where the CSV goes.
    let started = std::time::Instant::now();
    let writing =
        || std::fs::read_dir(&dir).unwrap().any(|e| e.unwrap().file_name().to_string_lossy().ends_with(".tmp"));
    while !writing() {
        assert!(started.elapsed().as_secs() < 60, "the solve did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    assert!(!csv.exists() && !json.exists(), "nothing in place before the solve ends");
    let signalled = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(signalled.success());
    let out = child.wait_with_output().unwrap();
    let (said, told) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{said}{told}");
    assert!(said.contains("stopped by   interrupted after"), "{said}");
    assert!(told.contains("interrupted: writing what was asked for"), "{told}");
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(result["stopped_by"], "interrupted");
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() as u64 - 1;
    assert_eq!(rows, result["iterations"].as_u64().unwrap(), "a row for every iteration");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left.len(), 2, "only the CSV and the JSON: {left:?}");
}
