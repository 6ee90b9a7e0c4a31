//! The world the 3D view draws at the shown time: the reference, the predicted paths (B, its ghost A, the
//! pinned runs, the band's members), the flown path coloured by tracking error, the vehicle with its
//! believed pose, and the force, wind and contact arrows. Colours and scales are `style`'s.

use glam::Vec3;

use super::geometry::{Geometry, srgb};
use super::style;
use crate::analysis::band::Band;
use crate::gui::LiveRun;
use crate::gui::Preview;
use crate::gui::pinned::Pinned;
use crate::support::mesh::Mesh;

/// What the view shows.
pub struct World<'a> {
    pub live: &'a LiveRun,
    /// The scrubbed time, or None for the live end.
    pub view_time: Option<f64>,
    /// The previews of the previous settings (A) and of the current ones (B).
    pub previews: [Option<&'a Preview>; 2],
    pub pinned: &'a [Pinned],
    /// The band of the current settings' preview, once it has arrived.
    pub band: Option<&'a Band>,
    pub mesh: &'a Mesh,
}

/// The geometry of `w`.
pub fn build(w: &World<'_>) -> Geometry {
    let mut g = Geometry::default();
    let shown = w.live.record_at(w.view_time).copied();
    let center = shown.map_or(Vec3::ZERO, |r| r.state.position.as_vec3());
    g.grid(Vec3::new(center.x, center.y, 0.0), 8.0, 0.5);
    let blue = srgb(style::REFERENCE, 1.0);
    g.polyline(&w.live.reference_path, |_| blue);
    // Predicted path of the current settings (B) and its ghost of the previous settings (A).
    for (preview, color) in w.previews.into_iter().zip([style::PREVIOUS, style::PREVIEW]) {
        if let Some(p) = preview {
            let path: Vec<Vec3> = p.trace.records.iter().map(|r| r.state.position.as_vec3()).collect();
            let c = srgb(color, 0.55);
            g.polyline(&path, |_| c);
        }
    }
    // Pinned runs in their colours.
    for p in w.pinned {
        let path: Vec<Vec3> = p.preview.trace.records.iter().map(|r| r.state.position.as_vec3()).collect();
        let c = srgb(p.color, 0.8);
        g.polyline(&path, |_| c);
    }
    // The band's perturbed members, faintly (member 0 is the preview drawn above).
    if let Some(band) = w.band {
        let faint = srgb(style::BAND_COLOR, 0.18);
        for member in &band.members[1..] {
            // Every fifth sample (0.1 s) and the last (where a diverged member ended): enough for a
            // faint path, a fifth of the lines to draw.
            let records = &member.trace.records;
            let last = records.len().saturating_sub(1);
            let path: Vec<Vec3> = records
                .iter()
                .enumerate()
                .filter(|(i, _)| i % 5 == 0 || *i == last)
                .map(|(_, r)| r.state.position.as_vec3())
                .collect();
            g.polyline(&path, |_| faint);
        }
    }
    // Flown path up to the shown time, coloured by tracking error.
    let until = shown.map_or(0.0, |r| r.t);
    let flown: Vec<&crate::sim::StepRecord> = w.live.history.records.iter().take_while(|r| r.t <= until).collect();
    let points: Vec<Vec3> = flown.iter().map(|r| r.state.position.as_vec3()).collect();
    g.polyline(&points, |i| {
        let r = flown[i];
        srgb(style::error_color(r.position_error().length() / style::PATH_ERROR_SCALE), 1.0)
    });
    if let Some(r) = shown {
        let pose = (r.state.position, r.state.attitude);
        // The shipped mesh turned at draw time where it fits the frame; any other arranged on its rotors.
        let (mesh, turn) = match &w.live.arranged_mesh {
            None => (w.mesh, w.live.layout.first_arm_deg()),
            Some(mesh) => (mesh, 0.0),
        };
        g.quadrotor(mesh, pose, (turn, w.live.rotor_angles), r.rotor_effectiveness, true);
        if let Some(b) = r.belief {
            // The believed pose, from the belief's Euler view (what the controller reads).
            let q = crate::model::quaternion::from_euler(b.attitude);
            g.ghost(mesh, (b.position, q), turn);
        }
        let arrow = (r.force_disturbance * style::FORCE_ARROW_SCALE).as_vec3();
        g.arrow(r.state.position.as_vec3(), arrow, srgb(style::FORCE_ARROW, 1.0));
        if r.wind != glam::DVec3::ZERO {
            // The air's velocity, drawn upwind of the vehicle so it points at it.
            let wind = (r.wind * style::WIND_ARROW_SCALE).as_vec3();
            g.arrow(r.state.position.as_vec3() - wind, wind, srgb(style::WIND_ARROW, 1.0));
        }
        if r.contact_force != glam::DVec3::ZERO {
            // The ground's push, from the ground under the vehicle.
            let foot = Vec3::new(r.state.position.x as f32, r.state.position.y as f32, 0.0);
            let push = (r.contact_force * style::CONTACT_ARROW_SCALE).as_vec3();
            g.arrow(foot, push, srgb(style::CONTACT_ARROW, 1.0));
        }
    }
    g
}
