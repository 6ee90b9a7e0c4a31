//! Replays quadsim's own run (`replay.csv`, beside `Cargo.toml`) through the exported controller and
//! prints the largest difference between its commands and quadsim's; fails above the tolerance
//! (`QS_TOLERANCE`, default 1e-9).
//!
//! @ORIGIN@
//!
//! `cargo test --release -- --nocapture` shows the numbers.

use quadsim_controller::{Actuation, Controller, Measurement, Reference};

const COLUMNS: usize = @COLUMN_COUNT@;

fn measurement_of(v: &[f64]) -> Measurement {
    let three = |at: usize| [v[at], v[at + 1], v[at + 2]];
    Measurement {
        position: three(2),
        velocity: three(5),
        attitude: three(8),
        body_rate: three(11),
        reset_count: v[14] as u64,
        reset_position: three(15),
        reset_velocity: three(18),
    }
}

fn reference_of(v: &[f64]) -> Reference {
    let three = |at: usize| [v[at], v[at + 1], v[at + 2]];
    Reference {
        position: three(21),
        velocity: three(24),
        acceleration: three(27),
        yaw: v[30],
        yaw_rate: v[31],
        yaw_acceleration: v[32],
        tilt: (v[33] != 0.0).then(|| [v[34], v[35]]),
    }
}

#[test]
fn replays_quadsims_run() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/replay.csv");
    let text = std::fs::read_to_string(path).expect("replay.csv beside Cargo.toml");
    let tolerance: f64 = std::env::var("QS_TOLERANCE").ok().and_then(|t| t.parse().ok()).unwrap_or(1e-9);
    let mut controller = None;
    let mut applied = Actuation::default();
    let (mut largest, mut overall, mut worst_time, mut rows) = ([0.0f64; 4], 0.0f64, 0.0, 0usize);
    for (n, line) in text.lines().enumerate().skip(1) {
        let v: Vec<f64> = line.split(',').map(|c| c.parse().expect("a number")).collect();
        assert_eq!(v.len(), COLUMNS, "{path}:{}: not {COLUMNS} numbers", n + 1);
        let m = measurement_of(&v);
        if v[0] == 0.0 {
            controller = Some(Controller::new(&m));
            continue;
        }
        let c = controller.as_mut().expect("the first row starts the controller");
        let out = c.step(&m, &reference_of(&v), &applied);
        for i in 0..4 {
            let d = (out.u[i] - v[36 + i]).abs();
            if !(d <= largest[i]) {
                largest[i] = d;
            }
            if !(d <= overall) {
                overall = d;
                worst_time = v[1];
            }
        }
        applied = Actuation { u: [v[40], v[41], v[42], v[43]], clamped: v[44] != 0.0 };
        rows += 1;
    }
    println!("{path}: {rows} control steps replayed");
    println!(
        "largest difference: {overall:.3e} (u1 {:.3e} N, u2 {:.3e}, u3 {:.3e}, u4 {:.3e} N m), at t = {worst_time:.4} s",
        largest[0], largest[1], largest[2], largest[3]
    );
    assert!(overall <= tolerance, "largest difference {overall:.3e} above the tolerance {tolerance:.3e}");
}
