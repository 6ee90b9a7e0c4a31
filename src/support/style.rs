//! How a run is drawn wherever it is drawn in 3D (the recording's `world/` entities and the app's view),
//! so that the two read alike: the scales of the arrows and the colour ramp of the flown path.

/// Scale of the disturbance-force arrow (m per N).
pub const FORCE_ARROW_SCALE: f64 = 1.0;

/// Tracking error (m) at which the flown path is drawn fully red.
pub const PATH_ERROR_SCALE: f64 = 0.25;

/// The flown path's colour at `ratio` = error / [`PATH_ERROR_SCALE`]: green on the reference, through
/// yellow, to red at 1 and beyond.
pub fn error_color(ratio: f64) -> [u8; 3] {
    let r = ratio.clamp(0.0, 1.0);
    if r < 0.5 { [(60.0 + 390.0 * r) as u8, 200, 60] } else { [250, (200.0 - 300.0 * (r - 0.5)) as u8, 50] }
}
