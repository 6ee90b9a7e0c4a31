/* quadsim_controller.h: the interface of an exported quadsim controller.
 *
 * @ORIGIN@
 *
 * Units are SI throughout: metres, seconds, radians, newtons, newton-metres. The inertial frame has z up;
 * the attitude is the ZYX Euler angles (roll phi, pitch theta, yaw psi) of the body frame; body rates are
 * in the body frame.
 *
 * Use: qs_init once with the measurement at start, then qs_step once every control period
 * (QS_CONTROL_PERIOD seconds) with the measurement, the reference and what the actuators realised of
 * the previous period's command. Nothing is allocated; the whole state is the qs_controller struct.
 * Compile with -ffp-contract=off (no fused multiply-add), so that the arithmetic is quadsim's own.
 */
#ifndef QUADSIM_CONTROLLER_H
#define QUADSIM_CONTROLLER_H

#include "quadsim_config.h"

/* What the flight computer knows at a control step. */
typedef struct {
    double position[3];  /* p (m, inertial) */
    double velocity[3];  /* dp/dt (m/s, inertial) */
    double attitude[3];  /* (phi, theta, psi) (rad), ZYX; roll and yaw may run past +-pi */
    double body_rate[3]; /* omega (rad/s, body frame) */
    /* The estimator's position/velocity resets so far: their count and summed jumps (m, m/s). An
     * estimator that never jumps leaves them zero. The controller shifts its observer by a new jump, so
     * that a fix after an outage is not taken for motion. */
    unsigned long reset_count;
    double reset_position[3];
    double reset_velocity[3];
} qs_measurement;

/* What the vehicle should do at that instant. */
typedef struct {
    double position[3];     /* p_d (m) */
    double velocity[3];     /* dp_d/dt (m/s) */
    double acceleration[3]; /* d2p_d/dt2 (m/s^2) */
    double yaw;             /* psi_d (rad) */
    double yaw_rate;        /* (rad/s) */
    double yaw_acceleration; /* (rad/s^2) */
    int has_tilt;           /* an attitude test: the position loop off, roll and pitch commanded below */
    double tilt[2];         /* (phi_d, theta_d) (rad), read when has_tilt */
} qs_reference;

/* What acted over the previous control period: the thrust and torques the actuators realised of the
 * command in effect (the command itself when they could give it), and whether they had to clip it. */
typedef struct {
    double u[4];  /* u1 (N, along body z), u2..u4 (N m, body x, y, z) */
    int clamped;  /* non-zero: the rotors could not give what was asked */
} qs_actuation;

/* The command: thrust u1 (N) and body torques u2..u4 (N m). */
typedef struct {
    double u[4];
} qs_command;

#if QS_OBSERVERS
/* One loop's three-channel extended state observer: estimated value, rate and disturbance (in
 * acceleration units) per axis. */
typedef struct {
    double value[3];
    double rate[3];
    double accel[3];
} qs_observer;
#endif

/* The controller's whole state. */
typedef struct {
#if QS_OBSERVERS
    qs_observer position_observer;
    qs_observer attitude_observer;
#endif
#if !QS_SLIDING_MODE
    double position_integral[3]; /* PID integral of the position error (m s) */
    double attitude_integral[3]; /* PID integral of the attitude error (rad s) */
#endif
    /* The command filter of roll and pitch (value, rate), and the difference mode's memory. */
    double filter_value[2];
    double filter_rate[2];
    double filter_previous[2];
    double filter_previous_rate[2];
    double filter_rate_out[2];
    double filter_accel_out[2];
    int filter_started;
    /* What the next period's update needs from the last command. */
    double last_virtual_control[3];
    double last_tilt_command[2];
    double last_thrust_direction[3];
    double last_position_error[3];
    double last_attitude_error[3];
    int last_tilt_limited;
    double last_position[3]; /* the measurement the last command was made for */
    double last_attitude[3];
    int commanded;           /* a command has been made since qs_init */
    unsigned long reset_count;
    double reset_position[3];
    double reset_velocity[3];
} qs_controller;

/* Starts the controller on the measurement at start (its observers at that position, velocity, attitude
 * and Euler rate). */
void qs_init(qs_controller *c, const qs_measurement *initial);

/* One control period: first the observers, filters and integrators advance over the period that ended
 * (from the measurement it began with and `applied`, ignored on the first call), then the command for
 * `m` and `r` is written to `out`. */
void qs_step(qs_controller *c, const qs_measurement *m, const qs_reference *r, const qs_actuation *applied,
             qs_command *out);

#endif
