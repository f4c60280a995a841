/* sim/control.h - winches, the receiver's PID position control, slews (seed 000 §III).
 *
 * DESIGN
 * A sim_control_def (plain struct, default constructor) names the winches (one per line,
 * at the line's ground end a, which must be a fixed point), the controlled point (the
 * confluence point / receiver), the PID gains, the control rate, the initial target and a
 * list of moves (slews). sim_control_create() compiles it for one model and one run: it
 * solves inverse statics (sim/statics.h) once per target for the tether lengths that put
 * the point there in the mean wind, and allocates one object holding all the run's control
 * state. sim_control_step() is called before every integration step (sim_run_hooks);
 * it allocates nothing and costs O(winches).
 *
 * Target (000 eq 21): p_d = c + R [cos az sin za, sin az sin za, cos za] (c = the
 * hemisphere's centre, default the origin; za may be negative: -60 deg lies on the -X side
 * at az = 0), or p_d = (x, y, z).
 *
 * Winch model. The winch changes its line's unstretched length L_j (sim_data_set_line_length:
 * every element scaled, masses follow; docs/model.md §15). Every control period T_c
 * (control_dt_s, default one step) the controller computes a commanded length for the end
 * of the period, and the winch runs at the constant speed v_j = (L_cmd - L_j) / T_c over
 * it, clamped to |v_j| <= max_speed and |T_j v_j| <= max_power (T_j the tension at the
 * winch). L_j advances by v_j dt at the start of every integration step (held over the
 * step). Power P_j = T_j v_j (W; positive = paying out, the line pulls the drum).
 * T_j here is the axial force of the line's bottom element at the last force evaluation
 * (<= 1 step old); the end tension channel "<line>.tension_a" also includes half the
 * bottom element's weight and drag (0.5% more for the LAR tethers).
 *
 * Controller (000 eq 19-20), per winch j, the measured position p of the point:
 *   e_j = |p - p_Wj| - |p_d - p_Wj|                                   (m)
 *   de_j/dt = (p - p_Wj) . v / |p - p_Wj| - d/dt |p_d(t) - p_Wj|      (m/s)
 *   dL_j = -(k_P e_j + k_D de_j/dt + k_I int e_j dt)                  (m)
 *   L_cmd,j = L_nom,j(t + T_c) + dL_j
 * v is the point's velocity from the state ("measured accurately", 000 §III); the target's
 * rate by a central difference of the schedule (1 ms). The integral is a rectangle sum at
 * the control rate, frozen while the winch saturates (anti-windup) and reset when the
 * controller is switched on or off by a move.
 *
 * Nominal lengths L_nom (feed-forward). Before any move: the inverse-statics lengths of the
 * initial target (or the given lengths). A move from target A (lengths L_A) to target B
 * (L_B) over [t0, t0 + T] with s(tau) = tau/T - sin(2 pi tau/T)/(2 pi) (000 eq 23):
 *   open loop:   L_nom = L_A + (L_B - L_A) s; the PID is off from the move's start on
 *                (000: slewing "without the controller active");
 *   closed loop: p_d(t) follows the same s on zenith, azimuth and radius (both targets
 *                spherical about the same centre) or on x, y, z, and
 *                L_nom = L_A + (c(t) - c_A) + s [(L_B - L_A) - (c_B - c_A)], c(t) = |p_d(t) - p_W|,
 *                the chord change plus a blend of the sag/stretch correction, so the PID
 *                corrects only the residual (our choice: 000 does not say).
 * After a move: L_nom = L_B. The PID runs when enabled and the latest move that has started
 * is closed loop (or there is none).
 *
 * Metrics, at every control update (every step by default) at t >= metrics start:
 *   E_max = max |p - p_d| (000 eq 22), its parts in and out of the focal plane (the plane
 *   through p_d normal to n = (p_d - c)/|p_d - c|, 000 Fig. 7): e_out = (p - p_d).n (signed),
 *   e_in = |(p - p_d) - e_out n|; P_max = max_j max_t |T_j v_j| (000 eq 22).
 */
#ifndef SIM_CONTROL_H
#define SIM_CONTROL_H

#include "sim/error.h"
#include "sim/statics.h"
#include "sim/system.h"

#define SIM_CONTROL_MAX_WINCHES 16
#define SIM_CONTROL_MAX_MOVES   64

typedef struct sim_target_def {
  int spherical;      /* 1: zenith, azimuth, radius about center_m (000 eq 21); 0: pos_m */
  double zenith_rad;  /* theta_za, from +Z (rad); negative = the far side */
  double azimuth_rad; /* theta_az, counter-clockwise from +X (rad) */
  double radius_m;    /* R (m), 500 for the LAR */
  double center_m[3]; /* centre of the hemisphere, inertial (m) */
  double pos_m[3];    /* the target when not spherical, inertial (m) */
} sim_target_def;

typedef enum { SIM_MOVE_CLOSED_LOOP, SIM_MOVE_OPEN_LOOP, SIM_MOVE_KIND_COUNT } sim_move_kind;
extern const char *const sim_move_kind_names[SIM_MOVE_KIND_COUNT];

typedef struct sim_move_def {
  double start_s;        /* when the move begins (s), >= 0, after the previous move ends */
  double duration_s;     /* T of 000 eq 23 (s), > 0 */
  sim_move_kind kind;    /* open or closed loop */
  sim_target_def target; /* where it ends */
} sim_move_def;

/* What the PID's derivative term differentiates (docs/model.md §15.4).
 * MEASUREMENT (default): de_j/dt is replaced by d|p - p_Wj|/dt, the rate of the measured
 *   distance only; the target's own rate is not differentiated, so a change of target
 *   never kicks the winches (derivative on the measurement). On a fixed target both
 *   forms are identical.
 * ERROR: de_j/dt = d|p - p_Wj|/dt - d|p_d(t) - p_Wj|/dt (000 eq 20 literally). */
typedef enum { SIM_DERIV_MEASUREMENT, SIM_DERIV_ERROR, SIM_DERIV_COUNT } sim_derivative_mode;
extern const char *const sim_derivative_mode_names[SIM_DERIV_COUNT];

/* One gain set of a schedule (000 §III.B): used while the mean wind direction relative to
 * the target's azimuth, d = wrap(theta_w - theta_az) in [0, 2 pi), lies in the sector
 * [from_rad, to_rad) (taken modulo 2 pi; from > to wraps through 0). 000: 5.3, 3, 3 for
 * theta_az + 120 < theta_w < theta_az + 240 deg, 5, 3, 1 elsewhere. theta_w is the mean
 * wind's direction in this project's convention (blowing toward, CCW from +X), theta_az
 * the azimuth of p_d - center (of the current target). The first matching set wins; no
 * match = the def's kp, kd_s, ki_1_s. */
typedef struct sim_gain_set {
  double from_rad, to_rad; /* sector of theta_w - theta_az (rad) */
  double kp;               /* k_P (-) */
  double kd_s;             /* k_D (s) */
  double ki_1_s;           /* k_I (1/s) */
} sim_gain_set;

#define SIM_CONTROL_MAX_GAIN_SETS 8

typedef struct sim_winch_def {
  int line;             /* the line it reels in/out; the winch sits at its end a (fixed point) */
  double max_speed_m_s; /* |dL/dt| limit (m/s); 0 = none */
  double max_power_W;   /* |T dL/dt| limit (W); 0 = none (000: 50 kW budget) */
} sim_winch_def;

typedef struct sim_control_def {
  int n_winches;
  sim_winch_def winches[SIM_CONTROL_MAX_WINCHES];
  int point;               /* the controlled point (the receiver), index; -1 = none */
  int enabled;             /* 1: PID on (000), 0: passive winches holding L_nom (001's flights) */
  double kp;               /* k_P (-), 000: 5 (and 5.3) */
  double kd_s;             /* k_D (s), 000: 3 */
  double ki_1_s;           /* k_I (1/s), 000: 1 (and 3) */
  double control_dt_s;     /* control period T_c (s); 0 = every integration step */
  int has_target;          /* 1: target is set */
  sim_target_def target;   /* initial target p_d */
  int lengths_from_target; /* 1: start with the inverse-statics lengths of the target
                              (default); 0: the lines' given lengths */
  int n_moves;
  sim_move_def moves[SIM_CONTROL_MAX_MOVES];
  sim_inverse_config inverse;     /* settings of the inverse statics (point, lines, target set
                                     per solve) */
  sim_derivative_mode derivative; /* what the D term differentiates; default MEASUREMENT */
  int n_gain_sets;                /* 0..SIM_CONTROL_MAX_GAIN_SETS */
  sim_gain_set gain_sets[SIM_CONTROL_MAX_GAIN_SETS];
  double metrics_start_s; /* E_max, P_max and the other maxima count from this time (s);
                             < 0 = default: the end of the turbulence ramp-in of the model's
                             wind (0 without turbulence) */
} sim_control_def;

/* The gain set index of def at wind direction theta_w and target azimuth theta_az (rad):
 * the first sector that contains wrap(theta_w - theta_az), or -1 (the def's own gains). */
int sim_control_gain_set_at(const sim_control_def *def, double theta_w_rad, double theta_az_rad);

sim_control_def sim_default_control_def(void);

/* Target position p_d (m) (3). */
void sim_target_position(const sim_target_def *t, double p[3]);

typedef struct sim_control_metrics {
  double e_max_m;                                  /* E_max = max |p - p_d| (m) */
  double e_in_plane_max_m;                         /* max focal-plane part (m) */
  double e_out_plane_max_m;                        /* max |out-of-plane part| (m) */
  double p_max_W;                                  /* P_max over all winches (W) */
  double p_max_winch_W[SIM_CONTROL_MAX_WINCHES];   /* per winch (W) */
  double speed_max_m_s[SIM_CONTROL_MAX_WINCHES];   /* max |v_j| (m/s) */
  long saturated_updates[SIM_CONTROL_MAX_WINCHES]; /* control updates at a limit (-) */
  long updates;                                    /* control updates (-) */
  double start_s;        /* the maxima above count from this time (s) (the window's start) */
  double t_e_max_s;      /* when E_max occurred (s) */
  double t_p_max_s;      /* when P_max occurred (s) */
  int gain_set;          /* gain set in use at the last update: -1 = the base gains */
  long gain_set_updates; /* updates that used a scheduled set (not the base gains) (-) */
} sim_control_metrics;

typedef struct sim_control sim_control;

/* Compiles def for the model: validates it, solves the inverse statics of every target
 * (using a scratch sim_data) and allocates the run state. Returns 0 or < 0 with err. */
int sim_control_create(const sim_model *m, const sim_control_def *def, sim_control **out,
                       sim_error *err);
void sim_control_free(sim_control *c);

/* Brings d to the start of the run: the winch lines get their initial nominal lengths (the
 * initial target's inverse-statics lengths when lengths_from_target, else unchanged). When
 * at_equilibrium, d's free nodes are also set to the inverse-statics equilibrium of the
 * initial target (at rest); otherwise positions are left alone. Resets the controller. */
void sim_control_start(sim_control *c, const sim_model *m, sim_data *d, int at_equilibrium);

/* Inverse-statics lengths of target k (0 = the initial one, k = i + 1 for move i), in
 * winch order (m); NULL if k is out of range or there is no target. */
const double *sim_control_target_lengths(const sim_control *c, int k);

/* Before each integration step of dt at d->t: control update when due, then the winch lines
 * get the mean of their length ramp over the step (the winch runs at v_j until the control
 * period ends, then holds). Returns 0. */
int sim_control_step(const sim_model *m, sim_control *c, sim_data *d, double dt, sim_error *err);

/* After the step (d->t advanced): the winch lines get their lengths at the step's end, so that
 * samples, tensions and the next update see L_j(t). Returns 0. (A caller that never calls it
 * still gets the right winch motion: sim_control_step takes the previous step's end lengths when
 * d->t has moved on; only its samples then see the lines at the step's mean length.) */
int sim_control_after_step(const sim_model *m, sim_control *c, sim_data *d);

/* Winch j's line length L_j at the data's time (m) (the controller's own value). */
double sim_control_winch_length(const sim_control *c, int j);

/* Channels: names, units, and the values at the data's current state (call after
 * sim_update_outputs). Per winch (by line name): length (m), speed (m/s), power (W),
 * winch_error e_j (m); then control.error, control.error_in_plane,
 * control.error_out_of_plane (m), control.target_x/_y/_z (m) when there is a target. */
int sim_control_channel_count(const sim_control *c);
const char *sim_control_channel_name(const sim_control *c, int i);
const char *sim_control_channel_unit(const sim_control *c, int i);
void sim_control_channel_values(const sim_model *m, const sim_control *c, const sim_data *d,
                                double *out);

/* Adaptors with the signatures of sim_run_hooks.before_step / before_sample (actuator = a
 * sim_control *). */
int sim_control_hook_after_step(void *control, const sim_model *m, sim_data *d, double dt,
                                sim_error *err);
int sim_control_hook_step(void *control, const sim_model *m, sim_data *d, double dt,
                          sim_error *err);
void sim_control_hook_sample(void *control, const sim_model *m, const sim_data *d, double *extra);

const sim_control_metrics *sim_control_get_metrics(const sim_control *c);
/* Current target p_d at time t (m) (3). */
void sim_control_target_at(const sim_control *c, double t, double p[3]);

#endif
