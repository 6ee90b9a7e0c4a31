/* quadsim_controller.c: an exported quadsim controller, self-contained.
 *
 * @ORIGIN@
 *
 * The hierarchical controller (the paper's Figure 2):
 *   position loop, eqs. 14 and 37:  u_v = p''_d - f(e, e') - (d^ + k m e_o)/m,   e = p - p_d
 *   thrust and attitude commands, eqs. 14 and 38:
 *     u1 = m (g + u_vz) / (cos phi cos theta),
 *     phi_d = asin(m (u_vx sin psi - u_vy cos psi) / u1),  theta_d = atan((u_vx cos psi + u_vy sin psi)/(g + u_vz)),
 *     both limited to +-QS_MAX_TILT
 *   attitude loop, eq. 51:  u_{2..4} = I (eta''_d - f(e_a, e_a') - D^ - k e_o),   e_a = eta - eta_d
 * where the feedback f is the sliding-mode law (eqs. 9, 37, 51: s = c e + e', f = c e' + k_s sw(s)) or a
 * PID (f = kp e + ki int(e) + kd e'), and the extended state observers (eqs. 10, 34-35, 48) are the exact
 * zero-order-hold discretisation quadsim runs. Every operation is in quadsim's order, so that this code
 * gives quadsim's commands to rounding.
 *
 * libm: sin, cos, asin, atan (eq. 38), tanh (the tanh switching function) and floor (angle wrapping).
 */
#include <math.h>

#include "quadsim_controller.h"

/* ---- the scenario's constants ------------------------------------------------------------------ */

typedef struct {
    double c[3];           /* sliding-surface slope (1/s) */
    double k_s[3];         /* sliding gain (m/s^2 or rad/s^2) */
    int switching;         /* QS_SIGN, QS_SAT or QS_TANH */
    double boundary_layer; /* Phi (m/s or rad/s) */
} qs_sliding_gains;

typedef struct {
    double kp[3], ki[3], kd[3]; /* in acceleration units: (m/s^2 or rad/s^2) per unit error */
} qs_pid_gains;

typedef struct {
    /* value+ = value + f01 rate + f02 accel + g0 a + l[0] e_o;  rate+ = rate + f12 accel + g1 a + l[1] e_o;
     * accel+ = accel + l[2] e_o, with e_o = y - value; l[row][axis]. */
    double f01, f02, f12, g0, g1;
    double l[3][3];
    double disturbance_scale;  /* d^ = disturbance_scale accel (N for position, rad/s^2 for attitude) */
    double innovation_gain[3]; /* compensated d^ + innovation_gain e_o: k m (position), k (attitude) */
} qs_observer_gains;

typedef struct {
    double omega, zeta;  /* x1'' = omega^2 (u - x1) - 2 zeta omega x1' */
    double phi[2][2];    /* exact zero-order hold: x+ = phi x + gamma u */
    double gamma[2];
    double h;            /* difference mode: the period (s) */
    double smoothing;    /* difference mode: the low-pass gain 1 - exp(-h/tau) (1: none) */
} qs_filter_gains;

@CONSTANTS@

/* ---- helpers ------------------------------------------------------------------------------------ */

static const double QS_PI = 3.141592653589793;
static const double QS_TAU = 6.283185307179586;

static double qs_clamp(double x, double lo, double hi) {
    if (x < lo) x = lo;
    if (x > hi) x = hi;
    return x;
}

/* An angle error the short way round, to [-pi, pi]. */
static double qs_wrap(double a) {
    if (-QS_PI <= a && a <= QS_PI) return a;
    return a - QS_TAU * floor((a + QS_PI) / QS_TAU);
}

#if QS_SLIDING_MODE
/* sw(s): sign(s) (eq. 9), sat(s/Phi) or tanh(s/Phi). */
static double qs_switch(int kind, double s, double phi) {
    if (kind == QS_SIGN) return s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0);
    if (kind == QS_SAT) return qs_clamp(s / phi, -1.0, 1.0);
    return tanh(s / phi);
}

/* f = c e' + k_s sw(s), s = c e + e'. */
static void qs_feedback(const qs_sliding_gains *k, const double e[3], const double de[3], const double *unused,
                        double f[3]) {
    (void)unused;
    for (int i = 0; i < 3; i++) {
        double s = k->c[i] * e[i] + de[i];
        f[i] = k->c[i] * de[i] + k->k_s[i] * qs_switch(k->switching, s, k->boundary_layer);
    }
}
#else
/* f = kp e + ki int(e) + kd e'. */
static void qs_feedback(const qs_pid_gains *k, const double e[3], const double de[3], const double integral[3],
                        double f[3]) {
    for (int i = 0; i < 3; i++) f[i] = k->kp[i] * e[i] + k->ki[i] * integral[i] + k->kd[i] * de[i];
}

/* The integral advances from the error at the period's start, and holds while the command is not
 * realised (conditional integration against wind-up). */
static void qs_integrate(double integral[3], const double e[3], int hold) {
    if (hold) return;
    for (int i = 0; i < 3; i++) integral[i] = integral[i] + QS_CONTROL_PERIOD * e[i];
}
#endif

#if QS_OBSERVERS
/* The raw estimate d^, and what the law cancels: d^ + innovation_gain e_o. */
static void qs_estimate(const qs_observer *o, const qs_observer_gains *k, const double y[3], double compensated[3]) {
    for (int i = 0; i < 3; i++) {
        double innovation = y[i] - o->value[i];
        double disturbance = o->accel[i] * k->disturbance_scale;
        compensated[i] = disturbance + k->innovation_gain[i] * innovation;
    }
}

/* One period of the observer from the measurement y and the acceleration input a that acted. */
static void qs_observe(qs_observer *o, const qs_observer_gains *k, const double y[3], const double a[3]) {
    for (int i = 0; i < 3; i++) {
        double e = y[i] - o->value[i];
        double value = o->value[i] + k->f01 * o->rate[i] + k->f02 * o->accel[i] + k->g0 * a[i] + k->l[0][i] * e;
        double rate = o->rate[i] + k->f12 * o->accel[i] + k->g1 * a[i] + k->l[1][i] * e;
        double accel = o->accel[i] + k->l[2][i] * e;
        o->value[i] = value;
        o->rate[i] = rate;
        o->accel[i] = accel;
    }
}
#endif

/* eta' = W(eta) omega (eq. 2). */
static void qs_euler_rates(const double trig[6], const double w[3], double rates[3]) {
    double sf = trig[0], cf = trig[1];
    double sec = 1.0 / trig[3];
    double a = (w[1] * sf + w[2] * cf) * sec;
    rates[0] = w[0] + a * trig[2];
    rates[1] = w[1] * cf - w[2] * sf;
    rates[2] = a;
}

/* sin and cos of (phi, theta, psi). */
static void qs_trig(const double eta[3], double trig[6]) {
    for (int i = 0; i < 3; i++) {
        trig[2 * i] = sin(eta[i]);
        trig[2 * i + 1] = cos(eta[i]);
    }
}

/* ---- the command filter of roll and pitch ------------------------------------------------------- */

/* The derivatives (rate, acceleration) the attitude loop uses for the command u. */
static void qs_filter_derivatives(qs_controller *c, const double u[2], double rate[2], double accel[2]) {
    const qs_filter_gains *k = &QS_FILTER;
    if (!c->filter_started) {
        for (int i = 0; i < 2; i++) {
            c->filter_value[i] = u[i];
            c->filter_rate[i] = 0.0;
            c->filter_previous[i] = u[i];
        }
        c->filter_started = 1;
    }
    for (int i = 0; i < 2; i++) {
#if QS_DERIVATIVES == QS_DERIVATIVES_FILTER
        rate[i] = c->filter_rate[i];
        accel[i] = k->omega * k->omega * (u[i] - c->filter_value[i]) - 2.0 * k->zeta * k->omega * c->filter_rate[i];
#elif QS_DERIVATIVES == QS_DERIVATIVES_NONE
        (void)k;
        rate[i] = 0.0;
        accel[i] = 0.0;
#else
        double raw_rate = (u[i] - c->filter_previous[i]) / k->h;
        double raw_accel = (raw_rate - c->filter_previous_rate[i]) / k->h;
        rate[i] = c->filter_rate_out[i] + k->smoothing * (raw_rate - c->filter_rate_out[i]);
        accel[i] = c->filter_accel_out[i] + k->smoothing * (raw_accel - c->filter_accel_out[i]);
#endif
    }
}

/* One period of the filter with the command u held. */
static void qs_filter_advance(qs_controller *c, const double u[2]) {
#if QS_DERIVATIVES == QS_DERIVATIVES_FILTER
    const qs_filter_gains *k = &QS_FILTER;
    for (int i = 0; i < 2; i++) {
        double x1 = c->filter_value[i], x2 = c->filter_rate[i];
        c->filter_value[i] = k->phi[0][0] * x1 + k->phi[0][1] * x2 + k->gamma[0] * u[i];
        c->filter_rate[i] = k->phi[1][0] * x1 + k->phi[1][1] * x2 + k->gamma[1] * u[i];
    }
#elif QS_DERIVATIVES == QS_DERIVATIVES_DIFFERENCE
    double rate[2], accel[2];
    qs_filter_derivatives(c, u, rate, accel);
    for (int i = 0; i < 2; i++) {
        c->filter_previous_rate[i] = (u[i] - c->filter_previous[i]) / QS_FILTER.h;
        c->filter_previous[i] = u[i];
        c->filter_rate_out[i] = rate[i];
        c->filter_accel_out[i] = accel[i];
    }
#else
    (void)c;
    (void)u;
#endif
}

/* ---- the controller ----------------------------------------------------------------------------- */

void qs_init(qs_controller *c, const qs_measurement *initial) {
    double trig[6], rates[3];
    qs_trig(initial->attitude, trig);
    qs_euler_rates(trig, initial->body_rate, rates);
    for (int i = 0; i < 3; i++) {
#if QS_OBSERVERS
        c->position_observer.value[i] = initial->position[i];
        c->position_observer.rate[i] = initial->velocity[i];
        c->position_observer.accel[i] = 0.0;
        c->attitude_observer.value[i] = initial->attitude[i];
        c->attitude_observer.rate[i] = rates[i];
        c->attitude_observer.accel[i] = 0.0;
#endif
#if !QS_SLIDING_MODE
        c->position_integral[i] = 0.0;
        c->attitude_integral[i] = 0.0;
#endif
        c->last_virtual_control[i] = 0.0;
        c->last_thrust_direction[i] = i == 2 ? 1.0 : 0.0;
        c->last_position_error[i] = 0.0;
        c->last_attitude_error[i] = 0.0;
        c->last_position[i] = initial->position[i];
        c->last_attitude[i] = initial->attitude[i];
        c->reset_position[i] = initial->reset_position[i];
        c->reset_velocity[i] = initial->reset_velocity[i];
    }
    for (int i = 0; i < 2; i++) {
        c->filter_value[i] = c->filter_rate[i] = 0.0;
        c->filter_previous[i] = c->filter_previous_rate[i] = 0.0;
        c->filter_rate_out[i] = c->filter_accel_out[i] = 0.0;
        c->last_tilt_command[i] = 0.0;
    }
    c->filter_started = 0;
    c->last_tilt_limited = 0;
    c->commanded = 0;
    c->reset_count = initial->reset_count;
}

/* The observers, the filter and the integrators over the period that began with the last command. */
static void qs_update(qs_controller *c, const qs_actuation *applied) {
#if QS_OBSERVERS
    double a[3];
    for (int i = 0; i < 3; i++) {
        double unit_z = i == 2 ? 1.0 : 0.0;
        a[i] = c->last_thrust_direction[i] * (applied->u[0] / QS_MASS) - unit_z * QS_GRAVITY;
    }
#if QS_XY_INPUT_COMMANDED
    a[0] = c->last_virtual_control[0];
    a[1] = c->last_virtual_control[1];
#endif
    qs_observe(&c->position_observer, &QS_POSITION_OBSERVER, c->last_position, a);
    for (int i = 0; i < 3; i++) a[i] = applied->u[i + 1] / QS_INERTIA[i];
    qs_observe(&c->attitude_observer, &QS_ATTITUDE_OBSERVER, c->last_attitude, a);
#endif
    qs_filter_advance(c, c->last_tilt_command);
#if !QS_SLIDING_MODE
    qs_integrate(c->position_integral, c->last_position_error, applied->clamped || c->last_tilt_limited);
    qs_integrate(c->attitude_integral, c->last_attitude_error, applied->clamped);
#else
    (void)applied;
#endif
}

void qs_step(qs_controller *c, const qs_measurement *x, const qs_reference *r, const qs_actuation *applied,
             qs_command *out) {
    if (c->commanded) qs_update(c, applied);
    c->commanded = 1;

    /* A new estimator reset moves the position observer with the belief. */
    if (x->reset_count != c->reset_count) {
        for (int i = 0; i < 3; i++) {
#if QS_OBSERVERS
            c->position_observer.value[i] += x->reset_position[i] - c->reset_position[i];
            c->position_observer.rate[i] += x->reset_velocity[i] - c->reset_velocity[i];
#endif
            c->reset_position[i] = x->reset_position[i];
            c->reset_velocity[i] = x->reset_velocity[i];
        }
        c->reset_count = x->reset_count;
    }
    double trig[6];
    qs_trig(x->attitude, trig);
    double sf = trig[0], cf = trig[1], st = trig[2], ct = trig[3], sy = trig[4], cy = trig[5];
    double m = QS_MASS, g = QS_GRAVITY;

    /* Position loop (eq. 37). */
    double e[3], de[3], velocity[3], compensation[3] = {0.0, 0.0, 0.0}, feedback[3], u_v[3];
    for (int i = 0; i < 3; i++) velocity[i] = x->velocity[i];
#if QS_OBSERVERS
    qs_estimate(&c->position_observer, &QS_POSITION_OBSERVER, x->position, compensation);
#if QS_VELOCITY_FROM_OBSERVER
    for (int i = 0; i < 3; i++) velocity[i] = c->position_observer.rate[i];
#endif
#endif
    for (int i = 0; i < 3; i++) {
        e[i] = x->position[i] - r->position[i];
        de[i] = velocity[i] - r->velocity[i];
    }
    qs_feedback(&QS_POSITION_LAW, e, de, QS_POSITION_INTEGRAL, feedback);
    for (int i = 0; i < 3; i++)
        u_v[i] = r->has_tilt ? 0.0 : r->acceleration[i] - feedback[i] - compensation[i] / m;
    double thrust_direction[3] = {cf * st * cy + sf * sy, cf * st * sy - sf * cy, cf * ct};
    double thrust = m * (g + u_v[2]) / thrust_direction[2];

    /* Attitude commands (eq. 38) at the measured yaw, limited. */
    double roll_raw, pitch_raw;
    if (r->has_tilt) {
        roll_raw = r->tilt[0];
        pitch_raw = r->tilt[1];
    } else {
        double roll_arg = thrust != 0.0 ? m * (u_v[0] * sy - u_v[1] * cy) / thrust : 0.0;
        roll_raw = asin(qs_clamp(roll_arg, -1.0, 1.0));
        pitch_raw = atan((u_v[0] * cy + u_v[1] * sy) / (g + u_v[2]));
    }
    double roll = qs_clamp(roll_raw, -QS_MAX_TILT, QS_MAX_TILT);
    double pitch = qs_clamp(pitch_raw, -QS_MAX_TILT, QS_MAX_TILT);
    double tilt_command[2] = {roll, pitch}, tilt_rate[2], tilt_accel[2];
    qs_filter_derivatives(c, tilt_command, tilt_rate, tilt_accel);
    double eta_d[3] = {roll, pitch, r->yaw};
    double eta_rate_d[3] = {tilt_rate[0], tilt_rate[1], r->yaw_rate};
    double eta_accel_d[3] = {tilt_accel[0], tilt_accel[1], r->yaw_acceleration};

    /* Attitude loop (eq. 51); the roll and yaw errors go the short way. */
    double e_a[3], de_a[3], rates[3], compensation_a[3] = {0.0, 0.0, 0.0}, feedback_a[3];
    for (int i = 0; i < 3; i++) e_a[i] = x->attitude[i] - eta_d[i];
    e_a[0] = qs_wrap(e_a[0]);
    e_a[2] = qs_wrap(e_a[2]);
    qs_euler_rates(trig, x->body_rate, rates);
#if QS_OBSERVERS
    qs_estimate(&c->attitude_observer, &QS_ATTITUDE_OBSERVER, x->attitude, compensation_a);
#if QS_VELOCITY_FROM_OBSERVER
    for (int i = 0; i < 3; i++) rates[i] = c->attitude_observer.rate[i];
#endif
#endif
    for (int i = 0; i < 3; i++) de_a[i] = rates[i] - eta_rate_d[i];
    qs_feedback(&QS_ATTITUDE_LAW, e_a, de_a, QS_ATTITUDE_INTEGRAL, feedback_a);

    out->u[0] = thrust;
    for (int i = 0; i < 3; i++) out->u[i + 1] = QS_INERTIA[i] * (eta_accel_d[i] - feedback_a[i] - compensation_a[i]);

    for (int i = 0; i < 3; i++) {
        c->last_virtual_control[i] = u_v[i];
        c->last_thrust_direction[i] = thrust_direction[i];
        c->last_position_error[i] = e[i];
        c->last_attitude_error[i] = e_a[i];
        c->last_position[i] = x->position[i];
        c->last_attitude[i] = x->attitude[i];
    }
    c->last_tilt_command[0] = roll;
    c->last_tilt_command[1] = pitch;
    /* With the position loop off (an attitude test), its integral holds. */
    c->last_tilt_limited = roll != roll_raw || pitch != pitch_raw || r->has_tilt;
}
