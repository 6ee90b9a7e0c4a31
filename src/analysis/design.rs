//! `quadsim design`: a complete set of gains for one controller, derived from the vehicle (its mass,
//! inertia, the torque and thrust its rotors can give, their lag), the control period and latency, and then
//! checked on the loop model of [`super::margins`] (motor lag, hold, latency, observer), backing off until
//! every loop keeps its margins.
//!
//! Each loop axis is a double integrator in acceleration units (a = u/I, u/m); the rules:
//!
//! - **Bandwidths.** The attitude loop's ω_a is at most the motor's bandwidth over 2 (1/(2 τ), τ the slower
//!   time constant), a tenth of the control rate's Nyquist frequency (π/(10 h)) and 1/(4 τ_d) for a
//!   latency τ_d; and no larger than lets a 10° error ask for half the rotors' largest angular
//!   acceleration α_max (figures): 3 ω_a² · 0.1745 ≤ α_max/2, so gains never ask what ω_max cannot give.
//!   Yaw takes the same rule with its own (small) α_max. The position loop's ω_p = ω_a/5 (a stated
//!   separation of 5), and on z at most what a 0.5 m error may ask of the thrust margin (T/W − 1) g / 2.
//! - **PID** by pole placement: the three closed-loop poles of s³ + kd s² + kp s + ki at −ω:
//!   kd = 3 ω, kp = 3 ω², ki = ω³.
//! - **PX4 (px4)** in PX4's own terms: MC_*_P = ω_a; the rate loop's crossover 4 ω_a, MC_*RATE_P = 4 ω_a I/N
//!   (N the normalised torque's unit), MC_*RATE_I = P · 4 ω_a/10, no D; MPC_*_P = ω_p, the velocity P at
//!   PX4's default ratio (2 ω_p on x/y, 4 ω_p on z), its I with the PI corner at ω_p/2; MPC_THR_HOVER the
//!   vehicle's hover thrust, MPC_THR_MIN at most half of it; each held to PX4's range.
//! - **Geometric (se3)**, a PD about hover, with both poles at −ω: k_x = ω², k_v = 2 ω (position) and
//!   k_R = ω², k_Ω = 2 ω (attitude); `se3-eso`'s observers take the observers' rule below (its body-rate
//!   observer the attitude loop's ω0).
//! - **Sliding mode** inside its boundary layer is the PD f = (c + k_s/Φ) ė + (c k_s/Φ) e with poles at −c
//!   and −k_s/Φ: c = ω and k_s/Φ = 2 ω. The sliding gain k_s is the disturbance bound it must reject: a
//!   tenth of the authority (α_max/10 for attitude, (T/W − 1) g/10 for position); then Φ = k_s/(2 ω).
//! - **Observers** at ω0 = 10 ω of their loop (faster than the loop they serve), at most π/(5 h) (a
//!   discrete observer well inside its step's limit) and the motors' 1/τ (faster, they would read the
//!   motors' lag as a disturbance to cancel); the IESO's k = β2 = 3 ω0², the value under which the
//!   Euler-discretised observer's β2 e_o term is cancelled exactly (the paper's Table 3 keeps the same
//!   relation, k = β2 = 3e4 at ω0 = 100 rad/s).
//! - **Command filter** at 3 ω_a, so that the attitude commands it smooths are not slowed below the loop.
//!
//! Then the margins of every loop axis (attitude φ, θ, ψ, position z, x and y, each read through the
//! estimator's belief, [`super::belief`]): where a phase margin is below 30° (the least a design may have)
//! or a delay margin below two control periods, every bandwidth is scaled by 0.8 and the gains derived
//! again, at most [`BACKOFF_STEPS`] times; where only x or y is short of margin, their bandwidth alone (a
//! wider separation from the attitude loop; the loops inside first) while that raises their margin, since
//! a parameter's range can hold their gains (PX4's `MPC_XY_VEL_P_ACC` ≥ 1.2). A design that never gets there is refused, naming
//! the loop and the limit that bound it.
//!
//! - **Sensors.** With an estimator and sensors that are not ideal, the design that keeps its margins then
//!   flies a quiet hover ([`super::noise_probe`]): the command's noise must stay within [`NOISE_SHARE`] of
//!   the authority (σ of the commanded angular acceleration against α_max per axis, of the vertical one
//!   against the thrust margin) with the rotors unrealisable at under [`MAX_NOISE_SATURATION`] of the
//!   steps. Where it does not, the observers are slowed first ([`OBSERVER_RATIOS`]: an ESO passes noise
//!   amplified by up to ω0³, so a slower observer is the cheapest cut), then every bandwidth by 0.8; an
//!   observer slowed until the margins fail is given back, for good. Sliding-mode boundary layers are then
//!   at least 3 σ of their sliding variables' noise in that hover (k_s with them, so that k_s/Φ, the linear
//!   gain the margins saw, is kept). Noise that needs the bandwidths below [`MIN_NOISE_SCALE`] of those that
//!   keep the margins is an error: the sensors are too poor for a design. Of the observer speed the budget
//!   leaves and the slower ones that keep the margins and the budget too, the design keeps the one of
//!   least tracking error flown on the scenario ([`super::bandwidth::tracking_error`], the bandwidth–noise
//!   study's criterion): the trade-off's optimum on the user's own disturbances and noise, on that grid.
//! - **Limits.** A thrust-to-weight under 1.05 has no design; nor a control rate whose π/(10 h) is under
//!   [`MIN_RATE_SHARE`] of the motors' 1/(2 τ). Each error says which limit binds and by how much.

use std::fmt::Write as _;

use glam::DVec3;

use super::margins::{LoopReport, Margins, report};
use crate::control::ControllerKind;
use crate::control::{LoopGains, PidLoopGains, Se3Gains};
use crate::model::figures::Figures;
use crate::scenario::Scenario;

/// The phase margin every loop keeps (deg). Scaling every bandwidth down does not raise it where the
/// motors do not lag (the loop is then scale-free): what binds is the structure, so the rule asks no more
/// than a design needs.
pub const PHASE_MARGIN_DEG: f64 = 30.0;
/// The delay margin every loop keeps, in control periods.
pub const DELAY_MARGIN_PERIODS: f64 = 2.0;
/// How many times the bandwidths may be scaled by 0.8 (0.8³⁰ ≈ 1e-3).
pub const BACKOFF_STEPS: usize = 30;
/// The separation of the position loop below the attitude loop.
pub const SEPARATION: f64 = 5.0;
/// An observer's bandwidth over its loop's: 10, lowered to 5 and then 3 where the sensors' noise asks.
pub const OBSERVER_RATIOS: [f64; 3] = [10.0, 5.0, 3.0];
/// The share of the authority the command's noise (σ) may use in a quiet hover.
pub const NOISE_SHARE: f64 = 0.1;
/// The share of a quiet hover's steps whose rotor speeds may be unrealisable.
pub const MAX_NOISE_SATURATION: f64 = 0.01;
/// The least share of the bandwidths that keep the margins a noise-limited design may keep: below it the
/// sensors are too poor for a design.
pub const MIN_NOISE_SCALE: f64 = 0.1;
/// The least share of the motors' bandwidth limit the control rate's may be: below it the control rate is
/// too slow for the motors.
pub const MIN_RATE_SHARE: f64 = 0.1;

/// A design: the scenario with the derived gains, how they were derived, and their margins.
#[derive(Clone, Debug)]
pub struct Design {
    pub scenario: Scenario,
    /// Roll/pitch and yaw attitude bandwidths and the position bandwidths (x/y, z) (rad/s).
    pub attitude_bandwidth: (f64, f64),
    pub position_bandwidth: (f64, f64),
    /// Scale applied by the backing off (1: the first bandwidths kept their margins).
    pub backoff: f64,
    pub margins: Vec<LoopReport>,
    /// What was derived from what, a line each (the output file's header).
    pub derivation: Vec<String>,
}

/// Roll/pitch and yaw attitude bandwidths, then x/y and z position ones (rad/s).
type Bandwidths = ((f64, f64), (f64, f64));

/// Why no design: which limit binds, and by how much.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct DesignError(pub String);

/// What the rules read of the vehicle and its loop, found once.
struct Facts {
    /// Control period h and latency τ_d (s).
    h: f64,
    latency: f64,
    /// The motors' slower time constant (s), on real rotors that lag.
    motor_lag: Option<f64>,
    /// The rotors' largest angular accelerations (rad/s²), and the thrust margin (T/W − 1) g (m/s²).
    alpha: DVec3,
    thrust_room: f64,
    /// PX4's normalised torque per unit, over the model's inertia (rad/s² per unit), per axis, and the
    /// normalised thrust that holds the model's weight.
    px4_torque_scale: DVec3,
    px4_hover: f64,
}

impl Facts {
    /// The facts of `scenario`, or why its vehicle has no design.
    fn of(scenario: &Scenario) -> Result<Self, DesignError> {
        let v = &scenario.vehicle;
        let figures = Figures::of(&v.params, &v.rotors);
        let weight = v.params.mass * v.params.gravity;
        if figures.thrust_to_weight < 1.05 {
            return Err(DesignError(format!(
                "the vehicle cannot hold a hover with room to control it: its rotors at full speed lift {:.2} N \
                 against a weight of {weight:.2} N (thrust-to-weight {:.2}, below 1.05)",
                figures.thrust_to_weight * weight,
                figures.thrust_to_weight
            )));
        }
        let h = scenario.sim.control_period();
        if let Some(tau) = scenario.motor_lag() {
            let (rate_limit, motor_limit) = (std::f64::consts::PI / (10.0 * h), 0.5 / tau);
            if rate_limit < MIN_RATE_SHARE * motor_limit {
                return Err(DesignError(format!(
                    "the control rate is too slow for the motors: 1/h = {:.1} Hz allows the attitude loop \
                     π/(10 h) = {rate_limit:.2} rad/s, {:.1} % of the {motor_limit:.1} rad/s the motors (τ = {tau} s) \
                     allow; a design needs at least {:.0} % (sim.control_dt at most {:.4} s)",
                    1.0 / h,
                    100.0 * rate_limit / motor_limit,
                    100.0 * MIN_RATE_SHARE,
                    std::f64::consts::PI / (10.0 * MIN_RATE_SHARE * motor_limit)
                )));
            }
        }
        let model = scenario.model_params();
        let px4_scale =
            crate::control::px4::Normalisation::of(&model, crate::control::px4::rotor_thrust_max(&model, &v.rotors));
        Ok(Self {
            h,
            latency: scenario.sim.control_latency,
            motor_lag: scenario.motor_lag(),
            alpha: figures.max_angular_acceleration,
            thrust_room: (figures.thrust_to_weight - 1.0) * v.params.gravity,
            px4_torque_scale: px4_scale.torque / model.inertia,
            px4_hover: model.mass * model.gravity / px4_scale.thrust,
        })
    }
}

/// The bandwidths a vehicle allows before any backing off (rad/s), and why each took its value.
struct Budget {
    /// Roll/pitch and yaw.
    attitude: (f64, f64),
    /// x/y and z.
    position: (f64, f64),
    why: Vec<String>,
}

/// The bandwidth budget of a vehicle with `facts`.
fn budget(facts: &Facts) -> Budget {
    let Facts { h, latency, alpha, thrust_room, .. } = *facts;
    let mut why = Vec::new();
    let mut limits: Vec<(f64, String)> = vec![(
        std::f64::consts::PI / (10.0 * h),
        format!("a tenth of the control rate's Nyquist frequency, π/(10 h) with h = {h} s"),
    )];
    if let Some(tau) = facts.motor_lag {
        limits.push((0.5 / tau, format!("half the motor bandwidth, 1/(2 τ) with τ = {tau} s (the slower way)")));
    }
    if latency > 0.0 {
        limits.push((0.25 / latency, format!("1/(4 τ_d) for the control latency τ_d = {latency} s")));
    }
    let tilt = 10f64.to_radians();
    let authority = |a: f64| (0.5 * a / (3.0 * tilt)).sqrt();
    let (rate_limit, rate_why) =
        limits.iter().cloned().fold((f64::INFINITY, String::new()), |best, l| if l.0 < best.0 { l } else { best });
    let roll_pitch = authority(alpha.x.min(alpha.y));
    let yaw = authority(alpha.z);
    let (w_rp, rp_why) = if roll_pitch < rate_limit {
        (
            roll_pitch,
            format!("a 10° error asking at most half the rotors' {:.1} rad/s² of roll/pitch", alpha.x.min(alpha.y)),
        )
    } else {
        (rate_limit, rate_why.clone())
    };
    let (w_yaw, yaw_why) = if yaw < w_rp {
        (yaw, format!("a 10° error asking at most half the rotors' {:.1} rad/s² of yaw", alpha.z))
    } else {
        (w_rp, "the roll/pitch bandwidth".to_string())
    };
    why.push(format!("attitude bandwidth roll/pitch {w_rp:.2} rad/s: {rp_why}"));
    why.push(format!("attitude bandwidth yaw {w_yaw:.2} rad/s: {yaw_why}"));
    let w_xy = w_rp / SEPARATION;
    let z_authority = (0.5 * thrust_room / (3.0 * 0.5)).sqrt();
    let (w_z, z_why) = if z_authority < w_xy {
        (z_authority, format!("a 0.5 m error asking at most half the {thrust_room:.2} m/s² of thrust margin"))
    } else {
        (w_xy, format!("the attitude bandwidth over the separation {SEPARATION}"))
    };
    why.push(format!(
        "position bandwidth x/y {w_xy:.2} rad/s: the attitude bandwidth over the separation {SEPARATION}"
    ));
    why.push(format!("position bandwidth z {w_z:.2} rad/s: {z_why}"));
    Budget { attitude: (w_rp, w_yaw), position: (w_xy, w_z), why }
}

/// The gains of `kind` for attitude bandwidths `att` (roll/pitch, yaw) and position ones `pos` (x/y, z) on
/// a vehicle with `facts`, into the controller `c`.
fn apply(
    c: &mut crate::control::ControllerParams,
    kind: ControllerKind,
    (att, pos): Bandwidths,
    facts: &Facts,
    observer_ratio: f64,
) {
    c.kind = kind;
    let att_w = DVec3::new(att.0, att.0, att.1);
    let pos_w = DVec3::new(pos.0, pos.0, pos.1);
    c.pid.attitude = PidLoopGains { kp: 3.0 * att_w * att_w, ki: att_w * att_w * att_w, kd: 3.0 * att_w };
    c.pid.position = PidLoopGains { kp: 3.0 * pos_w * pos_w, ki: pos_w * pos_w * pos_w, kd: 3.0 * pos_w };
    // The geometric law is a PD about hover: both poles at −ω.
    c.se3 = Se3Gains { k_x: pos_w * pos_w, k_v: 2.0 * pos_w, k_r: att_w * att_w, k_omega: 2.0 * att_w };
    if kind == ControllerKind::Px4 {
        apply_px4(&mut c.px4, att_w, pos_w, facts.px4_torque_scale, facts.px4_hover);
    }
    let Facts { h, alpha, thrust_room, .. } = *facts;
    // One boundary layer per loop (the gains are per axis, the layer is not): the widest the axes' bounds
    // need, Φ = max k_s/(2 ω); then k_s = 2 ω Φ per axis keeps k_s/Φ = 2 ω, at least the bound.
    let sliding = |w: DVec3, bound: DVec3| {
        let phi = (bound / (2.0 * w)).max_element();
        (2.0 * w * phi, phi)
    };
    let (ks_att, phi_att) = sliding(att_w, alpha / 10.0);
    let (ks_pos, phi_pos) = sliding(pos_w, DVec3::splat(thrust_room / 10.0));
    // An observer faster than the motors would read their lag as a disturbance to cancel: capped at 1/τ.
    let motor = facts.motor_lag.map_or(f64::INFINITY, |tau| 1.0 / tau);
    let observer = |w: f64| (observer_ratio * w).min(std::f64::consts::PI / (5.0 * h)).min(motor);
    let w0_att = observer(att.0);
    let w0_pos = observer(pos.0.min(pos.1));
    let loop_gains = |c: DVec3, k_s: DVec3, phi: f64, w0: f64, ieso: bool| LoopGains {
        c,
        k_s,
        beta: [3.0 * w0, 3.0 * w0 * w0, w0 * w0 * w0],
        omega0: Some(w0),
        k: DVec3::splat(if ieso { 3.0 * w0 * w0 } else { 0.0 }),
        switching: None,
        boundary_layer: Some(phi),
    };
    let ieso = kind == ControllerKind::SmcIeso;
    c.attitude = loop_gains(att_w, ks_att, phi_att, w0_att, ieso);
    c.position = loop_gains(pos_w, ks_pos, phi_pos, w0_pos, ieso);
    c.command_filter.natural_frequency = 3.0 * att.0;
}

/// The rate loop's bandwidth over the attitude loop's in the `px4` design.
pub const PX4_RATE_SEPARATION: f64 = 4.0;

/// PX4's parameters for attitude bandwidths `att_w` and position ones `pos_w` (roll, pitch, yaw; x, y, z;
/// rad/s), on a vehicle whose normalised torque gives `torque_scale` rad/s² per unit: the attitude P is the
/// attitude bandwidth; the rate P makes the rate loop's crossover 4 times it (P N/I = ω_r), its I the
/// integral corner a tenth of that, no D; the velocity P is PX4's default ratio to the position P (2 on x/y,
/// 4 on z) times the position bandwidth, its I the PI corner at half of it; `MPC_THR_HOVER` the vehicle's
/// `hover` thrust and `MPC_THR_MIN` at most half of it. Each is held to PX4's range.
fn apply_px4(p: &mut crate::control::px4::Px4Params, att_w: DVec3, pos_w: DVec3, torque_scale: DVec3, hover: f64) {
    let rate = PX4_RATE_SEPARATION * att_w;
    let rate_p = rate / torque_scale;
    let set = |p: &mut crate::control::px4::Px4Params, name: &str, value: f64| {
        let range = crate::control::px4::Px4Params::TABLE.iter().find(|e| e.0 == name).map(|e| e.2);
        let value = range.map_or(value, |r| value.clamp(r.lo, r.hi));
        p.set(name, value);
    };
    for (axis, (outer, (rp, ri, rd))) in [
        ("MC_ROLL_P", ("MC_ROLLRATE_P", "MC_ROLLRATE_I", "MC_ROLLRATE_D")),
        ("MC_PITCH_P", ("MC_PITCHRATE_P", "MC_PITCHRATE_I", "MC_PITCHRATE_D")),
        ("MC_YAW_P", ("MC_YAWRATE_P", "MC_YAWRATE_I", "MC_YAWRATE_D")),
    ]
    .into_iter()
    .enumerate()
    {
        set(p, outer, att_w[axis]);
        set(p, rp, rate_p[axis]);
        set(p, ri, rate_p[axis] * rate[axis] / 10.0);
        set(p, rd, 0.0);
    }
    for name in ["MC_ROLLRATE_K", "MC_PITCHRATE_K", "MC_YAWRATE_K"] {
        set(p, name, 1.0);
    }
    let (xy, z) = (pos_w.x, pos_w.z);
    set(p, "MPC_XY_P", xy);
    set(p, "MPC_Z_P", z);
    set(p, "MPC_XY_VEL_P_ACC", 2.0 * xy);
    set(p, "MPC_XY_VEL_I_ACC", 2.0 * xy * xy / 2.0);
    set(p, "MPC_Z_VEL_P_ACC", 4.0 * z);
    set(p, "MPC_Z_VEL_I_ACC", 4.0 * z * z / 2.0);
    // The vehicle's own hover thrust, and a minimum below it (PX4's 0.12 would be above a vehicle that
    // hovers at a tenth of its thrust).
    set(p, "MPC_THR_HOVER", hover);
    set(p, "MPC_THR_MIN", (0.5 * hover).min(0.12));
}

/// A loop's phase margin (deg; ±180 without a gain crossover, as it is stable or not) and delay margin in
/// control periods of `h` (infinite without one): what the design's limits are compared with.
fn margins_of(m: &Margins, h: f64) -> (f64, f64) {
    (
        m.phase_margin_deg.unwrap_or(if m.stable { 180.0 } else { -180.0 }),
        m.delay_margin_s.map_or(f64::INFINITY, |d| d / h),
    )
}

/// Whether a phase margin `pm` (deg) and delay margin `dm` (control periods) meet the design's limits.
fn enough(pm: f64, dm: f64) -> bool {
    pm >= PHASE_MARGIN_DEG && dm >= DELAY_MARGIN_PERIODS
}

/// The least phase margin (deg) and delay margin (control periods of `h`) of the x and y loops of `loops`.
fn horizontal_margins(loops: &[LoopReport], h: f64) -> (f64, f64) {
    let horizontal = loops.iter().filter(|l| l.is_horizontal()).filter_map(|l| l.margins.as_ref());
    horizontal.map(|m| margins_of(m, h)).fold((f64::INFINITY, f64::INFINITY), |(pm, dm), (p, d)| (pm.min(p), dm.min(d)))
}

/// Whether loop `l` is stable and keeps [`PHASE_MARGIN_DEG`] and [`DELAY_MARGIN_PERIODS`].
fn keeps_margins(l: &LoopReport, h: f64) -> bool {
    l.margins.as_ref().is_some_and(|m| {
        let (pm, dm) = margins_of(m, h);
        m.stable && enough(pm, dm)
    })
}

/// The least phase margin and the least delay margin of a design's loops, each with its loop.
type Worst<'a> = ((f64, &'a LoopReport), (f64, &'a LoopReport));

/// The least phase margin (deg) and delay margin (in control periods) over `loops`, with the loop of each;
/// None when a loop has no margins.
fn worst(loops: &[LoopReport], h: f64) -> Option<Worst<'_>> {
    let mut pm: Option<(f64, &LoopReport)> = None;
    let mut dm: Option<(f64, &LoopReport)> = None;
    for l in loops {
        let (p, d) = margins_of(l.margins.as_ref()?, h);
        if pm.is_none_or(|(x, _)| p < x) {
            pm = Some((p, l));
        }
        if dm.is_none_or(|(x, _)| d < x) {
            dm = Some((d, l));
        }
    }
    Some((pm?, dm?))
}

/// Designs `kind`'s gains for `scenario`'s vehicle, control rate and latency.
pub fn design(scenario: &Scenario, kind: ControllerKind) -> Result<Design, DesignError> {
    if !kind.is_feedback() {
        return Err(DesignError(format!("controller `{kind}` has no feedback to design")));
    }

    let facts = Facts::of(scenario)?;
    let h = facts.h;
    let Budget { attitude: att, position: pos, mut why } = budget(&facts);
    // The margins are of the loops as they read the estimator's belief (`super::belief`).
    let mut analysed = scenario.clone();
    // Noise reaches the controller only through an estimator.
    let noisy = scenario.estimator.kind != crate::estimator::EstimatorKind::Ideal && !scenario.sensors.is_ideal();
    let ratios: &[f64] = if kind.has_observer() { &OBSERVER_RATIOS } else { &OBSERVER_RATIOS[..1] };
    let (mut scale, mut ratio) = (1.0, 0);
    // x and y fly on the tilt loop: where they lack margin they are separated further from it, alone.
    let mut xy_scale = 1.0;
    // x and y's own least margins before the last step that slowed them alone (None once anything else
    // changed), and whether slowing them alone has stopped helping.
    let mut before_xy_step: Option<(f64, f64)> = None;
    let mut xy_stuck = false;
    // The slowest observer ratio still allowed (an index into `ratios`).
    let mut slowest = ratios.len() - 1;
    // The scale at which the margins first held: what the noise takes is counted from there.
    let mut margins_held: Option<f64> = None;
    let mut last = String::new();
    let mut noise_note: Option<String> = None;
    for _ in 0..=2 * BACKOFF_STEPS {
        let a = (att.0 * scale, att.1 * scale);
        let p = (pos.0 * scale * xy_scale, pos.1 * scale);
        apply(&mut analysed.controller, kind, (a, p), &facts, ratios[ratio]);
        let mut loops = report(&analysed);
        let Some(((mut pm, mut pm_at), (mut dm, mut dm_at))) = worst(&loops, h) else {
            let why_not = loops.iter().find_map(|l| l.not_linear.as_ref().map(ToString::to_string)).unwrap_or_default();
            return Err(DesignError(format!("the loops cannot be analysed linearly: {why_not}")));
        };
        let (mut pm_loop, mut dm_loop) = (pm_at.name.clone(), dm_at.name.clone());
        if !enough(pm, dm) {
            last = format!(
                "at {:.0} %: phase margin {pm:.1}° on {pm_loop}, delay margin {dm:.2} periods on {dm_loop}",
                100.0 * scale
            );
            let restored = margins_held.is_some() && ratio > 0;
            if restored {
                // An observer lowered for the noise came too close to its loop: back to the faster one, for
                // good, and the noise is taken by the bandwidths instead.
                ratio -= 1;
                slowest = ratio;
            }
            // The loops inside first: x and y alone only when every other loop keeps its margins, and while
            // that helps them. Where a range holds their gains (PX4's MPC_XY_VEL_P_ACC ≥ 1.2) it stops
            // helping: that step is undone and the tilt loop under them is slowed with the rest from then on.
            let xy_now = horizontal_margins(&loops, h);
            if let Some(before) = before_xy_step.take()
                && !(xy_now.0 > before.0 + 0.5 || xy_now.1 > 1.01 * before.1)
            {
                xy_scale /= 0.8;
                xy_stuck = true;
            }
            let inner_short = loops.iter().any(|l| !l.is_horizontal() && !keeps_margins(l, h));
            if !inner_short && !xy_stuck {
                xy_scale *= 0.8;
                before_xy_step = (!restored).then_some(xy_now);
            } else {
                scale *= 0.8;
            }
            if scale * xy_scale < 0.8f64.powi(BACKOFF_STEPS as i32) {
                break;
            }
            continue;
        }
        let first = margins_held.is_none();
        let held = *margins_held.get_or_insert(scale);
        if first && xy_scale < 1.0 {
            why.push(format!(
                "x/y separated further from the attitude loop: their bandwidth at {:.0} % of the rule's, where x and \
                 y keep {PHASE_MARGIN_DEG}° of phase and {DELAY_MARGIN_PERIODS} periods of delay margin",
                100.0 * xy_scale
            ));
        }
        if first && held < 1.0 {
            why.push(format!(
                "backed off to {:.0} % of those bandwidths, where every loop keeps {PHASE_MARGIN_DEG}° of phase \
                 and {DELAY_MARGIN_PERIODS} control periods of delay margin ({last})",
                100.0 * held
            ));
        }
        if noisy {
            let mut probe = super::noise_probe::probe(&analysed);
            let (mut share, mut on) = noise_share(&probe, &facts);
            if !within_budget(&probe, share) {
                let said = format!(
                    "in a quiet hover the sensors' noise moves the command on {} by {:.0} % of the authority \
                     (σ; at most {:.0} %), the rotors saturated at {:.1} % of the steps",
                    on.name(),
                    100.0 * share * NOISE_SHARE,
                    100.0 * NOISE_SHARE,
                    100.0 * probe.saturated
                );
                let tried = scale / held;
                before_xy_step = None;
                if ratio < slowest {
                    ratio += 1;
                } else {
                    scale *= 0.8;
                }
                if scale / held < MIN_NOISE_SCALE {
                    return Err(DesignError(format!(
                        "the sensors are too poor for a design on this vehicle: at {:.0} % of the bandwidths that \
                         keep the margins, {said}; lower would keep under {:.0} % of them, which is no design. \
                         The command on {} moves with {}",
                        100.0 * tried,
                        100.0 * MIN_NOISE_SCALE,
                        on.name(),
                        on.sources()
                    )));
                }
                noise_note = Some(said);
                continue;
            }
            if let Some(said) = noise_note.take() {
                why.push(format!(
                    "lowered for the sensors' noise ({said} before): observers at {} ω, bandwidths at {:.0} %",
                    ratios[ratio],
                    100.0 * scale / held
                ));
            }
            // The observers at the optimum of the rejection/noise trade-off, as `super::bandwidth` finds it:
            // of this observer speed and the slower ones that keep the margins and the noise budget, the one
            // of least tracking error flown on this scenario (a faster one is over the budget).
            if kind.has_observer() && ratio < slowest {
                let (chosen, flown) = observer_optimum(&analysed, kind, (a, p), &facts, (ratio, slowest), h);
                if chosen.ratio != ratio {
                    ratio = chosen.ratio;
                    analysed.controller = chosen.controller;
                    probe = chosen.probe;
                    (share, on) = noise_share(&probe, &facts);
                    loops = chosen.loops;
                    ((pm, pm_at), (dm, dm_at)) = worst(&loops, h).expect("the chosen observers keep the margins");
                    (pm_loop, dm_loop) = (pm_at.name.clone(), dm_at.name.clone());
                }
                why.push(format!(
                    "observers at {} ω: the least position RMSE flown on this scenario of the observer speeds that \
                     keep the margins and the noise budget ({})",
                    ratios[ratio],
                    flown.iter().map(|(r, e)| format!("{r} ω: {:.3} m", e)).collect::<Vec<_>>().join(", ")
                ));
            }
            if kind.is_sliding_mode() {
                widen_boundary_layers(&mut analysed.controller, &probe, &mut why);
            }
            why.push(format!(
                "in a quiet hover the sensors' noise moves the command by {:.1} % of the authority at most (σ, on \
                 {}), the rotors saturated at {:.1} % of the steps",
                100.0 * share * NOISE_SHARE,
                on.name(),
                100.0 * probe.saturated
            ));
        }
        why.push(format!(
            "least phase margin {pm:.1}° ({pm_loop}), least delay margin {dm:.1} control periods ({dm_loop})"
        ));
        let mut designed = scenario.clone();
        designed.controller = analysed.controller;
        return Ok(Design {
            scenario: designed,
            attitude_bandwidth: a,
            position_bandwidth: p,
            backoff: scale,
            margins: loops,
            derivation: why,
        });
    }
    Err(DesignError(format!(
        "no bandwidth keeps {PHASE_MARGIN_DEG}° of phase and {DELAY_MARGIN_PERIODS} control periods of delay \
         margin on every loop: the last try, {last}; the control period h = {h} s, the latency or the motor lag \
         is too slow for this vehicle"
    )))
}

/// Whether a quiet hover's `probe`, which used `share` of its noise budget, is within it.
fn within_budget(probe: &super::noise_probe::NoiseProbe, share: f64) -> bool {
    share <= 1.0 && probe.saturated <= MAX_NOISE_SATURATION && !probe.diverged
}

/// One observer speed of a design tried by [`observer_optimum`]: its controller (boundary layers not yet
/// widened), its loops and its quiet hover.
struct Candidate {
    ratio: usize,
    controller: crate::control::ControllerParams,
    loops: Vec<LoopReport>,
    probe: super::noise_probe::NoiseProbe,
}

/// Of the observer ratios `from..=slowest` (an index into [`OBSERVER_RATIOS`]) of a design at bandwidths `bw`,
/// `from` having kept the margins and the noise budget: the one of least tracking error
/// ([`super::bandwidth::tracking_error`]) flown on `scenario` among those that keep both (each with its
/// boundary layers widened for its own noise, as the design then does), and the errors flown.
fn observer_optimum(
    scenario: &Scenario,
    kind: ControllerKind,
    bw: Bandwidths,
    facts: &Facts,
    (from, slowest): (usize, usize),
    h: f64,
) -> (Candidate, Vec<(f64, f64)>) {
    let flown_with = |ratio: usize| -> Option<(Candidate, f64)> {
        let mut candidate = scenario.clone();
        apply(&mut candidate.controller, kind, bw, facts, OBSERVER_RATIOS[ratio]);
        let loops = report(&candidate);
        let ((pm, _), (dm, _)) = worst(&loops, h)?;
        let probe = super::noise_probe::probe(&candidate);
        if !enough(pm, dm) || !within_budget(&probe, noise_share(&probe, facts).0) {
            return None;
        }
        let controller = candidate.controller;
        if kind.is_sliding_mode() {
            widen_boundary_layers(&mut candidate.controller, &probe, &mut Vec::new());
        }
        let error = super::bandwidth::tracking_error(&candidate);
        Some((Candidate { ratio, controller, loops, probe }, error))
    };
    let mut flown: Vec<(Candidate, f64)> = (from..=slowest).filter_map(flown_with).collect();
    let errors = flown.iter().map(|(c, e)| (OBSERVER_RATIOS[c.ratio], *e)).collect();
    let best = (0..flown.len()).min_by(|&a, &b| flown[a].1.total_cmp(&flown[b].1)).expect("`from` keeps both");
    (flown.swap_remove(best).0, errors)
}

/// A commanded acceleration the quiet hover measures, against its own authority.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Channel {
    Roll,
    Pitch,
    Yaw,
    Thrust,
}

impl Channel {
    fn name(self) -> &'static str {
        match self {
            Self::Roll => "roll",
            Self::Pitch => "pitch",
            Self::Yaw => "yaw",
            Self::Thrust => "the thrust",
        }
    }

    /// What the command on this channel reads, for the error that names the sensors.
    fn sources(self) -> &'static str {
        match self {
            Self::Thrust => {
                "the position and velocity belief on z ([sensors.position], [sensors.velocity], [estimator])"
            }
            Self::Yaw => "the gyro and the heading ([sensors.gyro], [sensors.heading])",
            Self::Roll | Self::Pitch => {
                "the attitude belief ([sensors.gyro], [sensors.accel]) and, through the x/y commands, the position \
                 belief ([sensors.position], [sensors.velocity])"
            }
        }
    }
}

/// The worst share of its noise budget the probe's command used, and on which channel: σ of the commanded
/// angular acceleration against [`NOISE_SHARE`] of the rotors' largest on each axis, σ of the commanded
/// vertical acceleration against that share of the thrust margin.
fn noise_share(probe: &super::noise_probe::NoiseProbe, facts: &Facts) -> (f64, Channel) {
    let budget = |authority: f64| NOISE_SHARE * authority;
    [
        (probe.attitude_command.x / budget(facts.alpha.x), Channel::Roll),
        (probe.attitude_command.y / budget(facts.alpha.y), Channel::Pitch),
        (probe.attitude_command.z / budget(facts.alpha.z), Channel::Yaw),
        (probe.thrust_command / budget(facts.thrust_room), Channel::Thrust),
    ]
    .into_iter()
    .fold((0.0, Channel::Roll), |worst, x| if x.0 > worst.0 { x } else { worst })
}

/// Boundary layers at least 3 σ of the sliding variables' noise in the quiet hover, so that noise alone
/// keeps the law inside its linear region; k_s follows (k_s/Φ, the loop's linear gain, is kept).
fn widen_boundary_layers(
    c: &mut crate::control::ControllerParams,
    probe: &super::noise_probe::NoiseProbe,
    why: &mut Vec<String>,
) {
    for (gains, sigma, name) in
        [(&mut c.position, probe.position_surface, "position"), (&mut c.attitude, probe.attitude_surface, "attitude")]
    {
        let Some(phi) = gains.boundary_layer else { continue };
        let wanted = 3.0 * sigma.max_element();
        if wanted > phi {
            gains.k_s *= wanted / phi;
            gains.boundary_layer = Some(wanted);
            why.push(format!(
                "the {name} boundary layer widened from {phi:.3} to {wanted:.3}: 3 σ of its sliding variables' noise \
                 in a quiet hover (k_s with it, k_s/Φ kept)"
            ));
        }
    }
}

impl Design {
    /// The output file: a header saying what was derived from what, then the effective scenario.
    pub fn to_toml(&self, source: &str) -> String {
        let mut out = String::new();
        let kind = self.scenario.controller.kind;
        let _ = writeln!(out, "# Gains for `{kind}` designed by `quadsim design` from {source}:");
        for line in &self.derivation {
            let _ = writeln!(out, "#   {line}");
        }
        let _ = writeln!(
            out,
            "#   PID: kp = 3 ω², ki = ω³, kd = 3 ω (poles at −ω); se3: k_x, k_R = ω², k_v, k_Ω = 2 ω; px4: MC_*_P = ω_a, rate crossover 4 ω_a, MPC_*_P = ω_p; sliding mode: c = ω, k_s/Φ = 2 ω, k_s a tenth of \
             the authority; observers at 10 ω (at most π/(5 h) and 1/τ; 5 ω or 3 ω where the sensors' noise asks), IESO k = 3 ω0²; command filter at 3 ω_a."
        );
        let _ = writeln!(out, "#   (src/analysis/design.rs states the rules and their reasons.)");
        out + &self.scenario.to_toml()
    }
}
