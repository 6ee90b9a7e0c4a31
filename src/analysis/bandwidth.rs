//! The bandwidth–noise study: an extended state observer of bandwidth ω0 rejects disturbances below about
//! ω0 but passes measurement noise into its disturbance estimate amplified by up to ω0³, so with noisy
//! sensors the tracking error over ω0 has an interior minimum, which moves to a lower ω0 as the noise
//! grows. The study flies `scenarios/bandwidth_noise.toml` (compiled in: the file is its one definition)
//! over a grid of the position observer's ω0 for several position-fix noise levels, and reports the norm
//! of the position RMSE after the transient. Noise level 0 turns off the white noise of the fixes and the
//! IMU; biases, scale errors and the heading's noise stay.

use anyhow::Result;
use rayon::prelude::*;

use crate::scenario::{Scenario, Setting};
use crate::sim::Simulation;

/// The study's scenario as shipped.
pub const SCENARIO: &str = include_str!("../../scenarios/bandwidth_noise.toml");

/// The position observer's bandwidths of the study (rad/s).
pub const OMEGAS: [f64; 6] = [5.0, 10.0, 20.0, 40.0, 80.0, 160.0];

/// The fix noise levels of the study (σ per axis, m); 0 also turns the IMU's white noise off.
pub const NOISES: [f64; 3] = [0.0, 0.0005, 0.005];

/// The study's results: `rmse[n][w]` for noise `noises[n]` and bandwidth `omegas[w]` (m; infinite when
/// the run diverged).
#[derive(Clone, Debug)]
pub struct BandwidthStudy {
    pub omegas: Vec<f64>,
    pub noises: Vec<f64>,
    pub rmse: Vec<Vec<f64>>,
}

impl BandwidthStudy {
    /// The index of the best bandwidth for noise level `n`.
    pub fn best(&self, n: usize) -> usize {
        let row = &self.rmse[n];
        (0..row.len()).min_by(|&a, &b| row[a].total_cmp(&row[b])).expect("a bandwidth")
    }
}

/// The study's criterion: the norm of the position RMSE after the transient flying `scenario` (m), infinite
/// when it diverged. The design picks its observers' speed by it too.
pub fn tracking_error(scenario: &Scenario) -> f64 {
    let m = Simulation::new(scenario).run(&mut ());
    let e = m.position_rmse_after_transient_m;
    if m.diverged { f64::INFINITY } else { (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt() }
}

/// The study's scenario, with `settings` applied.
pub fn scenario(settings: &[Setting]) -> Result<Scenario> {
    Ok(Scenario::from_toml_str(SCENARIO, "scenarios/bandwidth_noise.toml", settings)?)
}

/// Flies `base` for every bandwidth of `omegas` and fix noise of `noises`, in parallel.
pub fn study(base: &Scenario, omegas: &[f64], noises: &[f64]) -> Result<BandwidthStudy> {
    let jobs: Vec<(usize, usize)> = (0..noises.len()).flat_map(|n| (0..omegas.len()).map(move |w| (n, w))).collect();
    let results: Vec<Result<f64>> = jobs
        .par_iter()
        .map(|&(n, w)| {
            let sigma = noises[n];
            let mut settings = vec![
                Setting::new("controller.position.omega0", omegas[w])?,
                Setting::new("sensors.position.noise", toml::Value::Array(vec![toml::Value::from(sigma); 3]))?,
            ];
            if sigma == 0.0 {
                settings.push(Setting::new("sensors.gyro.noise_density", 0.0)?);
                settings.push(Setting::new("sensors.accel.noise_density", 0.0)?);
            }
            Ok(tracking_error(&base.with_settings(&settings)?))
        })
        .collect();
    let mut rmse = vec![vec![0.0; omegas.len()]; noises.len()];
    for (&(n, w), r) in jobs.iter().zip(results) {
        rmse[n][w] = r?;
    }
    Ok(BandwidthStudy { omegas: omegas.to_vec(), noises: noises.to_vec(), rmse })
}
