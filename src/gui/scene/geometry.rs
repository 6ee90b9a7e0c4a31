//! What the 3D view draws, built on the CPU each frame as plain vertex lists.

use bytemuck::{Pod, Zeroable};
use glam::{DQuat, DVec3, Quat, Vec3};

use super::style::{BELIEF_COLOR, BODY_AXES, FAULT_COLOR, GRID, GRID_AXIS, GRID_MAJOR, SHADOW, SHADOW_LEG};
use crate::support::mesh::Mesh;

/// One vertex: world position, normal (zero for unlit lines) and linear RGBA colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 4],
}

/// Linear RGBA from 8-bit sRGB.
pub fn srgb(c: [u8; 3], alpha: f32) -> [f32; 4] {
    let lin = |v: u8| {
        let v = f32::from(v) / 255.0;
        if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) }
    };
    [lin(c[0]), lin(c[1]), lin(c[2]), alpha]
}

/// Triangles and lines of one frame.
#[derive(Clone, Debug, Default)]
pub struct Geometry {
    pub triangles: Vec<Vertex>,
    pub lines: Vec<Vertex>,
}

impl Geometry {
    /// A line segment.
    pub fn line(&mut self, a: Vec3, b: Vec3, color: [f32; 4]) {
        self.lines.push(Vertex { position: a.into(), normal: [0.0; 3], color });
        self.lines.push(Vertex { position: b.into(), normal: [0.0; 3], color });
    }

    /// A polyline through `points`, each segment coloured by its start point's colour.
    pub fn polyline(&mut self, points: &[Vec3], color: impl Fn(usize) -> [f32; 4]) {
        for (i, w) in points.windows(2).enumerate() {
            let c = color(i);
            self.line(w[0], w[1], c);
        }
    }

    /// The ground grid on z = 0: `extent` metres each way, a line every `spacing` metres.
    pub fn grid(&mut self, center: Vec3, extent: f32, spacing: f32) {
        let n = (extent / spacing).round() as i32;
        let (cx, cy) = ((center.x / spacing).round() * spacing, (center.y / spacing).round() * spacing);
        for i in -n..=n {
            let major = i % 2 == 0;
            let c = if i == 0 {
                srgb(GRID_AXIS, 1.0)
            } else if major {
                srgb(GRID_MAJOR, 1.0)
            } else {
                srgb(GRID, 1.0)
            };
            let o = i as f32 * spacing;
            self.line(Vec3::new(cx + o, cy - extent, 0.0), Vec3::new(cx + o, cy + extent, 0.0), c);
            self.line(Vec3::new(cx - extent, cy + o, 0.0), Vec3::new(cx + extent, cy + o, 0.0), c);
        }
    }

    /// An arrow from `origin` along `vector`, with a two-stroke head.
    pub fn arrow(&mut self, origin: Vec3, vector: Vec3, color: [f32; 4]) {
        let len = vector.length();
        if len < 1e-4 {
            return;
        }
        let tip = origin + vector;
        let dir = vector / len;
        let side = dir.cross(if dir.z.abs() < 0.9 { Vec3::Z } else { Vec3::X }).normalize();
        let head = 0.2 * len.min(1.0);
        self.line(origin, tip, color);
        self.line(tip, tip - head * dir + 0.5 * head * side, color);
        self.line(tip, tip - head * dir - 0.5 * head * side, color);
    }

    /// The quadrotor mesh at `pose` (position, attitude), turned by `turn` degrees about body z onto the
    /// frame's arms, rotor i turned by `rotor_angles[i]` about its own axis and
    /// tinted towards [`FAULT_COLOR`] as its effectiveness `effectiveness[i]` falls below 1, and its body axes; with `shadow`, its
    /// projection on the ground and a drop line.
    pub fn quadrotor(
        &mut self,
        mesh: &Mesh,
        (position, q): (DVec3, DQuat),
        (turn, rotor_angles): (f64, [f32; crate::model::MAX_ROTORS]),
        effectiveness: crate::model::PerRotor,
        shadow: bool,
    ) {
        let attitude = Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32);
        let rotation = attitude * Quat::from_rotation_z(turn.to_radians() as f32);
        let origin = position.as_vec3();
        let start = self.triangles.len();
        for part in &mesh.parts {
            let rotor = part
                .name
                .strip_prefix("rotor")
                .and_then(|i| i.parse::<usize>().ok())
                .map(|i| (i - 1).min(crate::model::MAX_ROTORS - 1));
            let spin = rotor.map(|i| {
                let c = part.centroid();
                (Vec3::new(c[0], c[1], 0.0), Quat::from_rotation_z(rotor_angles[i]))
            });
            let mut color = srgb(part.color(), 1.0);
            if let Some(i) = rotor {
                // Healthy keeps the mesh's colour (the front rotor is red); a stopped rotor is magenta.
                let loss = (1.0 - effectiveness[i]).clamp(0.0, 1.0) as f32;
                let fault = srgb(FAULT_COLOR, 1.0);
                color = std::array::from_fn(|k| (1.0 - loss) * color[k] + loss * fault[k]);
            }
            for (p, n) in part.positions.iter().zip(&part.normals) {
                let (mut p, mut n) = (Vec3::from(*p), Vec3::from(*n));
                if let Some((axis, turn)) = spin {
                    p = axis + turn * (p - axis);
                    n = turn * n;
                }
                let world = origin + rotation * p;
                self.triangles.push(Vertex { position: world.into(), normal: (rotation * n).into(), color });
            }
        }
        if shadow {
            let shade = srgb(SHADOW, 1.0);
            let flat: Vec<Vertex> = self.triangles[start..]
                .iter()
                .map(|v| Vertex {
                    position: [v.position[0], v.position[1], 0.003],
                    normal: [0.0, 0.0, 1.0],
                    color: shade,
                })
                .collect();
            self.triangles.extend(flat);
            self.line(origin, Vec3::new(origin.x, origin.y, 0.0), srgb(SHADOW_LEG, 1.0));
        }
        let axes = [(Vec3::X, BODY_AXES[0]), (Vec3::Y, BODY_AXES[1]), (Vec3::Z, BODY_AXES[2])];
        for (axis, c) in axes {
            self.line(origin, origin + attitude * axis * 0.35, srgb(c, 1.0));
        }
    }

    /// The vehicle as the flight computer believes it is: the mesh at the believed pose in one translucent
    /// colour, with its body axes, beside the true one.
    pub fn ghost(&mut self, mesh: &Mesh, (position, q): (DVec3, DQuat), turn: f64) {
        let attitude = Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32);
        let rotation = attitude * Quat::from_rotation_z(turn.to_radians() as f32);
        let origin = position.as_vec3();
        let color = srgb(BELIEF_COLOR, 0.35);
        for part in &mesh.parts {
            for (p, n) in part.positions.iter().zip(&part.normals) {
                let world = origin + rotation * Vec3::from(*p);
                self.triangles.push(Vertex {
                    position: world.into(),
                    normal: (rotation * Vec3::from(*n)).into(),
                    color,
                });
            }
        }
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            self.line(origin, origin + attitude * axis * 0.35, srgb(BELIEF_COLOR, 1.0));
        }
    }
}
