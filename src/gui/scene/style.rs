//! The 3D view's colours (8-bit sRGB) and scales, in one place. What must read as the recording reads
//! (the force arrow's scale, the flown path's error colours) is the core's `support::style`, shared with
//! the recorder.

pub use crate::support::style::{FORCE_ARROW_SCALE, PATH_ERROR_SCALE, error_color};

/// The reference path.
pub const REFERENCE: [u8; 3] = [110, 160, 255];
/// The predicted path of the current settings (B), and its ghost of the previous settings (A).
pub const PREVIEW: [u8; 3] = [235, 235, 240];
pub const PREVIOUS: [u8; 3] = [230, 150, 60];
/// The robustness band's perturbed paths (drawn faintly).
pub const BAND_COLOR: [u8; 3] = [200, 170, 255];
/// The believed pose's colour (violet, as `world/belief` in the recordings).
pub const BELIEF_COLOR: [u8; 3] = [200, 120, 255];
/// The colour of a rotor that has lost all its effectiveness.
pub const FAULT_COLOR: [u8; 3] = [235, 50, 235];
/// The body axes x, y, z.
pub const BODY_AXES: [[u8; 3]; 3] = [[230, 70, 60], [70, 190, 70], [70, 120, 240]];
/// The disturbance-force arrow.
pub const FORCE_ARROW: [u8; 3] = [250, 200, 40];
/// The wind arrow, and its scale (m per m/s); drawn upwind of the vehicle, pointing at it.
pub const WIND_ARROW: [u8; 3] = [120, 200, 255];
pub const WIND_ARROW_SCALE: f64 = 0.2;
/// The ground's push, and its scale (m per N), from the ground under the vehicle.
pub const CONTACT_ARROW: [u8; 3] = [90, 220, 120];
pub const CONTACT_ARROW_SCALE: f64 = 0.05;
/// The ground grid: its axis lines, its major and its minor lines.
pub const GRID_AXIS: [u8; 3] = [110, 110, 125];
pub const GRID_MAJOR: [u8; 3] = [70, 72, 80];
pub const GRID: [u8; 3] = [52, 54, 60];
/// The vehicle's shadow on the ground, and the line down to it.
pub const SHADOW: [u8; 3] = [22, 22, 26];
pub const SHADOW_LEG: [u8; 3] = [140, 140, 150];
