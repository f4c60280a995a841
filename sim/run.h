/* sim/run.h - the step loop: integrate, check health, sample channels, report progress.
 *
 * DESIGN
 * A run steps a sim_data with a named integrator at a fixed dt for duration_s. Every
 * output_dt_s it evaluates the recorded channels into a caller-owned row, feeds the
 * per-channel streaming statistics and hands the row to hooks->on_sample (the CLI
 * writes CSV, the server its trajectory file). Progress and cancellation travel
 * through the same per-run hooks struct: no globals, no I/O here. Every step the
 * state's sum is checked for NaN/Inf (one add per state entry); every check_every
 * steps and at each sample the full sim_check_state() runs. A divergence fails with
 * the time, the node and a hint built from the model's stable-step estimate.
 */
#ifndef SIM_RUN_H
#define SIM_RUN_H

#include "sim/integrate.h"
#include "sim/stats.h"
#include "sim/system.h"

typedef enum {
  SIM_CH_POINT_POS,    /* position component of a point (m) */
  SIM_CH_NODE_POS,     /* position component of a line's interior node (m) */
  SIM_CH_LINE_TENSION, /* tension at a line end (N) */
  SIM_CH_POINT_WIND,   /* air velocity component at a free point, mean + gusts (m/s) */
  SIM_CH_EXTRA,        /* a value supplied by the run's actuator (winches, controller):
                          sim_channels.extra[index], filled by hooks->before_sample */
  SIM_CH_RIGID,        /* output of a rigid body (sim/rigid.h): comp 0..5 = psi, theta, phi,
                          alpha, beta (rad), airspeed (m/s); index = rigid body */
  SIM_CH_ELEM_TENSION, /* axial force of one tether element, as the equations of motion use
                          it (N); index = element */
  SIM_CH_LINE_BROKEN,  /* the broken element of a line that can break, 1 from end a, 0 while
                          intact (-) (sim/break.h); index = line */
  SIM_CH_BALLONET,     /* the ballonet air's displacement s along the body x axis from its
                          level position (m) (sim/ballonet.h); index = rigid body */
  SIM_CH_GAS,          /* a body's gas (sim/gas.h): comp 0 gross lift (N), 1 superheat (K),
                          2 ballonet fill (-); index = rigid body */
  SIM_CH_KIND_COUNT
} sim_channel_kind;

typedef struct sim_channel {
  char name[112];   /* e.g. "receiver.z", "tether1.tension_a", "tether1.n3.x", "aerostat.fore.x" */
  const char *unit; /* SI unit symbol */
  sim_channel_kind kind;
  int index; /* point, node or line index */
  int comp;  /* 0..2 for positions; 0 = end a, 1 = end b for tensions */
} sim_channel;

typedef struct sim_channels {
  int n;           /* number of channels */
  sim_channel *ch; /* n */
  int n_extra;     /* SIM_CH_EXTRA channels, the last n_extra of ch */
  double *extra;   /* their current values (n_extra), in the same allocation */
  double *heading; /* last sampled heading psi of each rigid body, for unwrapping (rad)
                      (n_rigid; NaN before the first sample), in the same allocation */
} sim_channels;

/* Channels of a model: every point's x y z, both end tensions of every line, the air
 * velocity (mean wind + gusts) at every free point ("<point>.wind_x/y/z"), then every
 * interior node's x y z, then per rigid body "<point>.psi/theta/phi/alpha/beta" (rad) and
 * "<point>.airspeed" (m/s), then the axial force of every element "<line>.e<k>.tension"
 * (N, k = 1 from end a), so that a picture drawn from a recorded row shows the tensions
 * the simulator computed (winch-paid-out lengths and damping included), then for every line
 * that can break (sim/break.h) "<line>.broken_element" (-, 0 while intact), then for every
 * body with a ballonet "<point>.ballonet_x" (m, sim/ballonet.h), then for every body with a
 * gas "<point>.lift" (N), "<point>.superheat" (K), "<point>.ballonet_fill" (-) (sim/gas.h). psi is
 * unwrapped from sample to sample (continuous: a body that turns 360 deg reads 2 pi more), so its
 * statistics mean something; this assumes less than pi of turn between two samples. One allocation;
 * free with sim_channels_free. */
sim_channels *sim_channels_create(const sim_model *m);
/* The same plus n_extra SIM_CH_EXTRA channels appended at the end, named names[i] with
 * units[i] (copied; units must be static strings). */
sim_channels *sim_channels_create_extra(const sim_model *m, int n_extra, const char *const *names,
                                        const char *const *units);
void sim_channels_free(sim_channels *c);
/* Evaluates all channels at the data's latest outputs (call sim_update_outputs first). */
void sim_channels_eval(const sim_model *m, const sim_data *d, const sim_channels *c, double *row);

#define SIM_DT_AUTO_MAX 0.02 /* longest automatic step (s) */
#define SIM_DT_AUTO_MAX_IMPLICIT                                                                   \
  0.01 /* longest automatic step of an implicit integrator (s): its accuracy, docs/model.md §25 */
#define SIM_DT_AUTO_RELEN    0.05 /* relative line-length change that re-chooses it (-) */
#define SIM_DT_AUTO_RECHOOSE 0.9  /* dt omega_max / bound above which it is re-chosen (-) */
#define SIM_DT_AUTO_SAFETY   0.8  /* default dt_safety (-) */

typedef struct sim_run_config {
  double duration_s;  /* simulated time to run (s), > 0 */
  double dt_s;        /* integration step (s), > 0 */
  double output_dt_s; /* channel sampling interval (s), rounded to whole steps; 0 = every step */
  double progress_every_s; /* simulated time between progress callbacks (s); 0 = 1% of duration */
  int check_every;         /* steps between full health checks, >= 1 */
  int dt_auto;             /* 1: dt_s is ignored and the step is chosen from omega_max, the highest
                             frequency of the linearised system (sim/stepguard.h), at the run's start
                             and again when a line's length moved by more than SIM_DT_AUTO_RELEN or the
                             guard finds dt omega_max above SIM_DT_AUTO_RECHOOSE of the bound:
                             dt = dt_safety x bound / omega_max, at most SIM_DT_AUTO_MAX, shortened to
                             divide output_dt_s */
  double dt_safety;        /* fraction of the stability bound the automatic step uses (-), (0, 1) */
  double period_s;         /* a period the automatic step divides (s), e.g. the winch control
                              period, so that updates fall on steps; 0 = none (then dt divides
                              output_dt_s) */
  int guard_every;         /* steps between estimates of omega_max for the bounded-instability guard
                              (sim/stepguard.h), a multiple of check_every; 0 = no guard */
  double stats_start_s;    /* the statistics count samples at t >= this (s); < 0 = default:
                              the end of the turbulence ramp-in (sim_wind_settle_s); a start
                              after the run's end falls back to the run's start */
  const sim_integrator_type *integrator;
} sim_run_config;

sim_run_config sim_default_run_config(void);

typedef struct sim_run_hooks {
  void *user;
  /* A sample row at t_s; nonzero return stops the run (SIM_CANCELLED). */
  int (*on_sample)(void *user, double t_s, const double *row, int n);
  /* Progress; fraction in 0..1; nonzero return cancels the run. */
  int (*on_progress)(void *user, double t_s, double fraction);
  /* The run's actuator (winches and controller, sim/control.h), or NULL. before_step is
   * called before every step with the data at the step's start and may change line
   * lengths; nonzero fails the run (err filled). before_sample fills the SIM_CH_EXTRA
   * values (c->extra) after sim_update_outputs at each sample. */
  void *actuator;
  int (*before_step)(void *actuator, const sim_model *m, sim_data *d, double dt, sim_error *err);
  void (*before_sample)(void *actuator, const sim_model *m, const sim_data *d, double *extra);
  /* After a step (d->t advanced) that is followed by a check or a sample, or after every step
   * of a breakable model (its break check reads the tensions), before them; may change line
   * lengths; nonzero fails the run. An actuator must not need it after every step (the next
   * before_step comes either way). NULL = none. */
  int (*after_step)(void *actuator, const sim_model *m, sim_data *d, double dt, sim_error *err);
} sim_run_hooks;

typedef struct sim_run_report {
  long steps;             /* steps taken */
  long samples;           /* rows sampled */
  long slack_samples;     /* samples at which at least one element was slack (warning) */
  int max_slack;          /* most slack elements at one sample */
  double slack_t_first_s; /* time of the first sample with a slack element (s); 0 if none */
  int slack_elem_first;   /* the first slack element at that sample (-1 if none) */
  double max_strain;      /* largest element strain seen at the samples (-) */
  double dt_stable_s;     /* the model's stable-step estimate for the integrator (s) */
  double t_end_s;         /* simulated time reached (s) */
  double omega_max_rad_s; /* the guard's last estimate of the highest frequency (rad/s); 0 =
                             no guard ran */
  double dt_s;            /* the step used (the last one when automatic) (s) */
  int dt_choices;         /* automatic step choices made (0 when dt_s was given) */
  double dt_limit_s;      /* the largest stable step from it, limit / omega_max (s); 0 = none */
  int guard_line;         /* line of that mode, -1 if none */
  long guard_checks;      /* guard estimates made */
  double stats_start_s;   /* the statistics' window start actually used (s) */
  int breaks;             /* tether breaks during this run (d->breaks holds them) */
} sim_run_report;

/* The start of the statistics' window of a run from t0 (s): cfg->stats_start_s, or by
 * default the wind's settle time (the turbulence ramp), never before t0 nor past the end. */
double sim_run_stats_start(const sim_model *m, const sim_run_config *cfg, double t0);

/* Runs from d's current state. row and stats have c->n entries (caller-owned);
 * stats are initialised here. Returns 0, SIM_CANCELLED or < 0 with err filled. */
int sim_run(const sim_model *m, sim_data *d, const sim_channels *c, const sim_run_config *cfg,
            const sim_run_hooks *hooks, double *row, sim_stats *stats, sim_run_report *rep,
            sim_error *err);

/* Writes the divergence hint for this model and integrator into buf. */
void sim_run_hint(const sim_model *m, const sim_run_config *cfg, char *buf, size_t len);

#endif
