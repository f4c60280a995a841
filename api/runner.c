/* api/runner.c - scenario -> model -> initial state -> step loop -> summary JSON.
 *
 * DESIGN
 * Everything a run allocates (model, data, channels, row, stats) is allocated here,
 * before the step loop, and freed on every exit path. The sink's callbacks are
 * forwarded through sim_run_hooks; the wall clock is read only here (for the real-time
 * factor), never inside sim/.
 */
#include "api/runner.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <stdio.h>
#include <time.h>

#include "api/extremes.h"
#include "api/provenance.h"
#include "api/safety.h"
#include "api/session.h"
#include "sim/consts.h"
#include "sim/integrate.h"
#include "sim/rigid.h"

/* The statics report into o: method (method, or the solver's when NULL), Newton and
 * relaxation iterations, residual and force scale (N), wall time (s). */
static void statics_json(cJSON *o, const char *method, const sim_statics_report *sr,
                         double wall_s) {
  cJSON_AddStringToObject(o, "method", method ? method : sim_statics_method_names[sr->method]);
  cJSON_AddNumberToObject(o, "iterations", (double)sr->newton_iterations);
  cJSON_AddNumberToObject(o, "relax_iterations", (double)sr->relax_iterations);
  cJSON_AddNumberToObject(o, "residual_N", sr->residual_N);
  cJSON_AddNumberToObject(o, "force_scale_N", sr->force_scale_N);
  cJSON_AddNumberToObject(o, "wall_s", wall_s);
}

static int find_channel(const sim_channels *ch, const char *name) {
  for (int k = 0; k < ch->n; k++)
    if (strcmp(ch->ch[k].name, name) == 0) return k;
  return -1;
}

static double wall_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* A channel's statistics in its output unit (f: output value per sim value, > 0). */
static cJSON *stats_json(const sim_stats *s, const char *unit, double f) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "unit", unit);
  cJSON_AddNumberToObject(o, "mean", f * s->mean);
  cJSON_AddNumberToObject(o, "std", f * sim_stats_std(s));
  cJSON_AddNumberToObject(o, "std_detrended", f * sim_stats_std_detrended(s));
  cJSON_AddNumberToObject(o, "rms", f * sim_stats_rms(s));
  cJSON_AddNumberToObject(o, "min", f * s->min);
  cJSON_AddNumberToObject(o, "max", f * s->max);
  if (isfinite(s->initial) && s->n > 0) { /* 002: displacements from the initial equilibrium */
    cJSON_AddNumberToObject(o, "initial", f * s->initial);
    cJSON_AddNumberToObject(o, "rms_about_initial", f * sim_stats_rms_about_initial(s));
  }
  return o;
}

/* Summary metrics: control (000 eq 22, Fig. 7), winch tensions and power, leash pull
 * (000 Table 5), motion reduction aerostat -> receiver (001 Table 3). */
static void add_metrics(cJSON *out, const api_scenario *sc, const sim_model *m,
                        const sim_channels *ch, const sim_stats *stats, const api_session *act) {
  char name[160];
  if (act->ctl) {
    const sim_control_metrics *mt = sim_control_get_metrics(act->ctl);
    cJSON *jc = cJSON_AddObjectToObject(out, "control");
    cJSON_AddBoolToObject(jc, "enabled", sc->control.enabled);
    if (sim_control_target_lengths(act->ctl, 0)) {
      cJSON_AddNumberToObject(jc, "E_max_m", mt->e_max_m);
      cJSON_AddNumberToObject(jc, "E_in_plane_max_m", mt->e_in_plane_max_m);
      cJSON_AddNumberToObject(jc, "E_out_of_plane_max_m", mt->e_out_plane_max_m);
    }
    cJSON_AddNumberToObject(jc, "P_max_W", mt->p_max_W);
    /* the window of every max (issue 16) and when E_max and P_max happened */
    cJSON_AddNumberToObject(jc, "metrics_start_s", mt->start_s);
    if (sim_control_target_lengths(act->ctl, 0))
      cJSON_AddNumberToObject(jc, "t_E_max_s", mt->t_e_max_s);
    cJSON_AddNumberToObject(jc, "t_P_max_s", mt->t_p_max_s);
    cJSON_AddStringToObject(jc, "derivative", sim_derivative_mode_names[sc->control.derivative]);
    if (sc->control.n_gain_sets > 0) {
      cJSON_AddNumberToObject(jc, "gain_set_last", mt->gain_set);
      cJSON_AddNumberToObject(jc, "gain_set_updates", (double)mt->gain_set_updates);
    }
    cJSON_AddNumberToObject(jc, "control_updates", (double)mt->updates);
    cJSON *jw = cJSON_AddObjectToObject(jc, "winches");
    for (int j = 0; j < sc->control.n_winches; j++) {
      int l = sc->control.winches[j].line;
      cJSON *w = cJSON_AddObjectToObject(jw, m->lines[l].name);
      const double *L0 = sim_control_target_lengths(act->ctl, 0);
      if (L0) cJSON_AddNumberToObject(w, "length_target_m", L0[j]);
      cJSON_AddNumberToObject(w, "length_end_m", sim_control_winch_length(act->ctl, j));
      snprintf(name, sizeof name, "%s.tension_a", m->lines[l].name);
      int k = find_channel(ch, name);
      if (k >= 0) {
        cJSON_AddNumberToObject(w, "tension_mean_N", stats[k].mean);
        cJSON_AddNumberToObject(w, "tension_rms_N", sim_stats_rms(&stats[k]));
        cJSON_AddNumberToObject(w, "tension_std_N", sim_stats_std(&stats[k]));
        cJSON_AddNumberToObject(w, "tension_max_N", stats[k].max);
      }
      cJSON_AddNumberToObject(w, "power_max_W", mt->p_max_winch_W[j]);
      cJSON_AddNumberToObject(w, "speed_max_m_s", mt->speed_max_m_s[j]);
      cJSON_AddNumberToObject(w, "saturated_updates", (double)mt->saturated_updates[j]);
    }
  }
  if (act->n_leash) {
    cJSON *jl = cJSON_AddObjectToObject(out, "leash");
    for (int i = 0; i < act->n_leash; i++) {
      cJSON *o = cJSON_AddObjectToObject(jl, m->lines[act->leash[i]].name);
      for (int j = 0; j < 3; j++) {
        snprintf(name, sizeof name, "%s.pull_%c", m->lines[act->leash[i]].name, "xyz"[j]);
        int k = find_channel(ch, name);
        if (k < 0) continue;
        char key[32];
        snprintf(key, sizeof key, "%c_mean_N", "xyz"[j]);
        cJSON_AddNumberToObject(o, key, stats[k].mean);
        snprintf(key, sizeof key, "%c_rms_N", "xyz"[j]);
        cJSON_AddNumberToObject(o, key, sim_stats_rms(&stats[k]));
        snprintf(key, sizeof key, "%c_std_N", "xyz"[j]);
        cJSON_AddNumberToObject(o, key, sim_stats_std(&stats[k]));
      }
    }
  }
  /* motion reduction: the aerostat and the point below it on its line (001 Table 3) */
  for (int i = 0; i < act->n_leash; i++) {
    const sim_line_def *ld = &m->lines[act->leash[i]];
    const char *an = m->points[ld->point_b].name, *pn = m->points[ld->point_a].name;
    cJSON *jr = cJSON_GetObjectItem(out, "motion_reduction");
    if (!jr) jr = cJSON_AddObjectToObject(out, "motion_reduction");
    cJSON *o = cJSON_AddObjectToObject(jr, pn);
    cJSON_AddStringToObject(o, "from", an);
    for (int j = 0; j < 3; j++) {
      snprintf(name, sizeof name, "%s.%c", an, "xyz"[j]);
      int ka = find_channel(ch, name);
      snprintf(name, sizeof name, "%s.%c", pn, "xyz"[j]);
      int kp = find_channel(ch, name);
      if (ka < 0 || kp < 0) continue;
      double sa = sim_stats_std_detrended(&stats[ka]), sp = sim_stats_std_detrended(&stats[kp]);
      char key[40];
      snprintf(key, sizeof key, "%c_std_detrended_aerostat_m", "xyz"[j]);
      cJSON_AddNumberToObject(o, key, sa);
      snprintf(key, sizeof key, "%c_std_detrended_m", "xyz"[j]);
      cJSON_AddNumberToObject(o, key, sp);
      snprintf(key, sizeof key, "%c_percent", "xyz"[j]);
      cJSON_AddNumberToObject(o, key, sa > 0.0 ? 100.0 * (1.0 - sp / sa) : 0.0);
    }
  }
}

/* The samples go to the extremes recorder, then to the caller's sink. */
typedef struct run_tap {
  const api_run_sink *sink;
  api_extremes *ex;
  api_safety *safety; /* the safety limits (api/safety.h) */
  int oom;
  int unsafe; /* the factor of safety fell below safety.fos_fail */
} run_tap;

static int tap_sample(void *user, double t_s, const double *row, int n) {
  run_tap *tp = user;
  if (api_extremes_add(tp->ex, t_s, row, n)) {
    tp->oom = 1;
    return 1;
  }
  if (api_safety_add(tp->safety, t_s, row)) {
    tp->unsafe = 1;
    return 1;
  }
  return tp->sink && tp->sink->on_sample ? tp->sink->on_sample(tp->sink->user, t_s, row, n) : 0;
}

static int tap_progress(void *user, double t_s, double fraction) {
  run_tap *tp = user;
  return tp->sink && tp->sink->on_progress ? tp->sink->on_progress(tp->sink->user, t_s, fraction)
                                           : 0;
}

/* A structured warning: {code, message, line|point (when one is named), t_first_s, count}
 * (count and t_first_s when known, else left out). */
static cJSON *warning(const char *code, const char *message, const char *key, const char *name,
                      double t_first_s, long count) {
  cJSON *w = cJSON_CreateObject();
  cJSON_AddStringToObject(w, "code", code);
  cJSON_AddStringToObject(w, "message", message);
  if (key && name) cJSON_AddStringToObject(w, key, name);
  if (t_first_s >= 0) cJSON_AddNumberToObject(w, "t_first_s", t_first_s);
  if (count >= 0) cJSON_AddNumberToObject(w, "count", (double)count);
  return w;
}

/* The line holding element e (NULL if none) */
static const char *line_of_element(const sim_model *m, int e) {
  if (e < 0) return NULL;
  for (int l = m->n_lines - 1; l >= 0; l--)
    if (e >= m->line_elem0[l]) return m->lines[l].name;
  return NULL;
}

int api_run(const api_scenario *sc, const api_run_sink *sink, cJSON **summary, sim_error *err) {
  *summary = NULL;
  api_session *ss = NULL;
  int rc = api_session_open(sc, API_SESSION_AS_SCENARIO, &ss, err);
  if (rc) return rc;
  const sim_model *m = ss->m;
  sim_data *d = ss->d;
  const sim_channels *ch = ss->ch;
  const sim_stats *stats = ss->stats;
  cJSON *out = cJSON_CreateObject();
  cJSON_AddStringToObject(out, "scenario", sc->name);
  cJSON *jv = cJSON_AddObjectToObject(out, "provenance"); /* api/provenance.h */
  cJSON_AddStringToObject(jv, "version", api_version());
  cJSON_AddStringToObject(jv, "scenario_hash", sc->hash);
  cJSON_AddNumberToObject(jv, "seed", (double)sc->seed);
  cJSON *jm = cJSON_AddObjectToObject(out, "model");
  cJSON_AddNumberToObject(jm, "nodes", m->n_nodes);
  cJSON_AddNumberToObject(jm, "free_nodes", m->n_free);
  cJSON_AddNumberToObject(jm, "elements", m->n_elements);
  cJSON_AddNumberToObject(jm, "state_size", m->n_state);
  cJSON_AddNumberToObject(jm, "dt_stable_rk4_s", m->dt_stable);
  cJSON *warnings = cJSON_CreateArray();

  cJSON *ji = cJSON_AddObjectToObject(out, "initial");
  cJSON_AddStringToObject(ji, "mode", api_initial_names[sc->initial]);
  const api_session_initial *in = &ss->initial;
  if (in->equilibrium) {
    statics_json(ji, in->inverse ? "inverse statics, then Newton" : NULL, &in->report, in->wall_s);
  }

  if (sink && sink->on_header && sink->on_header(sink->user, ch)) {
    cJSON_Delete(warnings);
    rc = SIM_CANCELLED;
    goto done;
  }
  sim_run_report rep;
  run_tap tap = {.sink = sink,
                 .ex = api_extremes_new(ch, sim_run_stats_start(m, &sc->run, d->t)),
                 .safety = api_safety_new(m, ch, &sc->safety)};
  for (int i = 0; tap.safety && i < m->n_rigid; i++) /* sim/ballonet.h, sim/gas.h */
    if ((m->rigids[i].bal_on || m->rigids[i].gas_on) && m->points[m->rigids[i].point].is_aerostat)
      api_safety_set_pressure_height(tap.safety, m->rigids[i].point,
                                     m->rigids[i].gas_on ? m->rigids[i].gas_pressure_height
                                                         : m->rigids[i].bal_pressure_height);
  if (!tap.ex || !tap.safety) {
    api_extremes_free(tap.ex);
    api_safety_free(tap.safety);
    cJSON_Delete(warnings);
    rc = sim_error_set(err, SIM_ENOMEM, 0.0, "", "out of memory for the run's statistics");
    goto done;
  }
  double w0 = wall_now();
  rc = api_session_run(ss, sc->run.duration_s, &tap, tap_sample, tap_progress, &rep, err);
  double wall = wall_now() - w0;
  if (rc && tap.oom)
    rc = sim_error_set(err, SIM_ENOMEM, rep.t_end_s, "", "out of memory for the run's statistics");
  if (rc && tap.unsafe) {
    double tf;
    char where[96], msg[400];
    api_safety_failure(tap.safety, &tf, where, sizeof where, msg, sizeof msg);
    rc = sim_error_set(err, SIM_EINVAL, tf, where, "%s", msg);
  }
  if (rc) {
    api_extremes_free(tap.ex);
    api_safety_free(tap.safety);
    cJSON_Delete(warnings);
    goto done;
  }

  cJSON *jr = cJSON_AddObjectToObject(out, "run");
  cJSON_AddStringToObject(jr, "integrator", sc->run.integrator->name);
  cJSON_AddNumberToObject(jr, "dt_s", rep.dt_s);
  cJSON_AddBoolToObject(jr, "dt_auto", sc->run.dt_auto);
  if (rep.dt_limit_s > 0.0) { /* sim/stepguard.h: the highest frequency and the stable step */
    cJSON_AddNumberToObject(jr, "omega_max_rad_s", rep.omega_max_rad_s);
    cJSON_AddNumberToObject(jr, "dt_limit_s", rep.dt_limit_s);
    if (rep.guard_line >= 0)
      cJSON_AddStringToObject(jr, "fastest_line", m->lines[rep.guard_line].name);
    cJSON_AddNumberToObject(jr, "dt_choices", rep.dt_choices);
  }
  cJSON_AddNumberToObject(jr, "duration_s", sc->run.duration_s);
  cJSON_AddNumberToObject(jr, "t_end_s", rep.t_end_s);
  cJSON_AddNumberToObject(jr, "steps", (double)rep.steps);
  cJSON_AddNumberToObject(jr, "samples", (double)rep.samples);
  cJSON_AddNumberToObject(jr, "wall_s", wall);
  cJSON_AddNumberToObject(jr, "real_time_factor", wall > 0 ? sc->run.duration_s / wall : 0.0);
  cJSON_AddNumberToObject(jr, "ns_per_node_step",
                          rep.steps > 0 ? 1e9 * wall / ((double)rep.steps * m->n_nodes) : 0.0);
  cJSON_AddNumberToObject(jr, "max_strain", rep.max_strain);
  cJSON_AddNumberToObject(jr, "stats_start_s", rep.stats_start_s); /* the statistics' window */
  if (rep.slack_samples > 0) {
    char w[200];
    snprintf(w, sizeof w, "slack elements at %ld of %ld samples (at most %d at once)",
             rep.slack_samples, rep.samples, rep.max_slack);
    cJSON_AddItemToArray(warnings,
                         warning("slack", w, "line", line_of_element(m, rep.slack_elem_first),
                                 rep.slack_t_first_s, rep.slack_samples));
  }
  if (sc->run.integrator->stability_scale > 0.0 && !(rep.dt_limit_s > 0.0) &&
      rep.dt_s > m->dt_stable * sc->run.integrator->stability_scale) {
    char w[400];
    sim_run_hint(m, &sc->run, w, sizeof w);
    cJSON_AddItemToArray(warnings, warning("dt-above-estimate", w, NULL, NULL, -1, -1));
  }
  if (m->breakable) { /* sim/break.h: the breaks as run events, each a warning too */
    cJSON *jev = cJSON_AddArrayToObject(out, "events");
    for (int i = 0; i < d->n_breaks; i++) {
      const sim_break_record *b = &d->breaks[i];
      cJSON *e = cJSON_CreateObject();
      cJSON_AddStringToObject(e, "type", "break");
      cJSON_AddNumberToObject(e, "t_s", b->t_s);
      cJSON_AddStringToObject(e, "line", m->lines[b->line].name);
      cJSON_AddNumberToObject(e, "element", b->element + 1);
      cJSON_AddNumberToObject(e, "tension_N", b->tension_N);
      cJSON_AddStringToObject(e, "cause", b->scheduled ? "scheduled" : "load");
      if (!b->scheduled)
        cJSON_AddNumberToObject(e, "breaking_load_N", m->elem_break[m->line_elem0[b->line]]);
      cJSON_AddItemToArray(jev, e);
      char w[240];
      snprintf(w, sizeof w, "line '%s' broke at element %d (t = %.6g s, tension %.6g N, %s)",
               m->lines[b->line].name, b->element + 1, b->t_s, b->tension_N,
               b->scheduled ? "scheduled" : "tension above the breaking load");
      cJSON_AddItemToArray(warnings,
                           warning("tether-break", w, "line", m->lines[b->line].name, b->t_s, 1));
    }
  }
  api_safety_json(tap.safety, d, ss->ctl, sc->has_control ? &sc->control : NULL, out, warnings);
  api_safety_free(tap.safety);
  cJSON_AddItemToObject(out, "warnings", warnings);
  cJSON *jc = cJSON_AddObjectToObject(out, "channels");
  for (int k = 0; k < ch->n; k++)
    cJSON_AddItemToObject(jc, ch->ch[k].name, stats_json(&stats[k], ch->ch[k].unit, ss->scale[k]));
  int exrc = api_extremes_json(tap.ex, jc, out);
  api_extremes_free(tap.ex);
  if (exrc) {
    rc = sim_error_set(err, SIM_ENOMEM, rep.t_end_s, "", "out of memory for the run's statistics");
    goto done;
  }
  add_metrics(out, sc, m, ch, stats, ss);
  *summary = out;
  out = NULL;
  rc = 0;

done:
  cJSON_Delete(out);
  api_session_close(ss);
  return rc;
}

int api_statics_network_session(const api_scenario *sc, cJSON **result, api_session **out,
                                sim_error *err) {
  *result = NULL;
  *out = NULL;
  api_session *ss = NULL;
  int rc = api_session_open(sc, API_SESSION_EQUILIBRIUM, &ss, err);
  if (rc) return rc;
  const sim_model *m = ss->m;
  sim_data *d = ss->d;
  const sim_control *ctl = ss->ctl;
  const int inverse = ss->initial.inverse;
  const sim_statics_report *sr = &ss->initial.report;
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "scenario", sc->name);
  statics_json(o, inverse ? "inverse statics (winch line lengths), then Newton" : NULL, sr,
               ss->initial.wall_s);
  cJSON_AddStringToObject(o, "wind_direction_convention",
                          "the wind blows toward direction_deg, counter-clockwise from +X");
  if (inverse) {
    double pd[3];
    sim_control_target_at(ctl, 0.0, pd);
    const double *p = sim_point_pos(m, d, sc->control.point);
    cJSON *t = cJSON_AddObjectToObject(o, "target");
    cJSON_AddStringToObject(t, "point", m->points[sc->control.point].name);
    cJSON_AddItemToObject(t, "position_m", cJSON_CreateDoubleArray(pd, 3));
    double e = sqrt((p[0] - pd[0]) * (p[0] - pd[0]) + (p[1] - pd[1]) * (p[1] - pd[1]) +
                    (p[2] - pd[2]) * (p[2] - pd[2]));
    cJSON_AddNumberToObject(t, "error_m", e);
    const sim_control_def *cd = &sc->control;
    for (int k = 0; k < cd->n_moves; k++) {
      cJSON *mv = cJSON_GetObjectItem(t, "moves");
      if (!mv) mv = cJSON_AddArrayToObject(t, "moves");
      cJSON *e1 = cJSON_CreateObject();
      const double *L = sim_control_target_lengths(ctl, k + 1);
      cJSON *jl = cJSON_AddObjectToObject(e1, "lengths_m");
      for (int j = 0; j < cd->n_winches; j++)
        cJSON_AddNumberToObject(jl, m->lines[cd->winches[j].line].name, L[j]);
      cJSON_AddItemToArray(mv, e1);
    }
  }
  d->steady_air = 1; /* the equilibrium is of the mean wind */
  sim_update_outputs(m, d);
  d->steady_air = 0;
  cJSON *jp = cJSON_AddObjectToObject(o, "points");
  for (int i = 0; i < m->n_points; i++) {
    cJSON *p = cJSON_AddObjectToObject(jp, m->points[i].name);
    cJSON_AddItemToObject(p, "position_m", cJSON_CreateDoubleArray(sim_point_pos(m, d, i), 3));
  }
  for (int i = 0; i < m->n_rigid; i++) { /* the attitude of each streamlined body */
    const double *ro = d->rigid_out + SIM_RIGID_NOUT * i;
    cJSON *p = cJSON_GetObjectItem(jp, m->points[m->rigids[i].point].name);
    double deg = 180.0 / SIM_PI;
    double att[3] = {ro[0] * deg, ro[1] * deg, ro[2] * deg};
    cJSON_AddItemToObject(p, "attitude_deg", cJSON_CreateDoubleArray(att, 3));
    cJSON_AddStringToObject(p, "attitude_order",
                            "psi (heading), theta (pitch, nose up), phi (roll)");
    cJSON_AddNumberToObject(p, "alpha_deg", ro[3] * deg);
    cJSON_AddNumberToObject(p, "beta_deg", ro[4] * deg);
    cJSON_AddNumberToObject(p, "airspeed_m_s", ro[5]);
  }
  cJSON *jl = cJSON_AddObjectToObject(o, "lines");
  for (int l = 0; l < m->n_lines; l++) {
    cJSON *x = cJSON_AddObjectToObject(jl, m->lines[l].name);
    cJSON_AddNumberToObject(x, "length_m", d->line_length[l]);
    cJSON_AddNumberToObject(x, "tension_a_N", sim_line_end_tension(m, d, l, 0));
    cJSON_AddNumberToObject(x, "tension_b_N", sim_line_end_tension(m, d, l, 1));
    double smax = 0.0;
    int slack = 0;
    for (int k = m->line_elem0[l]; k < m->line_elem0[l] + m->lines[l].n_elements; k++) {
      smax = fmax(smax, d->elem_strain[k]);
      slack += d->elem_strain[k] <= 0.0;
    }
    cJSON_AddNumberToObject(x, "max_strain", smax);
    cJSON_AddNumberToObject(x, "slack_elements", slack);
  }
  *result = o;
  *out = ss;
  return 0;
}

int api_statics_network(const api_scenario *sc, cJSON **result, sim_error *err) {
  api_session *ss = NULL;
  int rc = api_statics_network_session(sc, result, &ss, err);
  api_session_close(ss);
  return rc;
}
