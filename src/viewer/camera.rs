//! The viewer's camera: orbit about a target, pan, zoom, fit to the scene or go back to the
//! scene's own camera; and the ray through a pixel, for picking. The projection and the pick
//! ray come from the same numbers, so what is under the cursor is what gets picked.

use glam::{Mat4, Vec2, Vec3};

use crate::scene::{Bounds, Camera};

/// A camera orbiting `target` at `distance`, turned by `yaw` about +y and tilted by `pitch`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbitCamera {
    pub target: Vec3,
    /// Radians about +y; 0 looks along -z.
    pub yaw: f32,
    /// Radians above the horizon the eye is raised.
    pub pitch: f32,
    pub distance: f32,
    pub fov_y_degrees: f32,
    /// The scene's size, for the near and far planes.
    pub scene_radius: f32,
}

const MAX_PITCH: f32 = 1.55;

impl OrbitCamera {
    /// The scene's own camera, as an orbit about its target.
    pub fn from_camera(camera: &Camera, bounds: &Bounds) -> OrbitCamera {
        let offset = camera.eye - camera.target;
        let distance = offset.length().max(1e-6);
        OrbitCamera {
            target: camera.target,
            yaw: offset.x.atan2(offset.z),
            pitch: (offset.y / distance).clamp(-1.0, 1.0).asin(),
            distance,
            fov_y_degrees: camera.fov_y_degrees,
            scene_radius: (bounds.diagonal() * 0.5).max(1e-6),
        }
    }

    /// The whole scene in view, seen from the current direction.
    pub fn fit(&mut self, bounds: &Bounds) {
        self.target = bounds.center();
        self.scene_radius = (bounds.diagonal() * 0.5).max(1e-6);
        self.distance = self.scene_radius / (self.fov_y_degrees.to_radians() * 0.5).sin();
    }

    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + Vec3::new(sy * cp, sp, cy * cp) * self.distance
    }

    /// Turns by a drag of `delta` pixels.
    pub fn orbit(&mut self, delta: Vec2) {
        self.yaw -= delta.x * 0.008;
        self.pitch = (self.pitch + delta.y * 0.008).clamp(-MAX_PITCH, MAX_PITCH);
    }

    /// Moves the target by a drag of `delta` pixels in a view `height` pixels high.
    pub fn pan(&mut self, delta: Vec2, height: f32) {
        let (right, up, _) = self.basis();
        let scale = 2.0 * self.distance * (self.fov_y_degrees.to_radians() * 0.5).tan() / height.max(1.0);
        self.target += (-right * delta.x + up * delta.y) * scale;
    }

    /// Moves closer by `steps` (negative: away), 10% each.
    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * 0.9f32.powf(steps)).clamp(self.scene_radius * 1e-3, self.scene_radius * 50.0);
    }

    /// Right, up and forward unit vectors.
    fn basis(&self) -> (Vec3, Vec3, Vec3) {
        let forward = (self.target - self.eye()).normalize_or(Vec3::NEG_Z);
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        (right, right.cross(forward), forward)
    }

    fn near_far(&self) -> (f32, f32) {
        let far = self.distance + 4.0 * self.scene_radius;
        (far * 1e-4, far)
    }

    /// World to clip space for a view `aspect` wide per unit high (depth 0 to 1).
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        let (near, far) = self.near_far();
        use glam::camera::rh::{proj::directx, view::look_at_mat4};
        let projection = directx::perspective(self.fov_y_degrees.to_radians(), aspect.max(1e-6), near, far);
        projection * look_at_mat4(self.eye(), self.target, Vec3::Y)
    }

    /// The ray from the eye through a point of the view, in `[0, 1]^2` from the top left.
    pub fn ray(&self, uv: Vec2, aspect: f32) -> (Vec3, Vec3) {
        let (right, up, forward) = self.basis();
        let tan_half = (self.fov_y_degrees.to_radians() * 0.5).tan();
        let x = (2.0 * uv.x - 1.0) * tan_half * aspect;
        let y = (1.0 - 2.0 * uv.y) * tan_half;
        (self.eye(), (forward + right * x + up * y).normalize())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pick_ray_lands_where_the_projection_puts_the_point() {
        let camera = OrbitCamera {
            target: Vec3::new(1.0, 0.5, -2.0),
            yaw: 0.7,
            pitch: 0.3,
            distance: 4.0,
            fov_y_degrees: 50.0,
            scene_radius: 3.0,
        };
        let aspect = 1.6;
        let point = Vec3::new(1.4, 0.2, -1.5);
        let clip = camera.view_projection(aspect) * point.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        let uv = Vec2::new((ndc.x + 1.0) * 0.5, (1.0 - ndc.y) * 0.5);
        let (origin, direction) = camera.ray(uv, aspect);
        let towards = (point - origin).normalize();
        assert!(direction.dot(towards) > 1.0 - 1e-6, "{direction} vs {towards}");
    }

    #[test]
    fn from_camera_keeps_the_eye() {
        let scene_camera = Camera {
            eye: Vec3::new(2.0, 1.5, 3.0),
            target: Vec3::new(0.5, 0.8, 0.0),
            up: Vec3::Y,
            fov_y_degrees: 45.0,
        };
        let bounds = Bounds { min: Vec3::ZERO, max: Vec3::ONE };
        let orbit = OrbitCamera::from_camera(&scene_camera, &bounds);
        assert!(orbit.eye().distance(scene_camera.eye) < 1e-5);
    }
}
