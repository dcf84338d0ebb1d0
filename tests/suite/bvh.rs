//! The BVH against brute force, and closed boxes against leaks.

use glam::Vec3;
use grouprad::rng::Rng;
use grouprad::scene::{MeshSettings, PatchId, Scene, builtin};
use grouprad::trace::SceneBvh;

fn unit_sphere(rng: &mut Rng) -> Vec3 {
    let z = 2.0 * rng.next_f32() - 1.0;
    let phi = std::f32::consts::TAU * rng.next_f32();
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

fn built(name: &str) -> Scene {
    builtin::build(name, &MeshSettings::default()).unwrap().unwrap()
}

#[test]
fn closest_hits_equal_brute_force_on_random_rays() {
    for name in ["desk", "cornell"] {
        let scene = built(name);
        let bvh = SceneBvh::build(&scene);
        let bounds = scene.bounds();
        let mut rng = Rng::new(42);
        let keyboard = scene.object_by_name("keyboard").map(|id| scene.object(id).patches.clone());
        let skip = |p: PatchId| keyboard.as_ref().is_some_and(|r| r.contains(&p.0));
        let mut mismatches = 0;
        let mut hits = 0;
        for i in 0..3000 {
            let origin =
                bounds.min + (bounds.max - bounds.min) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let direction = unit_sphere(&mut rng);
            let (got, want) = if i % 2 == 0 {
                (
                    bvh.closest_hit_in(origin, direction, 0.0, f32::INFINITY, |_| false),
                    bvh.brute_force_closest_hit(origin, direction, 0.0, f32::INFINITY, |_| false),
                )
            } else {
                (
                    bvh.closest_hit_in(origin, direction, 0.0, f32::INFINITY, skip),
                    bvh.brute_force_closest_hit(origin, direction, 0.0, f32::INFINITY, skip),
                )
            };
            hits += got.is_some() as usize;
            mismatches += (got != want) as usize;
        }
        assert_eq!(mismatches, 0, "{name}: BVH and brute force disagree");
        assert!(hits > 2500, "{name}: only {hits} of 3000 rays hit");
    }
}

#[test]
fn shadow_rays_equal_brute_force() {
    let scene = built("desk");
    let bvh = SceneBvh::build(&scene);
    let mut rng = Rng::new(7);
    let patch_count = scene.patches.len() as u64;
    let mut blocked = 0;
    for _ in 0..3000 {
        let a = scene.patch(PatchId(rng.below(patch_count) as u32)).centroid;
        let b = scene.patch(PatchId(rng.below(patch_count) as u32)).centroid;
        let distance = a.distance(b);
        if distance <= 2.0 * bvh.offset() {
            continue;
        }
        let direction = (b - a) / distance;
        let brute =
            bvh.brute_force_closest_hit(a, direction, bvh.offset(), distance - bvh.offset(), |_| false).is_some();
        assert_eq!(bvh.occluded(a, b), brute, "segment {a} -> {b}");
        blocked += brute as usize;
    }
    assert!(blocked > 100 && blocked < 2900, "{blocked} of 3000 blocked: a degenerate sample");
}

#[test]
fn no_ray_leaks_out_of_a_closed_box_through_edges_or_corners() {
    for scene in
        [built("furnace"), builtin::furnace(0.5, &MeshSettings { max_edge: Some(0.13), ..Default::default() }).unwrap()]
    {
        let bvh = SceneBvh::build(&scene);
        // Aim at every mesh vertex (the corners and edges where patches meet), from many points.
        let targets: Vec<Vec3> = scene.vertices.iter().map(|v| v.position).collect();
        let mut rng = Rng::new(3);
        let mut rays = 0;
        for _ in 0..20 {
            let origin = Vec3::new(rng.range_f32(0.05, 0.95), rng.range_f32(0.05, 0.95), rng.range_f32(0.05, 0.95));
            for &target in &targets {
                let direction = (target - origin).normalize();
                let hit = bvh.closest_hit_in(origin, direction, 0.0, f32::INFINITY, |_| false);
                let hit = hit.unwrap_or_else(|| panic!("ray from {origin} to {target} leaked"));
                let point = origin + direction * hit.t;
                assert!(
                    point.min_element() > -1e-4 && point.max_element() < 1.0 + 1e-4,
                    "hit outside the box at {point}"
                );
                rays += 1;
            }
        }
        // And random directions from the centre.
        for _ in 0..20_000 {
            let direction = unit_sphere(&mut rng);
            assert!(bvh.closest_hit(Vec3::splat(0.5), direction).is_some(), "ray along {direction} leaked");
            rays += 1;
        }
        assert!(rays > 20_000);
    }
}

#[test]
fn offsets_scale_with_the_scene() {
    let scene = built("furnace");
    let small = SceneBvh::build(&scene).offset();
    let mut moved = scene.clone();
    for v in &mut moved.vertices {
        v.position = v.position * 1000.0 + Vec3::splat(1e5);
    }
    let large = SceneBvh::build(&moved).offset();
    assert!(large > small * 1000.0, "offset {small} -> {large}");
}

#[test]
fn hits_a_hair_from_the_ray_start_are_found_at_any_scale() {
    // A ray that starts a few micrometres above the floor of a furnace, heading down and
    // sideways, must hit the floor; and so in the same box shrunk to a millimetre.
    for scale in [1.0f32, 1e-3, 1e3] {
        let mut scene = built("furnace");
        for v in &mut scene.vertices {
            v.position *= scale;
        }
        let bvh = SceneBvh::build(&scene);
        let mut rng = Rng::new(11);
        for _ in 0..2000 {
            let height = rng.range_f32(1e-7, 1e-4) * scale;
            let origin = Vec3::new(rng.next_f32(), 0.0, rng.next_f32()) * scale + Vec3::Y * height;
            let mut direction = unit_sphere(&mut rng);
            direction.y = -direction.y.abs().max(0.05);
            let direction = direction.normalize();
            let got = bvh.closest_hit_in(origin, direction, 0.0, f32::INFINITY, |_| false);
            let want = bvh.brute_force_closest_hit(origin, direction, 0.0, f32::INFINITY, |_| false);
            assert!(got.is_some(), "scale {scale}: ray from {origin} along {direction} escaped");
            assert_eq!(got, want);
        }
    }
}
