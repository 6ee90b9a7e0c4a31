//! The scenarios shipped in `scenarios/`, built into the binary, so that `quadsim run paper_spiral` (or
//! `scenarios/paper_spiral.toml` from any folder) finds them wherever quadsim runs. A file that exists is
//! always read first: a user's own `paper_spiral.toml` beside them wins over the shipped one.

use std::path::Path;

/// Every shipped scenario, by name (its file stem), with its text.
pub const SHIPPED: &[(&str, &str)] = &[
    ("altitude_step", include_str!("../../scenarios/altitude_step.toml")),
    ("bandwidth_noise", include_str!("../../scenarios/bandwidth_noise.toml")),
    ("circle_random_wind", include_str!("../../scenarios/circle_random_wind.toml")),
    ("dryden_turbulence", include_str!("../../scenarios/dryden_turbulence.toml")),
    ("gnss_position", include_str!("../../scenarios/gnss_position.toml")),
    ("hexa_rotor_loss", include_str!("../../scenarios/hexa_rotor_loss.toml")),
    ("hover_gust", include_str!("../../scenarios/hover_gust.toml")),
    ("lemniscate_mass_error", include_str!("../../scenarios/lemniscate_mass_error.toml")),
    ("mocap_mems", include_str!("../../scenarios/mocap_mems.toml")),
    ("paper_like", include_str!("../../scenarios/paper_like.toml")),
    ("paper_spiral", include_str!("../../scenarios/paper_spiral.toml")),
    ("pitch_step", include_str!("../../scenarios/pitch_step.toml")),
    ("position_outage", include_str!("../../scenarios/position_outage.toml")),
    ("rotor_fault", include_str!("../../scenarios/rotor_fault.toml")),
    ("rotor_limits", include_str!("../../scenarios/rotor_limits.toml")),
    ("slow_control", include_str!("../../scenarios/slow_control.toml")),
    ("takeoff_landing", include_str!("../../scenarios/takeoff_landing.toml")),
    ("tilt_recovery", include_str!("../../scenarios/tilt_recovery.toml")),
];

/// The shipped scenario `path` names when no such file exists: `NAME`, `NAME.toml` or
/// `scenarios/NAME.toml`, from any folder.
pub fn find(path: &Path) -> Option<(&'static str, &'static str)> {
    let parent = path.parent().and_then(Path::file_name).and_then(|p| p.to_str());
    let named = match (parent, path.extension().and_then(|e| e.to_str())) {
        (None | Some("scenarios"), None | Some("toml")) => path.file_stem()?.to_str()?,
        _ => return None,
    };
    SHIPPED.iter().find(|(name, _)| *name == named).copied()
}

/// The shipped scenarios' names, for an error that lists them.
pub fn names() -> String {
    SHIPPED.iter().map(|(name, _)| *name).collect::<Vec<_>>().join(", ")
}
