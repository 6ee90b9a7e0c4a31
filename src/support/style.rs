//! How a run is drawn wherever it is drawn in 3D (the recording's `world/` entities and the app's view),
//! so that the two read alike: the scales of the arrows and the colour ramp of the flown path.

/// The colours of series drawn side by side (the figures' palette), well apart from each other.
pub const SERIES_COLORS: [[u8; 3]; 9] = [
    [214, 64, 52],
    [52, 150, 60],
    [50, 100, 200],
    [230, 150, 40],
    [130, 80, 170],
    [40, 160, 170],
    [120, 120, 120],
    [200, 90, 150],
    [150, 110, 60],
];

/// Each controller's colour where several runs share a figure or a view (the report, a recording of
/// several runs): smc-ieso red, smc-eso green, smc orange, pid purple, pid-eso blue, se3 teal, se3-eso brown, px4 pink, none grey; any other
/// run (a plug-in, a labelled point) a colour from the hash of its label.
pub fn run_color(label: &str) -> [u8; 3] {
    use crate::control::ControllerKind;
    let index = match ControllerKind::from_name(label) {
        Some(ControllerKind::SmcIeso) => 0,
        Some(ControllerKind::SmcEso) => 1,
        Some(ControllerKind::Smc) => 3,
        Some(ControllerKind::Pid) => 4,
        Some(ControllerKind::PidEso) => 2,
        Some(ControllerKind::Se3) => 5,
        Some(ControllerKind::Se3Eso) => 8,
        Some(ControllerKind::Px4) => 7,
        Some(ControllerKind::None) => 6,
        None => crate::record::fnv1a(label.as_bytes()) as usize,
    };
    SERIES_COLORS[index % SERIES_COLORS.len()]
}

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
