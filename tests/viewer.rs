//! The viewer: its shader, the worker and its channel, picking, and the window driven through
//! egui_kittest on a real wgpu adapter (Mesa's software Vulkan driver in CI).
#![cfg(feature = "viewer")]

use std::sync::Arc;
use std::time::{Duration, Instant};

use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glam::Vec2;
use grouprad::scene::{MeshSettings, PatchId, Scene, builtin};
use grouprad::solver::{Groups, Mode, Settings, Solution, Solver, Threshold};
use grouprad::trace::SceneBvh;
use grouprad::viewer::app::ViewerApp;
use grouprad::viewer::camera::OrbitCamera;
use grouprad::viewer::pane::Pane;
use grouprad::viewer::worker::{Command, QUEUE, RunState, Worker};

fn scene(name: &str) -> Arc<Scene> {
    Arc::new(builtin::build(name, &MeshSettings::default()).unwrap().unwrap())
}

#[test]
fn the_shader_is_valid_wgsl() {
    let module = naga::front::wgsl::parse_str(grouprad::viewer::gpu::SHADER).expect("the shader parses");
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .expect("the shader validates");
    for entry in ["vs_main", "fs_main"] {
        assert!(module.entry_points.iter().any(|e| e.name == entry), "{entry} missing");
    }
}

/// A pane on `scene` with `settings`, nothing grouped, paused or running.
fn pane(scene: &Arc<Scene>, settings: Settings, running: bool) -> Pane {
    let bvh = Arc::new(SceneBvh::build(scene));
    Pane::new("", scene, &bvh, settings, Groups::none(scene), false, running, || {}).unwrap()
}

/// Drains `pane` until `done` or a minute passes.
fn poll_until(pane: &mut Pane, done: impl Fn(&Pane) -> bool) {
    let start = Instant::now();
    while !done(pane) {
        assert!(start.elapsed() < Duration::from_secs(60), "the worker did not get there");
        pane.poll();
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn a_fast_worker_leaves_a_bounded_queue_and_the_ui_ends_on_its_newest_state() {
    let furnace = scene("furnace");
    let settings = Settings {
        mode: Mode::Undirected,
        rays_per_shot: 200,
        max_iterations: Some(3000),
        seed: 4,
        ..Settings::preview()
    };
    let mut pane = pane(&furnace, settings.clone(), true);
    // The UI looks away while the worker runs hundreds of iterations.
    std::thread::sleep(Duration::from_millis(300));
    let waiting = {
        let mut count = 0;
        // Count what waits without applying it (apply afterwards, in order).
        let updates: Vec<_> = std::iter::from_fn(|| pane.poll_one().inspect(|_| count += 1)).collect();
        for u in updates {
            pane.apply(u);
        }
        count
    };
    assert!(waiting <= QUEUE, "{waiting} updates waited; the channel holds {QUEUE}");
    poll_until(&mut pane, |p| matches!(p.state, RunState::Converged | RunState::Capped));
    let iterations = pane.last().unwrap().iteration;

    // The same solve, stepped here: the UI holds exactly its state.
    let mut solver = Solver::new(furnace.clone(), settings).unwrap();
    while solver.iteration() < iterations {
        solver.step().unwrap();
    }
    let truth = Solution::of(&solver);
    let as_f32 = |v: &[glam::DVec3]| v.iter().map(|b| b.as_vec3().to_array()).collect::<Vec<_>>();
    assert_eq!(pane.patch_radiosity, as_f32(&truth.patch_radiosity));
    assert_eq!(pane.vertex_radiosity, as_f32(&truth.vertex_radiosity));
    // The curve has every iteration, in order.
    let numbers: Vec<u32> = pane.curve.iter().map(|p| p.iteration).collect();
    assert_eq!(numbers, (1..=iterations).collect::<Vec<_>>());
}

#[test]
fn pause_and_quit_stop_even_a_long_iteration() {
    let desk = scene("desk");
    // One shot of this many rays takes seconds here.
    let settings = Settings { mode: Mode::Undirected, rays_per_shot: 30_000_000, ..Settings::preview() };
    let bvh = Arc::new(SceneBvh::build(&desk));
    let worker = Worker::spawn(desk.clone(), bvh, settings, Groups::none(&desk), true, || {}).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let asked = Instant::now();
    worker.send(Command::Pause);
    let paused = loop {
        if let Some(update) = worker.drain().into_iter().find(|u| u.state == RunState::Paused) {
            break update;
        }
        assert!(asked.elapsed() < Duration::from_secs(3), "pause took more than 3 s");
        std::thread::sleep(Duration::from_millis(5));
    };
    // The abandoned shot changed nothing.
    assert!(paused.progress.is_empty());
    let asked = Instant::now();
    worker.send(Command::Play);
    std::thread::sleep(Duration::from_millis(200));
    drop(worker);
    assert!(asked.elapsed() < Duration::from_secs(3), "quitting a long shot took {:?}", asked.elapsed());
}

#[test]
fn the_pixel_of_a_key_top_picks_that_key() {
    let desk = scene("desk");
    let bvh = SceneBvh::build(&desk);
    let camera = OrbitCamera::from_camera(&desk.camera, &desk.bounds());
    let aspect = 1.6;
    let keyboard = desk.object(desk.object_by_name("keyboard").unwrap());
    // The middle key of the middle row: its top's centre, seen from the scene's camera.
    let tops: Vec<PatchId> =
        keyboard.patch_ids().filter(|&p| desk.patch(p).normal.y > 0.99 && desk.patch(p).area < 1e-3).collect();
    let key = tops[tops.len() / 2];
    let clip = camera.view_projection(aspect) * desk.patch(key).centroid.extend(1.0);
    let uv = Vec2::new(clip.x / clip.w * 0.5 + 0.5, 0.5 - clip.y / clip.w * 0.5);
    let (origin, direction) = camera.ray(uv, aspect);
    assert_eq!(bvh.closest_hit(origin, direction).map(|h| h.patch), Some(key));
}

/// Whether wgpu finds an adapter here; without one the window tests are skipped, loudly,
/// unless `GROUPRAD_REQUIRE_GPU=1` (as in CI) makes that a failure.
fn have_adapter() -> bool {
    let instance = eframe::wgpu::Instance::default();
    let future = std::pin::pin!(instance.enumerate_adapters(eframe::wgpu::Backends::all()));
    let mut future = future;
    let mut context = std::task::Context::from_waker(std::task::Waker::noop());
    let adapters = loop {
        if let std::task::Poll::Ready(a) = future.as_mut().poll(&mut context) {
            break a;
        }
        std::thread::yield_now();
    };
    if adapters.is_empty() {
        assert!(
            std::env::var("GROUPRAD_REQUIRE_GPU").as_deref() != Ok("1"),
            "no wgpu adapter, and GROUPRAD_REQUIRE_GPU=1"
        );
        eprintln!("SKIPPED: no wgpu adapter (install mesa-vulkan-drivers); set GROUPRAD_REQUIRE_GPU=1 to fail instead");
        return false;
    }
    true
}

fn harness(running: bool) -> Harness<'static, ViewerApp> {
    harness_of(scene("desk"), running)
}

/// The window on `scene`, as a first open shows it, its timings hidden for pictures that
/// repeat.
fn harness_of(scene: Arc<Scene>, running: bool) -> Harness<'static, ViewerApp> {
    Harness::builder().with_size([1280.0, 800.0]).wgpu().build_eframe(move |cc| {
        let mut app = ViewerApp::new(&cc.egui_ctx, None, scene, None, running);
        app.show_timings = false;
        app
    })
}

/// As a first open shows desk, automatic groups beside none: a single pane without groups
/// instead, as a user gets by unticking the comparison and choosing no groups.
fn one_pane_without_groups(harness: &mut Harness<'static, ViewerApp>) {
    harness.get_by_label("Compare grouped with ungrouped").click();
    harness.run_steps(2);
    harness.get_by_label("None").click();
    harness.run_steps(2);
    assert_eq!(harness.state().panes.len(), 1);
    assert!(harness.state().groups.is_empty());
}

/// Runs frames until `done`, sleeping between them so the workers get on.
fn frames_until(harness: &mut Harness<'static, ViewerApp>, done: impl Fn(&ViewerApp) -> bool) {
    let start = Instant::now();
    while !done(harness.state()) {
        assert!(start.elapsed() < Duration::from_secs(120), "the viewer did not get there");
        harness.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    harness.step();
}

/// Has every pane step `iterations` times and runs frames until all have shown the last.
fn step_every_pane(harness: &mut Harness<'static, ViewerApp>, iterations: u32) {
    for _ in 0..iterations {
        harness.state().send_all(Command::Step);
    }
    frames_until(harness, |app| app.panes.iter().all(|p| p.last().is_some_and(|l| l.iteration == iterations)));
}

#[test]
fn clicking_the_mode_switch_restarts_the_solve_in_that_mode() {
    if !have_adapter() {
        return;
    }
    let mut harness = harness(false);
    harness.run_steps(2);
    assert_eq!(harness.state().panes[0].settings.mode, Mode::Undirected);
    harness.get_by_label("Directed").click();
    harness.run_steps(2);
    let app = harness.state();
    assert_eq!(app.prefs.settings.mode, Mode::Directed);
    assert_eq!(app.panes[0].settings.mode, Mode::Directed, "the pane's worker got the new settings");
    // The grouping panel shows the rule the directed solve uses, not the undirected one's.
    let directed_rule = Threshold::ReceivedShare(grouprad::solver::grouping::RECEIVED_SHARE);
    assert_eq!(app.prefs.settings.grouping.threshold, directed_rule);
    assert_eq!(app.panes[0].settings.grouping.threshold, directed_rule);
    harness.get_by_label("Undirected").click();
    harness.run_steps(2);
    let traced = Threshold::TracedHits(grouprad::solver::grouping::TRACED_HITS);
    assert_eq!(harness.state().prefs.settings.grouping.threshold, traced);
}

#[test]
fn clicked_patches_become_a_new_group_of_exactly_them() {
    if !have_adapter() {
        return;
    }
    let mut harness = harness(false);
    harness.run_steps(2);
    one_pane_without_groups(&mut harness);
    let app = harness.state();
    let tops = key_tops(app);
    let chosen = [tops[10], tops[40]];
    let (first, second) = (pixel_of(app, chosen[0]), pixel_of(app, chosen[1]));
    click(&mut harness, first, egui::Modifiers::NONE);
    click(&mut harness, second, egui::Modifiers::SHIFT);
    let selected: Vec<PatchId> = harness.state().selection.iter().copied().collect();
    assert_eq!(selected, chosen.to_vec());
    harness.get_by_label("New group from selection").click();
    harness.run_steps(2);
    let app = harness.state();
    assert!(app.selection.is_empty(), "the new group shows in its colour, not as the selection");
    assert_eq!(app.groups.len(), 1);
    assert_eq!(app.groups.groups()[0].patches, chosen.to_vec());
    assert!(app.prefs.groups_unsaved);

    // Saved and read back, the groups are the same.
    let path = std::env::temp_dir().join(format!("grouprad-viewer-groups-{}.json", std::process::id()));
    harness.state_mut().prefs.groups_file = path.display().to_string();
    harness.state_mut().save_groups();
    assert!(!harness.state().prefs.groups_unsaved);
    let read = Groups::load(&path, &harness.state().scene).unwrap();
    assert_eq!(&read, &harness.state().groups);
}

/// The tops of desk's keys, in patch order.
fn key_tops(app: &ViewerApp) -> Vec<PatchId> {
    let keyboard = app.scene.object(app.scene.object_by_name("keyboard").unwrap());
    keyboard.patch_ids().filter(|&p| app.scene.patch(p).normal.y > 0.99 && app.scene.patch(p).area < 1e-3).collect()
}

/// Where patch `p`'s centre is drawn in the first view.
fn pixel_of(app: &ViewerApp, p: PatchId) -> egui::Pos2 {
    let rect = app.view_rects[0];
    let clip = app.prefs.camera.view_projection(rect.width() / rect.height()) * app.scene.patch(p).centroid.extend(1.0);
    egui::pos2(
        rect.left() + (clip.x / clip.w * 0.5 + 0.5) * rect.width(),
        rect.top() + (0.5 - clip.y / clip.w * 0.5) * rect.height(),
    )
}

fn click(harness: &mut Harness<'static, ViewerApp>, pos: egui::Pos2, modifiers: egui::Modifiers) {
    harness.hover_at(pos);
    harness.step();
    for pressed in [true, false] {
        harness.event_modifiers(
            egui::Event::PointerButton { pos, button: egui::PointerButton::Primary, pressed, modifiers },
            modifiers,
        );
        harness.step();
    }
    harness.run_steps(2);
}

#[test]
fn the_main_window_after_forty_iterations_matches_its_picture() {
    if !have_adapter() {
        return;
    }
    let mut harness = harness(false);
    harness.run_steps(2);
    step_every_pane(&mut harness, 40);
    // Away from the view, so nothing is hovered.
    harness.hover_at(egui::pos2(5.0, 795.0));
    harness.run_steps(3);
    // The scene is rasterised by the CPU driver, whose rounding may differ a little with the
    // CPU's vector units: a colour tolerance of 2 (YIQ distance; egui's own default is 0.6) and
    // at most 100 pixels beyond it. A change of the solve or the layout moves far more.
    let options = egui_kittest::SnapshotOptions::new().threshold(2.0).max_failed_pixels(100);
    harness.snapshot_options("desk-after-40-iterations", &options);
}

/// With a reference loaded, each update the UI applies adds a point to the pane's error curve
/// (plotted beside the unshot fraction), and the error falls as the solve goes on.
#[test]
fn a_loaded_reference_gives_each_pane_an_error_curve() {
    if !have_adapter() {
        return;
    }
    let desk = scene("desk");
    let bvh = Arc::new(grouprad::trace::SceneBvh::build(&desk));
    let method = grouprad::analysis::reference::Method::Directed(grouprad::analysis::reference::DirectedMethod {
        delta_areas: 4,
        emitter_delta_areas: 4,
        eps: 0.3,
        max_seconds: None,
        seed: 1,
    });
    let reference = grouprad::analysis::reference::Reference::compute(desk, bvh, &method, |_, _| {}).unwrap();
    let mut harness = harness(false);
    harness.state_mut().reference = Some((Arc::new(reference), "(test)".into()));
    harness.run_steps(2);
    for _ in 0..30 {
        harness.state().send_all(Command::Step);
        frames_until(&mut harness, |app| app.panes[0].state == grouprad::viewer::worker::RunState::Paused);
    }
    frames_until(&mut harness, |app| app.panes[0].last().is_some_and(|l| l.iteration == 30));
    let curve = &harness.state().panes[0].error_curve;
    assert!(curve.len() >= 2, "{} error points", curve.len());
    assert!(curve.iter().all(|(_, e)| e.is_finite() && *e > 0.0));
    assert!(curve.windows(2).all(|w| w[0].0.iteration < w[1].0.iteration), "one point per iteration reached");
    let (first, last) = (curve[0], curve[curve.len() - 1]);
    assert_eq!(last.0.iteration, 30);
    assert!(last.1 < first.1, "error {} at iteration {} but {} at 30", first.1, first.0.iteration, last.1);
    // The worst object's error, beside it at every point, is never below the scene's own: on
    // desk every patch is in a lit object, and the scene's figure is then a mean of its
    // objects', weighted by their reference's squares.
    let (app, pane) = (harness.state(), &harness.state().panes[0]);
    assert_eq!(pane.worst_curve.len(), curve.len());
    assert!(
        curve.iter().zip(&pane.worst_curve).all(|(s, w)| s.0.iteration == w.0.iteration && w.1 >= s.1 * (1.0 - 1e-9)),
        "{curve:?} against {:?}",
        pane.worst_curve
    );
    assert!(app.scene.object_by_name(&pane.worst_object).is_some(), "worst object '{}'", pane.worst_object);
}

/// A file dropped on the window.
#[derive(Debug)]
struct Dropped(std::path::PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

/// The viewer on desk, opening scenes as the command line does with the mesh as built.
fn opening_harness() -> Harness<'static, ViewerApp> {
    let mut harness = harness(false);
    let opener: grouprad::viewer::Opener = Arc::new(|spec: &str, _: grouprad::refine::Progress| {
        let scene = grouprad::scene::load(spec, &MeshSettings::default()).map_err(|e| e.to_string())?;
        Ok(grouprad::viewer::Opened { scene: Arc::new(scene), reference: None, groups: None, note: None })
    });
    harness.state_mut().opener = Some(opener);
    harness
}

/// A scene typed in, or dropped on the window, opens in place of the one shown, and goes to
/// the recent list; one that cannot be read says why in the window, which keeps its scene.
#[test]
fn scenes_open_from_the_window_and_a_bad_one_is_told_not_fatal() {
    if !have_adapter() {
        return;
    }
    let mut harness = opening_harness();
    harness.run_steps(2);
    harness.state_mut().open("no-such-scene.glb".into());
    frames_until(&mut harness, |app| !app.is_opening());
    let app = harness.state();
    assert_eq!(app.scene.name, "desk", "the scene shown stays");
    let message = app.message.clone().unwrap_or_default();
    assert!(message.contains("no-such-scene.glb: cannot read"), "{message}");
    assert!(app.recent.is_empty());

    harness.state_mut().panels.scene.path = "cornell".into();
    harness.get_by_label("Open").click();
    harness.step();
    frames_until(&mut harness, |app| app.scene.name == "cornell");
    let app = harness.state();
    assert_eq!(app.panes[0].patch_radiosity.len(), app.scene.patches.len(), "the panes solve the new scene");
    assert_eq!(app.recent, ["cornell"]);

    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("furnace.glb");
    grouprad::scene::gltf::write_glb(&scene("furnace"), None, &file).unwrap();
    harness.input_mut().dropped_files.push(Arc::new(Dropped(file.clone())));
    harness.step();
    frames_until(&mut harness, |app| app.scene.name == "furnace");
    assert_eq!(harness.state().recent, [file.display().to_string(), "cornell".into()]);
}

/// Compared with the other pane, two panes solving the same (no groups) differ nowhere: the
/// difference view is white all over; against the reference it is not.
#[test]
fn the_difference_view_is_white_where_two_solutions_agree() {
    if !have_adapter() {
        return;
    }
    let mut harness = harness(false);
    harness.run_steps(2);
    harness.get_by_label("None").click();
    harness.run_steps(2);
    assert_eq!(harness.state().panes.len(), 2);
    assert!(harness.query_by_label("Use automatic groups").is_some(), "the window says both panes solve the same");
    harness.state_mut().prefs.display.shading = grouprad::viewer::pane::Shading::Difference;
    step_every_pane(&mut harness, 5);
    harness.run_steps(2);
    for pane in &harness.state().panes {
        assert!(pane.shades.iter().all(|s| s.radiosity == [1.0; 3]), "white where the panes agree");
    }
    // Against a reference of other light (the emitters alone, all else dark) every lit patch
    // reads above it.
    let desk = harness.state().scene.clone();
    let mut reference = grouprad::analysis::reference::Reference::compute(
        desk.clone(),
        Arc::new(SceneBvh::build(&desk)),
        &grouprad::analysis::reference::Method::Directed(grouprad::analysis::reference::DirectedMethod {
            delta_areas: 1,
            emitter_delta_areas: 1,
            eps: 0.9,
            max_seconds: None,
            seed: 1,
        }),
        |_, _| {},
    )
    .unwrap();
    for (b, p) in reference.patch_radiosity.iter_mut().zip(&desk.patches) {
        *b = p.emission.as_dvec3();
    }
    harness.state_mut().reference = Some((Arc::new(reference), "(emission only)".into()));
    harness.state_mut().prefs.display.against_reference = true;
    harness.run_steps(2);
    let pane = &harness.state().panes[0];
    let red = pane.shades.iter().filter(|s| s.radiosity[0] == 1.0 && s.radiosity[2] < 0.1).count();
    assert!(red > pane.shades.len() / 2, "{red} of {} corners full red", pane.shades.len());
}

/// The window's keys: S steps, R resets, F fits the camera.
#[test]
fn the_keys_step_reset_and_fit() {
    if !have_adapter() {
        return;
    }
    let mut harness = harness(false);
    harness.run_steps(2);
    harness.key_press(egui::Key::S);
    frames_until(&mut harness, |app| app.panes[0].last().is_some_and(|l| l.iteration == 1));
    harness.key_press(egui::Key::R);
    frames_until(&mut harness, |app| app.panes[0].last().is_none());
    let before = harness.state().prefs.camera;
    harness.key_press(egui::Key::F);
    harness.run_steps(2);
    let mut fitted = before;
    fitted.fit(&harness.state().scene.bounds());
    assert_ne!(fitted, before, "the scene's camera is not the fitted one");
    assert_eq!(harness.state().prefs.camera, fitted);
}

/// The light shown, baked from the window, reads back as the pane's vertex values at the
/// exposure in use, corner by corner.
#[test]
fn the_window_bakes_the_light_it_shows() {
    if !have_adapter() {
        return;
    }
    let mut harness = harness(false);
    harness.run_steps(2);
    step_every_pane(&mut harness, 5);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("desk-light.glb");
    harness.state_mut().export(file.to_str().unwrap());
    let app = harness.state();
    assert!(
        app.message.as_deref().is_some_and(|m| m.starts_with(&format!("wrote {}", file.display()))),
        "{:?}",
        app.message
    );
    let (read, colours) = grouprad::scene::gltf::load_baked(&file, &MeshSettings::default()).unwrap();
    let colours = colours.expect("baked colours");
    let exposure = app.prefs.display.exposure;
    assert_eq!(read.patches.len(), app.scene.patches.len());
    for (shown, back) in app.scene.patches.iter().zip(&read.patches) {
        for (v, w) in shown.vertices().iter().zip(back.vertices()) {
            let expected = (glam::Vec3::from(app.panes[0].vertex_radiosity[v.index()]) * exposure).min(glam::Vec3::ONE);
            assert!(
                (colours[w.index()] - expected).abs().max_element() < 1e-6,
                "{} against {expected}",
                colours[w.index()]
            );
        }
    }
}

/// The unshot and difference views draw at their own scale, but the light's automatic exposure
/// is what the window keeps and bakes: switching to them and back, or baking from them, never
/// takes exposure 1.
#[test]
fn views_of_their_own_scale_keep_the_lights_exposure_for_the_bake() {
    if !have_adapter() {
        return;
    }
    let mut harness = harness(false);
    harness.run_steps(2);
    step_every_pane(&mut harness, 5);
    let light = harness.state().panes[0].auto_exposure();
    assert!((light - 1.0).abs() > 1e-3, "the test needs a light whose exposure is not 1: {light}");
    let dir = tempfile::tempdir().unwrap();
    for shading in [grouprad::viewer::pane::Shading::Unshot, grouprad::viewer::pane::Shading::Difference] {
        harness.state_mut().prefs.display.shading = shading;
        harness.run_steps(2);
        assert_eq!(harness.state().prefs.display.exposure, light, "{shading:?}");
        let file = dir.path().join("light.ply");
        harness.state_mut().export(file.to_str().unwrap());
        let message = harness.state().message.clone().unwrap_or_default();
        assert!(message.ends_with(&format!("exposure {light:.4})")), "{shading:?}: {message}");
    }
}

/// The pictures of the viewer the README shows, drawn from the window as a user would bring
/// it there: grouped against ungrouped, the difference view, the error curve, the view on desk
/// and keys picked by clicking. With `GROUPRAD_PICTURES=DIR` they are written there:
/// `GROUPRAD_PICTURES=docs/images cargo test --test viewer the_readme_pictures` remakes the
/// README's, so a change of the window is a command away from its pictures, never a hand-made
/// screenshot.
#[test]
fn the_readme_pictures_of_the_viewer_are_drawn_from_the_window() {
    if !have_adapter() {
        return;
    }
    let out = std::env::var_os("GROUPRAD_PICTURES").map(std::path::PathBuf::from);
    let take = |harness: &mut Harness<'static, ViewerApp>, name: &str| {
        harness.hover_at(egui::pos2(5.0, 795.0));
        harness.run_steps(3);
        let image = harness.render().expect("the window renders");
        assert!(image.width() == 1280 && image.height() == 800, "{name}: {}x{}", image.width(), image.height());
        if let Some(dir) = &out {
            let file = std::fs::File::create(dir.join(format!("{name}.png"))).unwrap();
            let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), image.width(), image.height());
            encoder.set_color(png::ColorType::Rgba);
            encoder.set_depth(png::BitDepth::Eight);
            encoder.write_header().unwrap().write_image_data(image.as_raw()).unwrap();
        }
    };
    // The main picture: desk as it first opens, automatic groups against none, side by side,
    // each measured against the reference kept with grouprad.
    let mut harness = first_open();
    assert_eq!(harness.state().panes.len(), 2);
    step_every_pane(&mut harness, 60);
    take(&mut harness, "viewer-compare");
    harness.state_mut().prefs.display.shading = grouprad::viewer::pane::Shading::Difference;
    harness.run_steps(2);
    take(&mut harness, "viewer-difference");

    // One pane with its error curve against a quick reference of the mesh it solves.
    let desk = scene("desk");
    let method = grouprad::analysis::reference::Method::Directed(grouprad::analysis::reference::DirectedMethod {
        delta_areas: 4,
        emitter_delta_areas: 16,
        eps: 0.05,
        max_seconds: None,
        seed: 1,
    });
    let bvh = Arc::new(SceneBvh::build(&desk));
    let reference = grouprad::analysis::reference::Reference::compute(desk, bvh, &method, |_, _| {}).unwrap();
    let mut harness = harness_with_reference(reference);
    one_pane_without_groups(&mut harness);
    step_every_pane(&mut harness, 60);
    let pane = &harness.state().panes[0];
    let (first, last) = (pane.error_curve[0].1, pane.error_curve.last().unwrap().1);
    assert!(last < first && first < 1.0, "the error falls from {first} to {last}: a reference of this mesh");
    take(&mut harness, "viewer-error-curve");

    // Keys picked by clicking, then made a group.
    let mut harness = self::harness(false);
    harness.run_steps(2);
    one_pane_without_groups(&mut harness);
    step_every_pane(&mut harness, 20);
    take(&mut harness, "viewer-desk");
    let app = harness.state();
    let pixels: Vec<egui::Pos2> = key_tops(app).iter().step_by(9).map(|&p| pixel_of(app, p)).collect();
    for (i, &pixel) in pixels.iter().enumerate() {
        click(&mut harness, pixel, if i == 0 { egui::Modifiers::NONE } else { egui::Modifiers::SHIFT });
    }
    assert!(harness.state().selection.len() > 5, "{} keys picked", harness.state().selection.len());
    harness.get_by_label("New group from selection").click();
    harness.state_mut().prefs.display.show_groups = true;
    harness.run_steps(2);
    assert_eq!(harness.state().groups.len(), 1);
    // The new group restarts the solve: shown once it has lit the scene again.
    step_every_pane(&mut harness, 20);
    take(&mut harness, "viewer-group-by-clicking");
}

/// The viewer as `cargo run --release` opens it on a fresh machine, paused: desk's refined
/// mesh, and the reference a store that keeps none finds (the one kept with grouprad).
fn first_open() -> Harness<'static, ViewerApp> {
    use grouprad::analysis::reference::{Method, Store};
    let empty = tempfile::tempdir().unwrap();
    let meshes = grouprad::refine::kept::KeptMeshes::new(Some(empty.path()));
    let refine = grouprad::refine::RefineSettings::default();
    let desk = grouprad::prepare::prepare(
        "desk",
        &MeshSettings::default(),
        Some(&refine),
        &meshes,
        false,
        &grouprad::refine::quietly,
    )
    .unwrap()
    .scene;
    let (reference, source) = Store::new(Some(empty.path())).kept(&desk, &Method::default()).unwrap().expect("kept");
    let mut harness = harness_of(Arc::new(desk), false);
    harness.state_mut().reference = Some((Arc::new(reference), source.display().to_string()));
    harness.run_steps(2);
    harness
}

/// The first window shows the point of the tool: automatic groups beside none, each pane's
/// error against the reference from its first update, falling as they solve.
#[test]
fn the_first_window_compares_automatic_groups_with_none_measured_from_the_start() {
    if !have_adapter() {
        return;
    }
    let mut harness = first_open();
    let app = harness.state();
    let labels: Vec<&str> = app.panes.iter().map(|p| p.label.as_str()).collect();
    assert_eq!(labels, ["grouped", "ungrouped"]);
    assert!(app.groups.len() > 10, "automatic groups: {}", app.groups.len());
    assert!(app.prefs.settings.gather.is_some() && app.prefs.settings.passes.is_none(), "the default estimator");
    step_every_pane(&mut harness, 1);
    for pane in &harness.state().panes {
        assert_eq!(
            pane.error_curve.first().map(|(at, _)| at.iteration),
            Some(1),
            "{}: measured from the first",
            pane.label
        );
    }
    for _ in 1..1000 {
        harness.state().send_all(Command::Step);
    }
    frames_until(&mut harness, |app| app.panes.iter().all(|p| p.last().is_some_and(|l| l.iteration == 1000)));
    for pane in &harness.state().panes {
        let (first, last) = (pane.error_curve[0].1, pane.error_curve.last().unwrap().1);
        assert!(last < 0.9 * first, "{}: error {first} at the first iteration, {last} at the 1000th", pane.label);
    }
}

/// The viewer on desk with `reference` loaded, paused.
fn harness_with_reference(reference: grouprad::analysis::reference::Reference) -> Harness<'static, ViewerApp> {
    let mut harness = harness(false);
    harness.state_mut().reference = Some((Arc::new(reference), "(a quick directed reference)".into()));
    harness.run_steps(2);
    harness
}

/// Preferences kept before the panel's shot had delta areas of its own hold none (the default
/// of their time); the viewer has no control for them, so it opens with today's.
#[test]
fn kept_preferences_without_the_panels_delta_areas_take_todays() {
    struct Memory(std::collections::HashMap<String, String>);
    impl eframe::Storage for Memory {
        fn get_string(&self, key: &str) -> Option<String> {
            self.0.get(key).cloned()
        }
        fn set_string(&mut self, key: &str, value: String) {
            self.0.insert(key.to_owned(), value);
        }
        fn remove_string(&mut self, key: &str) {
            self.0.remove(key);
        }
        fn flush(&mut self) {}
    }
    let desk = scene("desk");
    let ctx = egui::Context::default();
    let mut app = ViewerApp::new(&ctx, None, desk.clone(), None, false);
    let today = app.prefs.settings.emitter_delta_areas;
    assert!(today.is_some());
    let mut memory = Memory(Default::default());
    eframe::App::save(&mut app, &mut memory);
    let kept = format!("emitter_delta_areas:Some({})", today.unwrap());
    let mut replaced = false;
    for text in memory.0.values_mut() {
        let compact: String = text.chars().filter(|c| !c.is_whitespace()).collect();
        if compact.contains(&kept) {
            *text = compact.replace(&kept, "emitter_delta_areas:None");
            replaced = true;
        }
    }
    assert!(replaced, "the kept preferences name the delta areas: {:?}", memory.0);
    let reopened = ViewerApp::new(&ctx, Some(&memory), desk, None, false);
    assert_eq!(reopened.prefs.settings.emitter_delta_areas, today);
}

/// A scene opened first is prepared behind its coarse mesh: while it is, the Scene panel names
/// the stage it has reached (the opener holds on until the panel has shown it) and the
/// preview's panes do not run; then the refined scene takes the preview's place, running.
#[test]
fn the_first_scene_is_prepared_behind_its_coarse_mesh_then_solved() {
    if !have_adapter() {
        return;
    }
    let mut harness = harness(false);
    harness.run_steps(2);
    let (seen, wait) = crossbeam_channel::bounded::<()>(1);
    let kept = tempfile::tempdir().unwrap();
    let dir = kept.path().to_path_buf();
    let opener: grouprad::viewer::Opener = Arc::new(move |spec: &str, progress: grouprad::refine::Progress| {
        progress("splitting to the light: depth 1 of 4", 0.5);
        wait.recv().map_err(|e| e.to_string())?;
        let kept = grouprad::refine::kept::KeptMeshes::new(Some(&dir));
        let settings = grouprad::refine::RefineSettings::default();
        let prepared =
            grouprad::prepare::prepare(spec, &MeshSettings::default(), Some(&settings), &kept, false, progress)
                .map_err(|e| e.to_string())?;
        Ok(grouprad::viewer::Opened { scene: Arc::new(prepared.scene), reference: None, groups: None, note: None })
    });
    let coarse = harness.state().scene.patches.len();
    harness.state_mut().open_as_first("desk".into(), opener);
    let start = Instant::now();
    while harness.query_by_label("preparing desk: splitting to the light: depth 1 of 4").is_none() {
        assert!(start.elapsed() < Duration::from_secs(30), "the stage was not shown");
        harness.step();
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(harness.state().panes.iter().all(|p| p.state != RunState::Running), "the preview does not solve");
    seen.send(()).unwrap();
    frames_until(&mut harness, |app| !app.is_opening());
    let app = harness.state();
    assert!(app.scene.refinement.is_some() && app.scene.patches.len() > coarse, "the refined mesh is shown");
    assert!(app.panes.iter().all(|p| p.state == RunState::Running), "and solved");
}

/// The side bar as a first-time user meets it: the expert's knobs folded away, and every
/// control in it (buttons, boxes, radios, sliders, fields), once the folds are opened and a
/// group made, shows a hover text that says what it does.
#[test]
fn every_control_of_the_side_bar_says_what_it_does() {
    use egui::accesskit::Role;
    use egui_kittest::kittest::{NodeT, by};
    if !have_adapter() {
        return;
    }
    let mut harness = harness(false);
    harness.run_steps(2);
    harness.ctx.global_style_mut(|s| s.interaction.tooltip_delay = 0.0);
    for folded in ["rays per shot", "delta areas", "seed", "threshold"] {
        assert!(harness.query_by_label(folded).is_none(), "{folded} shows before the advanced section is opened");
    }
    harness.get_by_label("Advanced solver settings").click();
    harness.run_steps(2);
    harness.get_by_label("Advanced grouping rule").click();
    harness.run_steps(2);
    assert!(harness.query_by_label("rays per shot").is_some());
    // A hand-made group, for the controls of its row.
    let app = harness.state();
    let key = pixel_of(app, key_tops(app)[5]);
    click(&mut harness, key, egui::Modifiers::NONE);
    harness.get_by_label("New group from selection").click();
    harness.run_steps(2);
    let roles = [Role::Button, Role::CheckBox, Role::RadioButton, Role::Slider, Role::SpinButton, Role::TextInput];
    let side_bar = |rect: egui::Rect| rect.center().x < 400.0 && rect.center().y < 790.0 && rect.width() > 0.0;
    let controls: Vec<(egui::Pos2, String)> = roles
        .iter()
        .flat_map(|&role| harness.query_all(by().role(role)).collect::<Vec<_>>())
        .filter(|node| side_bar(node.rect()))
        .map(|node| {
            (node.rect().center(), format!("{:?} {:?}", node.accesskit_node().role(), node.accesskit_node().label()))
        })
        .collect();
    assert!(controls.len() > 40, "only {} controls found", controls.len());
    let mut silent = Vec::new();
    for (at, name) in &controls {
        harness.hover_at(*at);
        harness.run_steps(3);
        if harness.query_all(by().role(Role::Tooltip)).next().is_none() {
            silent.push(name.clone());
        }
        harness.hover_at(egui::pos2(5.0, 795.0));
        harness.run_steps(2);
    }
    assert!(silent.is_empty(), "{} of {} controls have no hover text: {silent:#?}", silent.len(), controls.len());
}
