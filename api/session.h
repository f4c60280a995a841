/* api/session.h - the one way to reach "the state at t" of a scenario.
 *
 * DESIGN
 * A session is a scenario's run, opened once and stepped: the compiled model, its data,
 * the winch controller (when the scenario has winches), the recorded channels (the
 * model's, then the controller's, then the leash pull of every line ending at an
 * aerostat), the actuator hooks that drive the controller during the step loop, and the
 * initial state: for a control target with lengths_from_target, the inverse statics that
 * set the winch lines' lengths, then the equilibrium in the mean wind by Newton with the
 * relaxation as the fallback (sim_statics_solve); otherwise the scenario's positions.
 * api_run (the CLI's `run` and the server's jobs), the network statics and the stability
 * analysis, and the renderer's live path (`aerotether render SCENARIO.json`) all open a
 * session: nothing else in the tree creates a controller or computes an initial state,
 * so what is drawn, analysed and run cannot drift apart.
 * Everything is allocated in api_session_open; api_session_run allocates nothing.
 */
#ifndef API_SESSION_H
#define API_SESSION_H

#include "api/scenario.h"
#include "sim/control.h"
#include "sim/error.h"
#include "sim/run.h"
#include "sim/statics.h"
#include "sim/system.h"

#define API_SESSION_MAX_LEASH 8 /* lines ending at an aerostat whose pull is recorded */

/* How the initial state is reached. */
typedef enum {
  API_SESSION_AS_SCENARIO, /* the scenario's simulation.initial (static equilibrium or as given) */
  API_SESSION_EQUILIBRIUM, /* always the static equilibrium (statics, stability) */
  API_SESSION_NO_INITIAL   /* the model and its channels only (not runnable: the channel list) */
} api_session_start;

typedef struct api_session_initial {
  int equilibrium;           /* 1 when the initial state is a computed static equilibrium */
  int inverse;               /* 1 when inverse statics set the winch lines' lengths first */
  sim_statics_report report; /* of sim_statics_solve when equilibrium */
  double wall_s; /* wall time of api_session_open: model, inverse statics, statics (s) */
} api_session_initial;

typedef struct api_session {
  const api_scenario *sc; /* borrowed: must outlive the session */
  sim_model *m;
  sim_data *d;
  sim_control *ctl;                 /* NULL when the scenario has no winches */
  int n_ctl;                        /* the controller's channels (SIM_CH_EXTRA, first) */
  int n_leash;                      /* leash pull channels (3 per line, after the controller's) */
  int leash[API_SESSION_MAX_LEASH]; /* lines whose end b is an aerostat */
  sim_channels *ch;                 /* every recorded channel, named and united as output */
  double *row;                      /* ch->n: the latest sampled row (sim units) */
  double *scale;                    /* ch->n: output value = scale * sim value (api_channel_out) */
  double *out_row;                  /* ch->n: the latest row in output units */
  void *user;                       /* the running api_session_run's callbacks */
  int (*user_sample)(void *user, double t_s, const double *row, int n);
  int (*user_progress)(void *user, double t_s, double fraction);
  sim_stats *stats; /* ch->n: statistics of the latest api_session_run */
  api_session_initial initial;
} api_session;

/* Opens the scenario's run at its initial state (t = 0). On success 0 and *out (close it
 * with api_session_close); else < 0 with err filled and *out NULL. A failing initial
 * state (statics that do not converge) fails the open. */
int api_session_open(const api_scenario *sc, api_session_start start, api_session **out,
                     sim_error *err);

/* Output units of the channels (the trajectory, the summary, the renders' recorded path):
 * angles are in degrees, every other channel in SI. The rigid bodies' angle channels
 * (sim: "<point>.psi|theta|phi|alpha|beta" in rad) are output as
 * "<point>.psi_deg|theta_deg|phi_deg|alpha_deg|beta_deg" in deg, so that a file says its
 * unit and an older file (rad, without the suffix) is still read right. Renames c to its
 * output name and unit; returns the factor from the sim value to the output value. */
double api_channel_out(sim_channel *c);
/* Steps the session from its current time for duration_s (s) of simulated time with the
 * scenario's integrator, step and sampling (sim_run): user's on_sample gets every row
 * of s->ch (time first) in output units (api_channel_out), on_progress the progress.
 * s->stats stay in sim units (multiply by s->scale). Returns 0, SIM_CANCELLED when a
 * callback stopped it, or < 0 with err filled. rep may be NULL. */
int api_session_run(api_session *s, double duration_s, void *user,
                    int (*on_sample)(void *user, double t_s, const double *row, int n),
                    int (*on_progress)(void *user, double t_s, double fraction),
                    sim_run_report *rep, sim_error *err);

void api_session_close(api_session *s);

#endif
