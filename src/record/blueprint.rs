//! The blueprint a recording embeds: the 3D view beside tabs named after the paper's figures, each a time
//! series view of the signals it shows (one subtree per run in a comparison).

use rerun::blueprint::{
    Blueprint, Horizontal, Spatial3DView, Tabs, TextDocumentView, TimePanel, TimeSeriesView, Vertical,
};

use super::paths;

pub(super) fn blueprint(labels: &[&str], prefixed: bool) -> Blueprint {
    let paths_of = |path: &str| -> Vec<String> {
        if prefixed { labels.iter().map(|l| format!("/{l}/{path}")).collect() } else { vec![format!("/{path}")] }
    };
    let view = |name: &str, entities: &[&str]| -> rerun::blueprint::ContainerLike {
        TimeSeriesView::new(name).with_contents(entities.iter().flat_map(|p| paths_of(p))).into()
    };
    let figure = |name: &str, views: Vec<rerun::blueprint::ContainerLike>| -> rerun::blueprint::ContainerLike {
        Vertical::new(views).with_name(name).into()
    };
    let mut world = vec!["/world/**".to_string()];
    if prefixed {
        world.extend(labels.iter().map(|l| format!("/{l}/world/**")));
    }
    use paths::*;
    let figures = Tabs::new([
        figure(
            "Fig. 4 Position",
            vec![
                view("Position: actual and desired (m)", &[POSITION_ACTUAL, POSITION_DESIRED]),
                view("Position error (m)", &[POSITION_ERROR]),
            ],
        ),
        figure(
            "Fig. 5 Attitude",
            vec![
                view("Attitude: actual and desired (deg)", &[ATTITUDE_ACTUAL, ATTITUDE_DESIRED]),
                view("Attitude error (deg)", &[ATTITUDE_ERROR]),
            ],
        ),
        figure(
            "Fig. 6 Force disturbance",
            vec![view(
                "Force disturbance: injected, total, d̂ and d̂ + k m e_o (N)",
                &[FORCE_TRUE, FORCE_TOTAL, FORCE_ESTIMATED, FORCE_COMPENSATED],
            )],
        ),
        figure(
            "Fig. 7 Attitude disturbance",
            vec![view(
                "Attitude disturbance: eq. 46 truth, kinematic truth and D̂ (rad/s²)",
                &[ATTITUDE_DISTURBANCE_TRUE, ATTITUDE_DISTURBANCE_KINEMATIC, ATTITUDE_DISTURBANCE_ESTIMATED],
            )],
        ),
        figure(
            "Fig. 8 State estimation",
            vec![
                view("Position and its estimate (m)", &[POSITION_ACTUAL, ESTIMATED_POSITION]),
                view("Attitude and its estimate (deg)", &[ATTITUDE_ACTUAL, ESTIMATED_ATTITUDE]),
            ],
        ),
        figure(
            "Fig. 9 Control signals",
            vec![
                view("Thrust u1 (N)", &[THRUST]),
                view("Torques u2..u4 (N·m)", &[TORQUE]),
                view("Rotor speeds (rad/s)", &[ROTOR_SPEED]),
            ],
        ),
        figure("Fig. 10 Gyroscopic torques", vec![view("−ω × (I ω) (N·m)", &[GYROSCOPIC_TORQUE])]),
        figure(
            "Wind, faults, ground",
            vec![
                view("Air velocity w (m/s) and drag (N)", &[AIR_VELOCITY, DRAG_FORCE]),
                view("Rotor effectiveness η", &[ROTOR_EFFECTIVENESS]),
                view("Ground contact force (N)", &[CONTACT_FORCE]),
            ],
        ),
        figure(
            "Sensing",
            vec![
                view("Position: truth, fixes and belief (m)", &[POSITION_ACTUAL, SENSOR_POSITION, BELIEF_POSITION]),
                view("Attitude: truth and belief (deg)", &[ATTITUDE_ACTUAL, BELIEF_ATTITUDE]),
                view("Belief − truth: position (m)", &[BELIEF_ERROR_POSITION]),
                view(
                    "Belief − truth: velocity (m/s) and attitude (deg)",
                    &[BELIEF_ERROR_VELOCITY, BELIEF_ERROR_ATTITUDE],
                ),
                view("Gyro (rad/s) and accelerometer (m/s²) samples", &[SENSOR_GYRO, SENSOR_ACCEL]),
            ],
        ),
        figure(
            "Sliding surfaces",
            vec![view("Sliding surfaces: position (m/s) and attitude (rad/s)", &[SLIDING_SURFACES])],
        ),
        Horizontal::new(
            std::iter::once(TextDocumentView::new("Scenario").with_origin(format!("/{SCENARIO}")).into())
                .chain(paths_of(METRICS).into_iter().map(|p| TextDocumentView::new("Metrics").with_origin(p).into())),
        )
        .with_name("Scenario and metrics")
        .into(),
    ]);
    Blueprint::new(
        Horizontal::new([
            Spatial3DView::new("Fig. 3 Trajectory").with_origin("/").with_contents(world).into(),
            figures.into(),
        ])
        .with_column_shares([1.0, 1.4]),
    )
    .with_time_panel(TimePanel::new().with_timeline("sim_time"))
    .with_auto_views(false)
}
