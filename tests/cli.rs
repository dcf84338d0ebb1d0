//! The command line, through the real binary.

use std::path::PathBuf;
use std::process::{Command, Output};

fn grouprad(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_grouprad")).args(args).output().expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("grouprad-cli-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn scenes_lists_every_built_in() {
    let out = grouprad(&["scenes"]);
    assert!(out.status.success());
    for name in grouprad::scene::builtin::NAMES {
        assert!(stdout(&out).lines().any(|l| l.starts_with(name)), "{name} missing");
    }
}

#[test]
fn info_desk_shows_the_keyboard_with_496_quads() {
    let out = grouprad(&["info", "desk"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let keyboard = text.lines().find(|l| l.trim_start().starts_with("keyboard")).expect("a keyboard line");
    assert!(keyboard.contains("496 patches (496 quads, 0 triangles)"), "{keyboard}");
    for field in ["patches", "vertices", "objects", "emitters", "total area", "bounds", "warnings"] {
        assert!(text.contains(field), "no {field} in\n{text}");
    }
}

#[test]
fn info_on_bad_files_fails_with_the_problem_and_its_place() {
    let dir = scratch("bad");
    let nan = dir.join("nan.obj");
    std::fs::write(&nan, "v 0 0 0\nv 1 0 0\nv 0 NaN 1\nf 1 2 3\n").unwrap();
    let out = grouprad(&["info", nan.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("nan.obj:3: vertex 3 has a non-finite coordinate (0 NaN 1)"), "{}", stderr(&out));

    std::fs::write(dir.join("hot.mtl"), "newmtl hot\nKd 1.5 0.5 0.5\n").unwrap();
    let hot = dir.join("hot.obj");
    std::fs::write(&hot, "mtllib hot.mtl\nusemtl hot\nv 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 3 2\n").unwrap();
    let out = grouprad(&["info", hot.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("hot.mtl: material 'hot': reflectance Kd 1.5 0.5 0.5 is outside [0, 1)"),
        "{}",
        stderr(&out)
    );

    let out = grouprad(&["info", "no-such-scene"]);
    assert!(!out.status.success());
    assert!(stderr(&out).starts_with("error: unknown scene 'no-such-scene'"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn export_writes_obj_and_mtl_that_info_reads_back() {
    let dir = scratch("export");
    let obj = dir.join("cornell.obj");
    let out = grouprad(&["export", "cornell", obj.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(dir.join("cornell.mtl").exists());
    let from_file = grouprad(&["info", obj.to_str().unwrap()]);
    let built_in = grouprad(&["info", "cornell"]);
    let body = |o: &Output| stdout(o).lines().skip(1).collect::<Vec<_>>().join("\n");
    assert_eq!(body(&from_file), body(&built_in));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_options_are_refused() {
    let out = grouprad(&["info", "desk", "--max-edge", "-1"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--max-edge -1: must be a positive length"), "{}", stderr(&out));
}
