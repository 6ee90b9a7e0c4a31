//! Attitude as a unit quaternion q = (w, x, y, z), body to inertial frame: the plant's truth.
//!
//! Kinematics: q̇ = ½ q ⊗ (0, ω) with ω the body rate. Rotation of a body vector: v_I = q v_B q*, i.e.
//! R(q) v_B with
//!
//! R(q) = (w² − |x|²) I + 2 x xᵀ + 2 w [x]×,   x = (x, y, z) the vector part.
//!
//! The RK4 stages move q off the unit sphere by O(h²|ω|²) (q ⊗ (0, ω) is orthogonal to q), so the
//! rotation used inside a stage is that of q/|q| (the homogeneous form above divided by |q|²), and the
//! state is renormalised after each step. No trigonometry is needed anywhere in the plant.
//!
//! ZYX Euler angles (φ, θ, ψ), the paper's, are q = q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ): see [`from_euler`] and
//! [`super::euler::EulerView`] for the way back.

use glam::{DMat3, DQuat, DVec3};

/// The quaternion of the ZYX Euler angles `eta` = (φ, θ, ψ): R = R_z(ψ) R_y(θ) R_x(φ).
pub fn from_euler(eta: DVec3) -> DQuat {
    (DQuat::from_rotation_z(eta.z) * DQuat::from_rotation_y(eta.y) * DQuat::from_rotation_x(eta.x)).normalize()
}

/// q̇ = ½ q ⊗ (0, ω), as a quaternion (not unit).
#[inline]
pub fn rate(q: DQuat, body_rate: DVec3) -> DQuat {
    let (w, v) = (q.w, DVec3::new(q.x, q.y, q.z));
    let vec = 0.5 * (w * body_rate + v.cross(body_rate));
    DQuat::from_xyzw(vec.x, vec.y, vec.z, -0.5 * v.dot(body_rate))
}

/// R(q/|q|) v: the body vector `v` in the inertial frame, for any non-zero q.
#[inline]
pub fn rotate(q: DQuat, v: DVec3) -> DVec3 {
    matrix(q) * v
}

/// R(q/|q|) as a matrix (columns: the body axes in the inertial frame), for a stage that rotates several
/// vectors: one division instead of one per rotation.
#[inline]
pub fn matrix(q: DQuat) -> DMat3 {
    let (w, x, y, z) = (q.w, q.x, q.y, q.z);
    let s = 2.0 / (w * w + x * x + y * y + z * z);
    let (xx, yy, zz) = (x * x * s, y * y * s, z * z * s);
    let (xy, xz, yz) = (x * y * s, x * z * s, y * z * s);
    let (wx, wy, wz) = (w * x * s, w * y * s, w * z * s);
    DMat3::from_cols(
        DVec3::new(1.0 - yy - zz, xy + wz, xz - wy),
        DVec3::new(xy - wz, 1.0 - xx - zz, yz + wx),
        DVec3::new(xz + wy, yz - wx, 1.0 - xx - yy),
    )
}

/// R(q/|q|) e3: the body z axis (the thrust direction) in the inertial frame.
#[inline]
pub fn body_z(q: DQuat) -> DVec3 {
    let (w, x, y, z) = (q.w, q.x, q.y, q.z);
    let n = w * w + x * x + y * y + z * z;
    DVec3::new(2.0 * (x * z + w * y), 2.0 * (y * z - w * x), w * w - x * x - y * y + z * z) / n
}

/// The angle between the body z axis and the inertial vertical (rad), in [0, π]: the tilt, defined at any
/// attitude (unlike the Euler angles).
#[inline]
pub fn tilt(q: DQuat) -> f64 {
    body_z(q).z.clamp(-1.0, 1.0).acos()
}
