//! The built-in scenes, as code. Each is also shipped as OBJ+MTL under `assets/`, written by
//! `grouprad export` (a test checks the two have not drifted apart).
//!
//! Units are metres, y is up, and every surface is meshed only as finely as its lighting
//! needs: large walls in cells of a few decimetres, the paper's small patches as they are.

use glam::Vec3;

use super::mesh::{BoxFace, Cuboid};
use super::{Camera, Material, MeshBuilder, MeshSettings, ObjectId, Scene, SceneError};
use crate::rng::Rng;

/// The built-in scenes' names, as the command line takes them.
pub const NAMES: [&str; 6] = ["desk", "cornell", "plant", "office", "furnace", "cie-5-8"];

/// One line about each built-in scene, for `grouprad scenes`.
pub fn describe(name: &str) -> &'static str {
    match name {
        "desk" => {
            "the paper's scene: a room, a desk, a monitor with a casing of many small patches, a keyboard of 98 keys (496 quads) and a lamp above"
        }
        "cornell" => "the Cornell box, with its published dimensions and colours",
        "plant" => "a plant of 2000 leaves (4000 small patches) on a table, lit from the side by a window panel",
        "office" => {
            "an open office where grouping should pay: four desks of the desk scene (four keyboards, 392 keys), a plant of 1000 leaves, a long lamp over each row of desks"
        }
        "furnace" => "a closed 1 m box of uniform reflectance 0.5 with a small emitter of 1 W: sum B*A = 1/(1-rho)",
        "cie-5-8" => {
            "CIE 171:2006 test 5.8: a 4 m cube of reflectance 0.5 with a 1000 W near-isotropic source at its centre"
        }
        _ => "",
    }
}

/// Builds the named built-in scene, or `None` if there is no such scene.
pub fn build(name: &str, settings: &MeshSettings) -> Option<Result<Scene, SceneError>> {
    let scene = match name {
        "desk" => desk(settings),
        "cornell" => cornell(settings),
        "plant" => plant(DEFAULT_LEAVES, settings),
        "office" => office(settings),
        "furnace" => furnace(0.5, settings),
        "cie-5-8" => cie_5_8(0.5, CIE_CELL, settings),
        _ => return None,
    };
    Some(scene.map(|mut s| {
        s.name = name.to_string();
        s
    }))
}

const WALL: Material = Material::diffuse(0.70, 0.68, 0.63);
const CEILING: Material = Material::diffuse(0.80, 0.80, 0.78);
const FLOOR: Material = Material::diffuse(0.42, 0.36, 0.30);
const WOOD: Material = Material::diffuse(0.55, 0.40, 0.25);
const METAL: Material = Material::diffuse(0.35, 0.35, 0.36);
const PLASTIC: Material = Material::diffuse(0.62, 0.60, 0.54);
const KEYCAP: Material = Material::diffuse(0.68, 0.66, 0.60);
const SCREEN: Material = Material::diffuse(0.06, 0.07, 0.08);
const LEAF: Material = Material::diffuse(0.12, 0.42, 0.10);
const POT: Material = Material::diffuse(0.55, 0.27, 0.15);

fn warm_light(radiosity: f32) -> Material {
    Material::emitter(Vec3::splat(0.0), Vec3::new(1.0, 0.94, 0.82) * radiosity)
}

/// A room of `size` with its floor at y = 0, made of three objects: floor, ceiling, walls.
fn add_room(b: &mut MeshBuilder, size: Vec3, max_edge: f32) {
    let room = Cuboid::from_min_max(Vec3::ZERO, size);
    let floor = b.object("floor");
    let ceiling = b.object("ceiling");
    let walls = b.object("walls");
    for face in BoxFace::ALL {
        let [a, bb, c, d] = room.face_corners(face);
        let (object, material) = match face {
            BoxFace::NegY => (floor, FLOOR),
            BoxFace::PosY => (ceiling, CEILING),
            _ => (walls, WALL),
        };
        // Reversed winding: the room is seen from inside.
        b.grid_max_edge(object, [a, d, c, bb], max_edge, material);
    }
}

/// A table or desk: a top and four legs standing on the floor.
fn add_table(b: &mut MeshBuilder, object: ObjectId, center_xz: [f32; 2], top: Vec3, height: f32, material: Material) {
    let [x, z] = center_xz;
    let thickness = top.y;
    let top_box = Cuboid::new(Vec3::new(x, height - thickness * 0.5, z), Vec3::new(top.x, thickness, top.z) * 0.5);
    b.cuboid(object, top_box, &BoxFace::ALL, Some(0.1), material);
    let leg = 0.05;
    let leg_height = height - thickness;
    for (sx, sz) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let center = Vec3::new(x + sx * (top.x * 0.5 - leg), leg_height * 0.5, z + sz * (top.z * 0.5 - leg));
        let leg_box = Cuboid::new(center, Vec3::new(leg * 0.5, leg_height * 0.5, leg * 0.5));
        b.cuboid(object, leg_box, &BoxFace::NO_BOTTOM, Some(0.1), material);
    }
}

/// A lamp: a housing with its emitting face towards `facing` (down or sideways).
fn add_panel_light(b: &mut MeshBuilder, housing: Cuboid, emitting: BoxFace, radiosity: f32) {
    let lamp = b.object("lamp");
    let faces: Vec<BoxFace> = BoxFace::ALL.into_iter().filter(|f| *f != emitting).collect();
    b.cuboid(lamp, housing, &faces, None, METAL);
    let light = b.object("light");
    b.polygon(light, &housing.face_corners(emitting), warm_light(radiosity));
}

/// Number of keys on the desk scene's keyboard: 98 keys of 5 quads and a base of 6 make the
/// paper's 496 quads (and, with no vertex shared across creases, its 1984 vertices).
pub const KEYBOARD_KEYS: usize = 98;

/// The paper's scene: a light above a computer on a desk.
pub fn desk(settings: &MeshSettings) -> Result<Scene, SceneError> {
    let mut b = MeshBuilder::new("desk");
    let room = Vec3::new(4.0, 2.8, 4.0);
    add_room(&mut b, room, 0.25);
    add_workstation(&mut b, Vec3::ZERO, "");

    // A panel lamp 1.2 m above the desk top.
    let housing = Cuboid::new(Vec3::new(2.0, 2.0, 0.9), Vec3::new(0.3, 0.02, 0.3));
    add_panel_light(&mut b, housing, BoxFace::NegY, 20.0);

    b.set_camera(Camera {
        eye: Vec3::new(2.85, 1.45, 2.15),
        target: Vec3::new(2.0, 0.88, 0.9),
        up: Vec3::Y,
        fov_y_degrees: 50.0,
    });
    b.build(settings)
}

/// The desk scene's desk, monitor and keyboard, moved by `shift` (zero: where the desk scene
/// has them, to the bit), as objects named `desk`, `monitor_casing`, `monitor_screen` and
/// `keyboard` followed by `suffix`.
fn add_workstation(b: &mut MeshBuilder, shift: Vec3, suffix: &str) {
    let at = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) + shift;
    let desk_height = 0.76;
    let desk = b.object(&format!("desk{suffix}"));
    add_table(b, desk, [2.0 + shift.x, 0.9 + shift.z], Vec3::new(1.6, 0.04, 0.8), desk_height, WOOD);

    // The monitor: a casing of many small patches on a stand, its screen one patch.
    let casing = b.object(&format!("monitor_casing{suffix}"));
    let stand = Cuboid::from_min_max(at(1.89, desk_height, 0.64), at(2.11, desk_height + 0.04, 0.86));
    b.cuboid(casing, stand, &BoxFace::NO_BOTTOM, Some(0.04), PLASTIC);
    let (x0, x1, y0, y1, z0, z1) = (1.8, 2.2, desk_height + 0.04, desk_height + 0.40, 0.55, 0.95);
    let body = Cuboid::from_min_max(at(x0, y0, z0), at(x1, y1, z1));
    let sides = [BoxFace::PosX, BoxFace::NegX, BoxFace::PosY, BoxFace::NegY, BoxFace::NegZ];
    b.cuboid(casing, body, &sides, Some(0.04), PLASTIC);
    // The front: a bezel of four strips around the screen, all in the plane z = z1.
    let (sx0, sx1, sy0, sy1) = (1.84, 2.16, y0 + 0.07, y0 + 0.31);
    let front = |xa: f32, xb: f32, ya: f32, yb: f32| [at(xa, ya, z1), at(xb, ya, z1), at(xb, yb, z1), at(xa, yb, z1)];
    for strip in [front(x0, x1, y0, sy0), front(x0, x1, sy1, y1), front(x0, sx0, sy0, sy1), front(sx1, x1, sy0, sy1)] {
        b.grid_max_edge(casing, strip, 0.04, PLASTIC);
    }
    let screen = b.object(&format!("monitor_screen{suffix}"));
    b.polygon(screen, &front(sx0, sx1, sy0, sy1), SCREEN);

    // The keyboard: a base and 14 x 7 keys of 5 quads each (no bottoms).
    let keyboard = b.object(&format!("keyboard{suffix}"));
    let base_top = desk_height + 0.02;
    let base = Cuboid::from_min_max(at(1.85, desk_height, 1.03), at(2.15, base_top, 1.17));
    b.cuboid(keyboard, base, &BoxFace::ALL, None, PLASTIC);
    let (columns, rows) = (14, 7);
    debug_assert_eq!(columns * rows, KEYBOARD_KEYS);
    let (pitch_x, pitch_z) = (0.0195, 0.0175);
    let (cap_x, cap_z, cap_height) = (0.016, 0.014, 0.008);
    let origin_x = 2.0 - pitch_x * (columns as f32 - 1.0) * 0.5;
    let origin_z = 1.10 - pitch_z * (rows as f32 - 1.0) * 0.5;
    for row in 0..rows {
        for column in 0..columns {
            let center =
                at(origin_x + pitch_x * column as f32, base_top + cap_height * 0.5, origin_z + pitch_z * row as f32);
            let key = Cuboid::new(center, Vec3::new(cap_x, cap_height, cap_z) * 0.5);
            b.cuboid(keyboard, key, &BoxFace::NO_BOTTOM, None, KEYCAP);
        }
    }
}

/// Orders a polygon's corners so that its normal points towards `toward` (`facing = true`) or
/// away from it.
fn oriented(mut points: Vec<Vec3>, toward: Vec3, facing: bool) -> Vec<Vec3> {
    let (_, normal) = super::mesh::polygon_area_normal(&points);
    let center = points.iter().copied().sum::<Vec3>() / points.len() as f32;
    let points_toward = normal.as_vec3().dot(toward - center) > 0.0;
    if points_toward != facing {
        points.reverse();
    }
    points
}

/// The Cornell box, from the published measurements (millimetres, here in metres), with the
/// usual RGB reflectances of its white, red and green paint and its light.
pub fn cornell(settings: &MeshSettings) -> Result<Scene, SceneError> {
    let mm = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) * 0.001;
    let white = Material::diffuse(0.725, 0.71, 0.68);
    let red = Material::diffuse(0.63, 0.065, 0.05);
    let green = Material::diffuse(0.14, 0.45, 0.091);
    let light = Material::emitter(Vec3::splat(0.78), Vec3::new(17.0, 12.0, 4.0) * std::f32::consts::PI);
    let inside = mm(278.0, 274.4, 279.6);
    let cell = 0.05;

    let mut b = MeshBuilder::new("cornell");
    let walls: [(&str, Material, [Vec3; 4]); 4] = [
        ("floor", white, [mm(552.8, 0.0, 0.0), mm(0.0, 0.0, 0.0), mm(0.0, 0.0, 559.2), mm(549.6, 0.0, 559.2)]),
        (
            "back_wall",
            white,
            [mm(549.6, 0.0, 559.2), mm(0.0, 0.0, 559.2), mm(0.0, 548.8, 559.2), mm(556.0, 548.8, 559.2)],
        ),
        ("right_wall", green, [mm(0.0, 0.0, 559.2), mm(0.0, 0.0, 0.0), mm(0.0, 548.8, 0.0), mm(0.0, 548.8, 559.2)]),
        (
            "left_wall",
            red,
            [mm(552.8, 0.0, 0.0), mm(549.6, 0.0, 559.2), mm(556.0, 548.8, 559.2), mm(556.0, 548.8, 0.0)],
        ),
    ];
    for (name, material, corners) in walls {
        let object = b.object(name);
        let p = oriented(corners.to_vec(), inside, true);
        b.grid_max_edge(object, [p[0], p[1], p[2], p[3]], cell, material);
    }
    // The ceiling, in four strips around the light so that nothing overlaps.
    let ceiling = b.object("ceiling");
    let y = 548.8;
    let rect = |x0: f32, x1: f32, z0: f32, z1: f32| [mm(x0, y, z0), mm(x1, y, z0), mm(x1, y, z1), mm(x0, y, z1)];
    for strip in [
        rect(0.0, 556.0, 0.0, 227.0),
        rect(0.0, 556.0, 332.0, 559.2),
        rect(0.0, 213.0, 227.0, 332.0),
        rect(343.0, 556.0, 227.0, 332.0),
    ] {
        let p = oriented(strip.to_vec(), inside, true);
        b.grid_max_edge(ceiling, [p[0], p[1], p[2], p[3]], cell, white);
    }
    let lamp = b.object("light");
    b.polygon(lamp, &oriented(rect(213.0, 343.0, 227.0, 332.0).to_vec(), inside, true), light);

    let blocks: [(&str, [[f32; 3]; 4], f32); 2] = [
        ("short_block", [[130.0, 0.0, 65.0], [82.0, 0.0, 225.0], [240.0, 0.0, 272.0], [290.0, 0.0, 114.0]], 165.0),
        ("tall_block", [[423.0, 0.0, 247.0], [265.0, 0.0, 296.0], [314.0, 0.0, 456.0], [472.0, 0.0, 406.0]], 330.0),
    ];
    for (name, footprint, height) in blocks {
        let object = b.object(name);
        let base: Vec<Vec3> = footprint.iter().map(|p| mm(p[0], 0.0, p[2])).collect();
        let top: Vec<Vec3> = base.iter().map(|p| *p + Vec3::Y * height * 0.001).collect();
        let center = (base.iter().chain(&top).copied().sum::<Vec3>()) / 8.0;
        let top_face = oriented(top.clone(), center, false);
        b.grid_max_edge(object, [top_face[0], top_face[1], top_face[2], top_face[3]], cell, white);
        for i in 0..4 {
            let j = (i + 1) % 4;
            let side = oriented(vec![base[i], base[j], top[j], top[i]], center, false);
            b.grid_max_edge(object, [side[0], side[1], side[2], side[3]], cell, white);
        }
    }
    b.set_camera(Camera {
        eye: mm(278.0, 273.0, -800.0),
        target: mm(278.0, 273.0, 0.0),
        up: Vec3::Y,
        fov_y_degrees: 39.3,
    });
    b.build(settings)
}

/// Leaves on the default plant.
pub const DEFAULT_LEAVES: usize = 2000;

/// A plant of `leaves` leaves (two small quads each, bent along the midrib) in a pot on a
/// table, lit from the side by a panel on the wall. Leaf size shrinks with the count so that
/// the foliage's area stays that of the default plant. The leaves are placed by a seeded random
/// generator, so a leaf count always gives the same plant.
pub fn plant(leaves: usize, settings: &MeshSettings) -> Result<Scene, SceneError> {
    let mut b =
        MeshBuilder::new(if leaves == DEFAULT_LEAVES { "plant".to_string() } else { format!("plant-{leaves}") });
    add_room(&mut b, Vec3::new(4.0, 3.0, 4.0), 0.25);
    let table = b.object("table");
    let table_height = 0.74;
    add_table(&mut b, table, [2.0, 2.0], Vec3::new(1.0, 0.04, 1.0), table_height, WOOD);

    add_plant(&mut b, leaves, Vec3::ZERO, "", 0x5eed_1eaf);

    // Daylight from a panel on the wall at x = 0, facing the table.
    let panel = Cuboid::from_min_max(Vec3::new(0.0, 1.0, 1.4), Vec3::new(0.02, 2.0, 2.6));
    add_panel_light(&mut b, panel, BoxFace::PosX, 12.0);

    b.set_camera(Camera {
        eye: Vec3::new(3.4, 1.6, 3.3),
        target: Vec3::new(1.95, 1.15, 1.95),
        up: Vec3::Y,
        fov_y_degrees: 45.0,
    });
    b.build(settings)
}

/// The plant scene's potted plant of `leaves` leaves (its pot on the table top at height 0.74,
/// centred on x = z = 2), moved by `shift` (zero: to the bit where the plant scene has it), as
/// objects `pot`, `stem` and `leaves` followed by `suffix`; `seed` places the leaves.
fn add_plant(b: &mut MeshBuilder, leaves: usize, shift: Vec3, suffix: &str, seed: u64) {
    let place = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) + shift;
    let table_height = 0.74;
    let pot = b.object(&format!("pot{suffix}"));
    let pot_box = Cuboid::from_min_max(place(1.9, table_height, 1.9), place(2.1, table_height + 0.18, 2.1));
    b.cuboid(pot, pot_box, &BoxFace::NO_BOTTOM, Some(0.05), POT);
    let stem = b.object(&format!("stem{suffix}"));
    let crown_height = table_height + 0.55;
    let crown = place(2.0, crown_height, 2.0);
    let stem_box = Cuboid::from_min_max(place(1.99, table_height + 0.18, 1.99), place(2.01, crown_height, 2.01));
    b.cuboid(stem, stem_box, &BoxFace::NO_BOTTOM, None, LEAF);

    // Leaves fill a squashed sphere around the crown; each faces roughly outward and up.
    let foliage = b.object(&format!("leaves{suffix}"));
    let mut rng = Rng::new(seed);
    // More leaves are smaller leaves: the canopy keeps its size and leaf area, so a larger
    // count is a finer mesh of the same plant, not a denser thicket.
    let scale = (DEFAULT_LEAVES as f32 / leaves.max(1) as f32).sqrt();
    let (length, width) = (0.07 * scale, 0.035 * scale);
    for _ in 0..leaves {
        let (u, v, w) = (rng.next_f32(), rng.next_f32(), rng.next_f32());
        let theta = std::f32::consts::TAU * u;
        let z = 2.0 * v - 1.0;
        let r_xy = (1.0 - z * z).max(0.0).sqrt();
        let radial = Vec3::new(r_xy * theta.cos(), z, r_xy * theta.sin());
        let radius = 0.32 * w.cbrt();
        let center = crown + Vec3::new(radial.x * radius, radial.y * radius * 0.7 + 0.05, radial.z * radius);
        // Leaf axis: outward and a little down; leaf normal: up-ish, tilted by the axis.
        let jitter = Vec3::new(rng.range_f32(-0.5, 0.5), rng.range_f32(-0.3, 0.3), rng.range_f32(-0.5, 0.5));
        let axis = (Vec3::new(radial.x, -0.25, radial.z) + jitter).normalize_or(Vec3::X);
        let side = axis.cross(Vec3::Y).normalize_or(Vec3::Z);
        let normal = side.cross(axis).normalize();
        let base = center - axis * (length * 0.5);
        let tip = center + axis * (length * 0.5);
        // Each half is a planar quad hinged on the midrib, folded 20 degrees down from the leaf
        // plane: the two halves meet below the crease angle and share their midrib vertices.
        let fold = 20f32.to_radians();
        for direction in [side, -side] {
            let out = direction * fold.cos() - normal * fold.sin();
            let edge = |at: f32| base + axis * (length * at) + out * (width * 0.5);
            let mut half = vec![base, edge(0.3), edge(0.7), tip];
            if super::mesh::polygon_area_normal(&half).1.as_vec3().dot(normal) < 0.0 {
                half.reverse();
            }
            b.polygon(foliage, &half, LEAF);
        }
    }
}

/// Leaves of the office's plant.
pub const OFFICE_LEAVES: usize = 1000;

/// A large scene of many small patches: a 6 x 3 x 6 m room with two rows of two desks of the
/// desk scene (each with its monitor and keyboard, objects numbered 1 to 4), a long lamp over
/// each row, and a plant standing on the floor in the aisle between the rows.
pub fn office(settings: &MeshSettings) -> Result<Scene, SceneError> {
    let mut b = MeshBuilder::new("office");
    add_room(&mut b, Vec3::new(6.0, 3.0, 6.0), 0.25);
    let rows = [0.5f32, 3.0];
    let mut desk = 0;
    for z in rows {
        for x in [-0.6f32, 2.6] {
            desk += 1;
            add_workstation(&mut b, Vec3::new(x, 0.0, z), &format!("_{desk}"));
        }
    }
    add_plant(&mut b, OFFICE_LEAVES, Vec3::new(1.0, -0.74, 0.65), "", 0x0ff1_ce00);
    for z in rows {
        let housing = Cuboid::new(Vec3::new(3.0, 2.4, 0.9 + z), Vec3::new(2.2, 0.02, 0.2));
        add_panel_light(&mut b, housing, BoxFace::NegY, 12.0);
    }
    b.set_camera(Camera {
        eye: Vec3::new(5.6, 2.3, 5.6),
        target: Vec3::new(2.8, 0.8, 2.4),
        up: Vec3::Y,
        fov_y_degrees: 60.0,
    });
    b.build(settings)
}

/// A closed box of uniform reflectance `rho` (every surface, the emitter's too) with a 1 W
/// emitter in the middle of its ceiling: at convergence `sum B*A = 1 / (1 - rho)`.
pub fn furnace(rho: f32, settings: &MeshSettings) -> Result<Scene, SceneError> {
    let cell_area = (1.0 / FURNACE_CELLS as f32).powi(2);
    let wall = Material::diffuse(rho, rho, rho);
    let emitter = Material::emitter(Vec3::splat(rho), Vec3::splat(1.0 / cell_area));
    gridded_box(
        format!("furnace-{rho}"),
        settings,
        |face, centre| {
            if face == BoxFace::PosY && centre { emitter } else { wall }
        },
    )
}

/// The furnace's box with every patch emitting 1 W/m^2 and reflecting `rho`: each patch's
/// radiosity is exactly `1 / (1 - rho)`, the rows of a closed box's form factors summing to one.
pub fn glowing_furnace(rho: f32, settings: &MeshSettings) -> Result<Scene, SceneError> {
    let glowing = Material::emitter(Vec3::splat(rho), Vec3::ONE);
    gridded_box(format!("glowing-furnace-{rho}"), settings, |_, _| glowing)
}

/// Cells per side of a furnace's faces.
const FURNACE_CELLS: u32 = 5;

/// A unit cube seen from inside, each face in `FURNACE_CELLS`^2 patches whose material
/// `material(face, is the face's centre cell)` gives.
fn gridded_box(
    name: String,
    settings: &MeshSettings,
    material: impl Fn(BoxFace, bool) -> Material,
) -> Result<Scene, SceneError> {
    let mut b = MeshBuilder::new(name);
    let cells = FURNACE_CELLS;
    let object = b.object("box");
    let cube = Cuboid::from_min_max(Vec3::ZERO, Vec3::ONE);
    for face in BoxFace::ALL {
        let [a, bb, c, d] = cube.face_corners(face);
        let corners = [a, d, c, bb];
        let point = |i: u32, j: u32| {
            let (s, t) = (i as f32 / cells as f32, j as f32 / cells as f32);
            corners[0].lerp(corners[1], s).lerp(corners[3].lerp(corners[2], s), t)
        };
        for j in 0..cells {
            for i in 0..cells {
                let centre = i == cells / 2 && j == cells / 2;
                let corners = [point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1)];
                b.polygon(object, &corners, material(face, centre));
            }
        }
    }
    b.set_camera(Camera {
        eye: Vec3::new(0.5, 0.5, 0.98),
        target: Vec3::new(0.5, 0.45, 0.0),
        up: Vec3::Y,
        fov_y_degrees: 90.0,
    });
    b.build(settings)
}

/// Power of the `cie-5-8` source, in watts (or lumens: the test is linear).
pub const CIE_SOURCE_POWER: f32 = 1000.0;
/// Wall cells of the built-in `cie-5-8`, in metres.
pub const CIE_CELL: f32 = 0.25;
/// Radius of the `cie-5-8` source.
pub const CIE_SOURCE_RADIUS: f32 = 0.02;

/// CIE 171:2006 test case 5.8: a 4 m cube of uniform reflectance `rho` with an isotropic point
/// source at its centre. The point source is modelled as a small sphere (an 80-face icosphere
/// of 2 cm radius) whose faces all emit the same radiosity outward, `CIE_SOURCE_POWER` in all,
/// and reflect nothing: it is 5e-5 of the surface, too small to matter to the light that
/// returns. The walls are cut into square cells of side `cell` (the built-in: [`CIE_CELL`]).
/// The indirect illuminance on the walls is `rho * Phi / (S * (1 - rho))` with `S = 96 m^2`.
pub fn cie_5_8(rho: f32, cell: f32, settings: &MeshSettings) -> Result<Scene, SceneError> {
    let mut b = MeshBuilder::new(format!("cie-5-8-{rho}"));
    let side = 4.0;
    let object = b.object("cube");
    let cube = Cuboid::from_min_max(Vec3::ZERO, Vec3::splat(side));
    let wall = Material::diffuse(rho, rho, rho);
    for face in BoxFace::ALL {
        let [a, bb, c, d] = cube.face_corners(face);
        b.grid_max_edge(object, [a, d, c, bb], cell, wall);
    }
    let triangles = icosphere(Vec3::splat(side * 0.5), CIE_SOURCE_RADIUS, 1);
    let area: f64 = triangles.iter().map(|t| super::mesh::polygon_area_normal(t).0).sum();
    let source = b.object("source");
    let material = Material::emitter(Vec3::ZERO, Vec3::splat((CIE_SOURCE_POWER as f64 / area) as f32));
    for t in &triangles {
        b.polygon(source, t, material);
    }
    b.set_camera(Camera {
        eye: Vec3::new(2.0, 2.0, 3.95),
        target: Vec3::new(2.0, 1.8, 0.0),
        up: Vec3::Y,
        fov_y_degrees: 90.0,
    });
    b.build(settings)
}

/// An icosahedron subdivided `levels` times and pushed onto a sphere: `20 * 4^levels`
/// triangles, counter-clockwise seen from outside.
pub fn icosphere(center: Vec3, radius: f32, levels: u32) -> Vec<[Vec3; 3]> {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let v = [
        Vec3::new(-1.0, t, 0.0),
        Vec3::new(1.0, t, 0.0),
        Vec3::new(-1.0, -t, 0.0),
        Vec3::new(1.0, -t, 0.0),
        Vec3::new(0.0, -1.0, t),
        Vec3::new(0.0, 1.0, t),
        Vec3::new(0.0, -1.0, -t),
        Vec3::new(0.0, 1.0, -t),
        Vec3::new(t, 0.0, -1.0),
        Vec3::new(t, 0.0, 1.0),
        Vec3::new(-t, 0.0, -1.0),
        Vec3::new(-t, 0.0, 1.0),
    ]
    .map(Vec3::normalize);
    let faces = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[Vec3; 3]> = faces.iter().map(|f| [v[f[0]], v[f[1]], v[f[2]]]).collect();
    for _ in 0..levels {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                let (ab, bc, ca) = ((a + b).normalize(), (b + c).normalize(), (c + a).normalize());
                [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
            })
            .collect();
    }
    tris.iter().map(|t| t.map(|p| center + p * radius)).collect()
}
