//! The orbit camera of the 3D view: it turns about a target point, which can follow the vehicle.

use glam::{Mat4, Vec3, Vec4};

/// Orbit camera, z up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The point looked at (m).
    pub target: Vec3,
    /// Angle about z of the eye as seen from the target (rad).
    pub yaw: f32,
    /// Elevation of the eye above the target's horizontal plane (rad).
    pub pitch: f32,
    /// Distance from the target (m).
    pub distance: f32,
    /// Vertical field of view (rad).
    pub fov_y: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self { target: Vec3::new(0.0, 0.0, 4.0), yaw: -0.9, pitch: 0.45, distance: 16.0, fov_y: 45f32.to_radians() }
    }
}

impl Camera {
    /// Where the eye is.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cp * cy, cp * sy, sp)
    }

    /// World to clip space for a viewport of the given aspect ratio (width / height), depth in [0, 1].
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let proj = Mat4::perspective_rh(self.fov_y, aspect.max(1e-3), 0.05, 500.0);
        proj * Mat4::look_at_rh(self.eye(), self.target, Vec3::Z)
    }

    /// The pixel (x right, y down) where `world` appears in a viewport of `size` pixels, if in front.
    pub fn project(&self, world: Vec3, size: [u32; 2]) -> Option<[f32; 2]> {
        let clip = self.view_proj(size[0] as f32 / size[1] as f32) * Vec4::new(world.x, world.y, world.z, 1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.truncate() / clip.w;
        Some([(ndc.x + 1.0) * 0.5 * size[0] as f32, (1.0 - ndc.y) * 0.5 * size[1] as f32])
    }

    /// Turns the eye about the target by a mouse drag of (dx, dy) pixels.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.008;
        self.pitch = (self.pitch + dy * 0.008).clamp(-1.5, 1.5);
    }

    /// Moves the target in the view plane by a drag of (dx, dy) pixels in a viewport `height` pixels high.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let eye = self.eye();
        let forward = (self.target - eye).normalize();
        let right = forward.cross(Vec3::Z).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let scale = 2.0 * self.distance * (0.5 * self.fov_y).tan() / height.max(1.0);
        self.target += (-dx * right + dy * up) * scale;
    }

    /// Moves the eye towards (factor < 1) or away from the target.
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(0.3, 300.0);
    }
}
