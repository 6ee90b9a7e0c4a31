//! The ground (`[ground]`): a plane at z = 0 that the vehicle touches with 2n points for its n rotors,
//! the n feet of its landing gear (under the rotor hubs, `vehicle.leg_length` below the centre of mass)
//! and the n rotor hubs themselves (so a tipped-over vehicle rests on its rotors).
//!
//! Each point i at body offset r_i touches when its height z_i = p_z + (R r_i)_z is below zero, and the
//! ground pushes on it with a spring-damper normal force and regularised Coulomb friction:
//!
//!   N_i = max(0, k δ_i − c v_{i,z}),  δ_i = −z_i,  F_i = N_i e3 − μ N_i v_{i,t} / √(|v_{i,t}|² + v_ε²),
//!
//! with v_i = v + R (ω × r_i) the point's velocity and v_{i,t} its horizontal part; k and c are the whole
//! vehicle's on its n feet (k/n, c/n per point). The force acts at the point: the body feels Σ F_i and
//! the torque Σ r_i × Rᵀ F_i. v_ε = 0.02 m/s turns Coulomb's discontinuity into a steep but smooth law,
//! so that RK4 can integrate it; a vehicle pushed sideways by F < μ N creeps at v_ε F/√((μ N)² − F²).

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use super::frame::MAX_ROTORS;
use super::quaternion;
use crate::support::check::{Checker, Limit, Range};

/// Velocity scale of the regularised friction (m/s).
pub const FRICTION_VELOCITY: f64 = 0.02;

/// Ground contact parameters (`[ground]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundParams {
    /// Whether there is a ground at all (the paper's world has none).
    pub enabled: bool,
    /// Contact stiffness k of the whole vehicle on its four feet (N/m): it sinks m g / k at rest.
    pub stiffness: f64,
    /// Contact damping c of the whole vehicle (N·s/m).
    pub damping: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// Speed at first contact above which touching the ground is a crash that ends the run (m/s).
    pub crash_speed: f64,
}

impl Default for GroundParams {
    fn default() -> Self {
        Self { enabled: false, stiffness: 2e4, damping: 200.0, friction: 0.6, crash_speed: 2.0 }
    }
}

impl GroundParams {
    pub const STIFFNESS: Limit = Limit::new(Range::positive(1e7), "N/m");
    pub const DAMPING: Limit = Limit::new(Range::closed(0.0, 1e5), "N·s/m");
    pub const FRICTION: Limit = Limit::new(Range::closed(0.0, 5.0), "");
    pub const CRASH_SPEED: Limit = Limit::new(Range::positive(1e3), "m/s");

    /// The ranges of `ground.*` (how a step must resolve the contact is the scenario's rule: it depends on
    /// the vehicle and `sim.dt`).
    pub fn check(&self, c: &mut Checker, key: &str) {
        c.limit(&format!("{key}.stiffness"), self.stiffness, Self::STIFFNESS);
        c.limit(&format!("{key}.damping"), self.damping, Self::DAMPING);
        c.limit(&format!("{key}.friction"), self.friction, Self::FRICTION);
        c.limit(&format!("{key}.crash_speed"), self.crash_speed, Self::CRASH_SPEED);
    }
}

/// The contact points and laws of a vehicle on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Body offsets r_i of the feet (the first `count / 2`) and hubs (the rest); zero past `count`.
    points: [DVec3; 2 * MAX_ROTORS],
    count: usize,
    stiffness: f64,
    damping: f64,
    friction: f64,
    /// The highest a point can be above the centre of mass (m): higher, no point touches.
    reach: f64,
}

impl Contact {
    /// The contact of a vehicle with rotor hubs at `hubs` (body frame) and legs `leg_length` long, a foot
    /// under each hub: the ground's stiffness and damping are the whole vehicle's, shared by its feet.
    pub fn new(params: &GroundParams, hubs: &[DVec3], leg_length: f64) -> Self {
        let n = hubs.len().min(MAX_ROTORS);
        let mut points = [DVec3::ZERO; 2 * MAX_ROTORS];
        for i in 0..n {
            points[i] = hubs[i] - DVec3::Z * leg_length;
            points[n + i] = hubs[i];
        }
        let reach = points.iter().map(|p| p.length()).fold(0.0, f64::max);
        Self {
            points,
            count: 2 * n,
            stiffness: params.stiffness / n as f64,
            damping: params.damping / n as f64,
            friction: params.friction,
            reach,
        }
    }

    /// The lowest height of any contact point at position `p` and attitude `q` (m).
    pub fn lowest(&self, p: DVec3, q: DQuat) -> f64 {
        self.points[..self.count].iter().map(|r| p.z + quaternion::rotate(q, *r).z).fold(f64::INFINITY, f64::min)
    }

    /// The ground's force (N, inertial) and torque (N·m, body) on a vehicle at position `p` with rotation
    /// matrix `rotation` (body to inertial), velocity `v` and body rate `w`; zero when no point touches.
    #[inline]
    pub fn wrench(&self, p: DVec3, rotation: &DMat3, v: DVec3, w: DVec3) -> (DVec3, DVec3) {
        if p.z > self.reach {
            return (DVec3::ZERO, DVec3::ZERO);
        }
        let (mut force, mut torque) = (DVec3::ZERO, DVec3::ZERO);
        for r in &self.points[..self.count] {
            let height = p.z + (*rotation * *r).z;
            if height >= 0.0 {
                continue;
            }
            let velocity = v + *rotation * w.cross(*r);
            let normal = (-self.stiffness * height - self.damping * velocity.z).max(0.0);
            let slip = DVec3::new(velocity.x, velocity.y, 0.0);
            let scale = (slip.length_squared() + FRICTION_VELOCITY * FRICTION_VELOCITY).sqrt();
            let f = DVec3::Z * normal - slip * (self.friction * normal / scale);
            force += f;
            torque += r.cross(rotation.transpose() * f);
        }
        (force, torque)
    }
}
