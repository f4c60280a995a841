/* api/session.c - scenario -> model, data, controller, channels, initial state; stepping.
 *
 * DESIGN
 * See api/session.h. The actuator hooks forward the controller's step and fill the
 * SIM_CH_EXTRA values at each sample: first the controller's channels, then the pull of
 * every leash on its aerostat (-force of the line's end b on the body). The wall clock
 * is read only here (for the initial state's wall time), never inside sim/.
 */
#include "api/session.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double wall_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int act_step(void *a, const sim_model *m, sim_data *d, double dt, sim_error *err) {
  api_session *s = a;
  return s->ctl ? sim_control_step(m, s->ctl, d, dt, err) : 0;
}

static int act_after_step(void *a, const sim_model *m, sim_data *d, double dt, sim_error *err) {
  (void)dt;
  (void)err;
  api_session *s = a;
  return s->ctl ? sim_control_after_step(m, s->ctl, d) : 0;
}

static void act_sample(void *a, const sim_model *m, const sim_data *d, double *extra) {
  api_session *s = a;
  if (s->ctl) sim_control_channel_values(m, s->ctl, d, extra);
  for (int i = 0; i < s->n_leash; i++) {
    double f[3];
    sim_line_end_force(m, d, s->leash[i], 1, f); /* on the aerostat; its pull is -f */
    for (int j = 0; j < 3; j++)
      extra[s->n_ctl + 3 * i + j] = -f[j];
  }
}

double api_channel_out(sim_channel *c) {
  if (c->kind != SIM_CH_RIGID || c->comp > 4) return 1.0;
  size_t n = strlen(c->name);
  if (n + 4 < sizeof c->name) memcpy(c->name + n, "_deg", 5);
  c->unit = "deg";
  return 1.0 / SIM_DEG;
}

/* The sim's row in output units, then the caller's callback. */
static int out_sample(void *user, double t_s, const double *row, int n) {
  api_session *s = user;
  for (int k = 0; k < n; k++)
    s->out_row[k] = s->scale[k] * row[k];
  return s->user_sample ? s->user_sample(s->user, t_s, s->out_row, n) : 0;
}

static int out_progress(void *user, double t_s, double fraction) {
  api_session *s = user;
  return s->user_progress ? s->user_progress(s->user, t_s, fraction) : 0;
}

/* The model's channels, the controller's, the leash pulls. */
static sim_channels *make_channels(const api_session *s) {
  const sim_model *m = s->m;
  int ne = s->n_ctl + 3 * s->n_leash;
  const char **names = calloc((size_t)ne + 1, sizeof *names);
  const char **units = calloc((size_t)ne + 1, sizeof *units);
  char(*lbuf)[SIM_NAME_MAX + 16] = calloc((size_t)(3 * s->n_leash) + 1, sizeof *lbuf);
  sim_channels *ch = NULL;
  if (names && units && lbuf) {
    for (int i = 0; i < s->n_ctl; i++) {
      names[i] = sim_control_channel_name(s->ctl, i);
      units[i] = sim_control_channel_unit(s->ctl, i);
    }
    for (int i = 0; i < s->n_leash; i++)
      for (int j = 0; j < 3; j++) {
        snprintf(lbuf[3 * i + j], sizeof lbuf[0], "%s.pull_%c", m->lines[s->leash[i]].name,
                 "xyz"[j]);
        names[s->n_ctl + 3 * i + j] = lbuf[3 * i + j];
        units[s->n_ctl + 3 * i + j] = "N";
      }
    ch = sim_channels_create_extra(m, ne, names, units);
  }
  free(names);
  free(units);
  free(lbuf);
  return ch;
}

int api_session_open(const api_scenario *sc, api_session_start start, api_session **out,
                     sim_error *err) {
  *out = NULL;
  api_session *s = calloc(1, sizeof *s);
  if (!s) return sim_error_set(err, SIM_ENOMEM, 0, "session", "out of memory");
  s->sc = sc;
  double w0 = wall_now(); /* the initial state's wall time includes the inverse statics */
  int rc = sim_model_create(&sc->system, &s->m, err);
  if (rc) {
    free(s);
    return rc;
  }
  const sim_model *m = s->m;
  s->d = sim_data_create(m);
  if (!s->d) {
    rc = sim_error_set(err, SIM_ENOMEM, 0, "session", "out of memory");
    goto fail;
  }
  if (sc->has_control) {
    sim_control_def cd = sc->control;
    /* a run that ends inside the turbulence ramp counts its maxima from the start */
    if (cd.metrics_start_s < 0.0 && sim_wind_settle_s(&m->wind) >= sc->run.duration_s)
      cd.metrics_start_s = 0.0;
    rc = sim_control_create(m, &cd, &s->ctl, err);
    if (rc) goto fail;
    s->n_ctl = sim_control_channel_count(s->ctl);
  }
  for (int l = 0; l < m->n_lines && s->n_leash < API_SESSION_MAX_LEASH; l++)
    if (m->points[m->lines[l].point_b].is_aerostat) s->leash[s->n_leash++] = l;
  s->ch = make_channels(s);
  s->row = s->ch ? calloc((size_t)s->ch->n + 1, sizeof(double)) : NULL;
  s->out_row = s->ch ? calloc((size_t)s->ch->n + 1, sizeof(double)) : NULL;
  s->scale = s->ch ? calloc((size_t)s->ch->n + 1, sizeof(double)) : NULL;
  s->stats = s->ch ? calloc((size_t)s->ch->n + 1, sizeof(sim_stats)) : NULL;
  if (!s->ch || !s->row || !s->out_row || !s->scale || !s->stats) {
    rc = sim_error_set(err, SIM_ENOMEM, 0, "session", "out of memory");
    goto fail;
  }
  for (int k = 0; k < s->ch->n; k++)
    s->scale[k] = api_channel_out(&s->ch->ch[k]);
  if (start == API_SESSION_NO_INITIAL) {
    *out = s;
    return 0;
  }

  /* the initial state */
  api_session_initial *in = &s->initial;
  in->equilibrium =
      start == API_SESSION_EQUILIBRIUM || sc->initial == API_INITIAL_STATIC_EQUILIBRIUM;
  in->inverse = s->ctl && sim_control_target_lengths(s->ctl, 0) && sc->control.lengths_from_target;
  /* the winch lines at their inverse-statics lengths and, for an equilibrium, the nodes
     at the inverse-statics equilibrium of the initial target */
  if (s->ctl) sim_control_start(s->ctl, m, s->d, in->equilibrium && in->inverse);
  if (in->equilibrium) {
    sim_statics_config scfg = sim_default_statics_config();
    scfg.tol_rel = sc->relax.tol_rel;
    scfg.relax = sc->relax;
    /* from the inverse-statics equilibrium (when there is one) this is a check: 0-1 steps */
    rc = sim_statics_solve(m, s->d, &scfg, &in->report, err);
    if (rc) goto fail;
    if (s->ctl) sim_control_start(s->ctl, m, s->d, 0); /* lengths unchanged; controller reset */
  }
  in->wall_s = wall_now() - w0;
  sim_update_outputs(m, s->d);
  *out = s;
  return 0;
fail:
  api_session_close(s);
  return rc;
}

int api_session_run(api_session *s, double duration_s, void *user,
                    int (*on_sample)(void *user, double t_s, const double *row, int n),
                    int (*on_progress)(void *user, double t_s, double fraction),
                    sim_run_report *rep, sim_error *err) {
  sim_run_report own;
  if (!rep) rep = &own;
  sim_run_config cfg = s->sc->run;
  cfg.duration_s = duration_s;
  s->user = user;
  s->user_sample = on_sample;
  s->user_progress = on_progress;
  sim_run_hooks hooks = {.user = s,
                         .on_sample = out_sample,
                         .on_progress = on_progress ? out_progress : NULL,
                         .actuator = s,
                         .before_step = s->ctl ? act_step : NULL,
                         .before_sample = act_sample,
                         .after_step = s->ctl ? act_after_step : NULL};
  return sim_run(s->m, s->d, s->ch, &cfg, &hooks, s->row, s->stats, rep, err);
}

void api_session_close(api_session *s) {
  if (!s) return;
  free(s->stats);
  free(s->row);
  free(s->out_row);
  free(s->scale);
  sim_channels_free(s->ch);
  sim_control_free(s->ctl);
  sim_data_free(s->d);
  sim_model_free(s->m);
  free(s);
}
