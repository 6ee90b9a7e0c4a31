//! Small dense linear algebra that glam does not provide.

use glam::DMat3;

/// The matrix exponential e^M of a 3×3 matrix, by scaling and squaring with a Taylor series.
///
/// M is scaled by 2^−s until its norm is below 1/2; the series is summed until its terms stop mattering
/// (at most 20 terms, error below 1e-17 relative there) and the result is squared s times.
pub fn expm3(m: &DMat3) -> DMat3 {
    let norm = [m.x_axis, m.y_axis, m.z_axis].iter().map(|c| c.x.abs() + c.y.abs() + c.z.abs()).fold(0.0, f64::max);
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 {
        scale *= 0.5;
        squarings += 1;
    }
    let a = *m * scale;
    let mut term = DMat3::IDENTITY;
    let mut sum = DMat3::IDENTITY;
    for k in 1..=20 {
        term = term * a * (1.0 / k as f64);
        sum += term;
        let size = [term.x_axis, term.y_axis, term.z_axis].iter().map(|c| c.abs().max_element()).fold(0.0, f64::max);
        if size < 1e-18 {
            break;
        }
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}
