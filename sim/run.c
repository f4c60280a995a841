#include "sim/run.h"
#include "sim/consts.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/break.h"
#include "sim/gas.h"
#include "sim/rigid.h"
#include "sim/stepguard.h"

sim_channels *sim_channels_create(const sim_model *m) {
  return sim_channels_create_extra(m, 0, NULL, NULL);
}

sim_channels *sim_channels_create_extra(const sim_model *m, int n_extra, const char *const *names,
                                        const char *const *units) {
  if (n_extra < 0) return NULL;
  int n_free_pts = 0;
  for (int p = 0; p < m->n_points; p++)
    n_free_pts += m->points[p].kind == SIM_POINT_FREE;
  int n = 3 * m->n_points + 2 * m->n_lines + 3 * n_free_pts + n_extra + 6 * m->n_rigid +
          3 * m->n_slaved + m->n_elements;
  for (int l = 0; l < m->n_lines; l++)
    n += 3 * (m->lines[l].n_elements - 1) + (m->line_breakable[l] != 0);
  for (int r = 0; r < m->n_rigid; r++)
    n += m->rigids[r].bal_on + 3 * m->rigids[r].gas_on;
  size_t nx = (size_t)(n_extra ? n_extra : 1), nr = (size_t)(m->n_rigid ? m->n_rigid : 1);
  sim_channels *c =
      calloc(1, sizeof *c + sizeof(sim_channel) * (size_t)(n ? n : 1) + sizeof(double) * (nx + nr));
  if (!c) return NULL;
  c->ch = (sim_channel *)(c + 1);
  c->extra = (double *)(c->ch + (n ? n : 1));
  c->heading = c->extra + nx;
  for (size_t i = 0; i < nr; i++)
    c->heading[i] = NAN;
  c->n = n;
  c->n_extra = n_extra;
  static const char axis[3] = {'x', 'y', 'z'};
  int k = 0;
  for (int p = 0; p < m->n_points; p++)
    for (int j = 0; j < 3; j++, k++) {
      sim_channel *ch = &c->ch[k];
      snprintf(ch->name, sizeof ch->name, "%s.%c", m->points[p].name, axis[j]);
      ch->unit = "m";
      ch->kind = SIM_CH_POINT_POS;
      ch->index = p;
      ch->comp = j;
    }
  for (int l = 0; l < m->n_lines; l++)
    for (int j = 0; j < 2; j++, k++) {
      sim_channel *ch = &c->ch[k];
      snprintf(ch->name, sizeof ch->name, "%s.tension_%c", m->lines[l].name, j ? 'b' : 'a');
      ch->unit = "N";
      ch->kind = SIM_CH_LINE_TENSION;
      ch->index = l;
      ch->comp = j;
    }
  /* what drives the system: the air at every free point (aerostat, confluence point) */
  for (int p = 0; p < m->n_points; p++) {
    if (m->points[p].kind != SIM_POINT_FREE) continue;
    for (int j = 0; j < 3; j++, k++) {
      sim_channel *ch = &c->ch[k];
      snprintf(ch->name, sizeof ch->name, "%s.wind_%c", m->points[p].name, axis[j]);
      ch->unit = "m/s";
      ch->kind = SIM_CH_POINT_WIND;
      ch->index = p;
      ch->comp = j;
    }
  }
  for (int l = 0; l < m->n_lines; l++) {
    int e0 = m->line_elem0[l];
    for (int i = 1; i < m->lines[l].n_elements; i++) {
      int node = m->elements[e0 + i].a;
      for (int j = 0; j < 3; j++, k++) {
        sim_channel *ch = &c->ch[k];
        snprintf(ch->name, sizeof ch->name, "%s.n%d.%c", m->lines[l].name, i, axis[j]);
        ch->unit = "m";
        ch->kind = SIM_CH_NODE_POS;
        ch->index = node;
        ch->comp = j;
      }
    }
  }
  /* the harness attachment points of the rigid bodies (slaved nodes) */
  for (int r = 0; r < m->n_rigid; r++) {
    const sim_rigid *rb = &m->rigids[r];
    for (int a = 0; a < rb->n_attach; a++)
      for (int j = 0; j < 3; j++, k++) {
        sim_channel *ch = &c->ch[k];
        snprintf(ch->name, sizeof ch->name, "%s.%s.%c", m->points[rb->point].name,
                 m->points[rb->point].rigid->attach[a].name, axis[j]);
        ch->unit = "m";
        ch->kind = SIM_CH_NODE_POS;
        ch->index = rb->attach_node0 + a;
        ch->comp = j;
      }
  }
  static const char *const rnames[6] = {"psi", "theta", "phi", "alpha", "beta", "airspeed"};
  for (int r = 0; r < m->n_rigid; r++)
    for (int j = 0; j < 6; j++, k++) {
      sim_channel *ch = &c->ch[k];
      snprintf(ch->name, sizeof ch->name, "%s.%s", m->points[m->rigids[r].point].name, rnames[j]);
      ch->unit = j == 5 ? "m/s" : "rad";
      ch->kind = SIM_CH_RIGID;
      ch->index = r;
      ch->comp = j;
    }
  for (int l = 0; l < m->n_lines; l++)
    for (int i = 0; i < m->lines[l].n_elements; i++, k++) {
      sim_channel *ch = &c->ch[k];
      snprintf(ch->name, sizeof ch->name, "%s.e%d.tension", m->lines[l].name, i + 1);
      ch->unit = "N";
      ch->kind = SIM_CH_ELEM_TENSION;
      ch->index = m->line_elem0[l] + i;
      ch->comp = 0;
    }
  for (int l = 0; l < m->n_lines; l++) {
    if (!m->line_breakable[l]) continue;
    sim_channel *ch = &c->ch[k++];
    snprintf(ch->name, sizeof ch->name, "%s.broken_element", m->lines[l].name);
    ch->unit = "-";
    ch->kind = SIM_CH_LINE_BROKEN;
    ch->index = l;
    ch->comp = 0;
  }
  for (int r = 0; r < m->n_rigid; r++) {
    if (!m->rigids[r].bal_on) continue;
    sim_channel *ch = &c->ch[k++];
    snprintf(ch->name, sizeof ch->name, "%s.ballonet_x", m->points[m->rigids[r].point].name);
    ch->unit = "m";
    ch->kind = SIM_CH_BALLONET;
    ch->index = r;
    ch->comp = 0;
  }
  static const char *const gnames[3] = {"lift", "superheat", "ballonet_fill"};
  static const char *const gunits[3] = {"N", "K", "-"};
  for (int r = 0; r < m->n_rigid; r++)
    for (int j = 0; m->rigids[r].gas_on && j < 3; j++) {
      sim_channel *ch = &c->ch[k++];
      snprintf(ch->name, sizeof ch->name, "%s.%s", m->points[m->rigids[r].point].name, gnames[j]);
      ch->unit = gunits[j];
      ch->kind = SIM_CH_GAS;
      ch->index = r;
      ch->comp = j;
    }
  for (int i = 0; i < n_extra; i++, k++) {
    sim_channel *ch = &c->ch[k];
    snprintf(ch->name, sizeof ch->name, "%s", names[i]);
    ch->unit = units[i];
    ch->kind = SIM_CH_EXTRA;
    ch->index = i;
  }
  return c;
}

void sim_channels_free(sim_channels *c) {
  free(c);
}

void sim_channels_eval(const sim_model *m, const sim_data *d, const sim_channels *c, double *row) {
  for (int k = 0; k < c->n; k++) {
    const sim_channel *ch = &c->ch[k];
    switch (ch->kind) {
    case SIM_CH_POINT_POS:
      row[k] = d->pos[3 * m->point_node[ch->index] + ch->comp];
      break;
    case SIM_CH_NODE_POS:
      row[k] = d->pos[3 * ch->index + ch->comp];
      break;
    case SIM_CH_LINE_TENSION:
      row[k] = sim_line_end_tension(m, d, ch->index, ch->comp);
      break;
    case SIM_CH_POINT_WIND:
      row[k] = d->air_vel[3 * m->point_node[ch->index] + ch->comp];
      break;
    case SIM_CH_EXTRA:
      row[k] = c->extra[ch->index];
      break;
    case SIM_CH_RIGID:
      row[k] = d->rigid_out[SIM_RIGID_NOUT * ch->index + ch->comp];
      if (ch->comp == 0) { /* unwrap the heading against the previous sample */
        double *last = &c->heading[ch->index];
        if (isfinite(*last) && isfinite(row[k]))
          row[k] += 2.0 * SIM_PI * nearbyint((*last - row[k]) / (2.0 * SIM_PI));
        *last = row[k];
      }
      break;
    case SIM_CH_ELEM_TENSION:
      row[k] = d->elem_tension[ch->index];
      break;
    case SIM_CH_LINE_BROKEN:
      row[k] = d->line_broken[ch->index];
      break;
    case SIM_CH_BALLONET:
      row[k] = d->y[m->rigids[ch->index].bal_y];
      break;
    case SIM_CH_GAS: {
      const sim_rigid *r = &m->rigids[ch->index];
      const double z = d->y[3 * r->node + 2];
      double rho, fill, sh;
      sim_model_air(m, z, &rho, NULL, NULL);
      double lift = sim_gas_lift(m, r, d->gas_mass[ch->index], rho,
                                 z + m->atmosphere.site_altitude_m, d->t, &fill, NULL, &sh);
      row[k] = ch->comp == 0 ? lift : ch->comp == 1 ? sh : fill;
      break;
    }
    case SIM_CH_KIND_COUNT:
      row[k] = 0.0;
      break;
    }
  }
}

sim_run_config sim_default_run_config(void) {
  sim_run_config c = {
      .duration_s = 100.0,
      .dt_s = 1e-3, /* seed 000 §II.F */
      .output_dt_s = 0.1,
      .progress_every_s = 0.0,
      .check_every = 100,
      .dt_auto = 0,
      .dt_safety = SIM_DT_AUTO_SAFETY,
      .guard_every = 200,
      .stats_start_s = -1.0,
      .integrator = &sim_integrator_rk4,
  };
  return c;
}

void sim_run_hint(const sim_model *m, const sim_run_config *cfg, char *buf, size_t len) {
  const sim_integrator_type *it = cfg->integrator;
  char elem[160] = "";
  if (m->stiffest_element >= 0) {
    int k = m->stiffest_element, l = 0;
    while (l + 1 < m->n_lines && m->line_elem0[l + 1] <= k)
      l++;
    snprintf(elem, sizeof elem, " set by line '%s' element %d (EA/l_u = %.3g N/m)",
             m->lines[l].name, k - m->line_elem0[l] + 1, m->elements[k].ea * m->elements[k].inv_lu);
  }
  if (it->implicit) {
    snprintf(buf, len,
             "dt_s = %.3g s; %s holds the tethers' elasticity implicitly (the explicit RK4 limit "
             "would be %.3g s%s), the rest of the system (air loads, the bodies' rotation, the "
             "winches) is explicit: use dt_s \"auto\" or reduce dt_s below %.3g s",
             cfg->dt_s, it->name, m->dt_stable, elem, 0.5 * cfg->dt_s);
    return;
  }
  if (it->stability_scale <= 0.0) {
    snprintf(buf, len,
             "%s has no stable step for undamped tether oscillation; use integrator \"rk4\" "
             "(stable below about %.3g s%s) or a much smaller dt_s than %.3g s",
             it->name, m->dt_stable, elem, cfg->dt_s);
    return;
  }
  double dts = m->dt_stable * it->stability_scale;
  snprintf(buf, len,
           "dt_s = %.3g s; the stable step estimate for %s is %.3g s%s: reduce dt_s below %.3g s",
           cfg->dt_s, it->name, dts, elem, 0.5 * dts);
}

static int diverged(const sim_model *m, const sim_data *d, const sim_run_config *cfg,
                    sim_error *err) {
  sim_error e;
  if (!sim_check_state(m, d, &e)) {
    /* the cheap sum check fired but no single entry is bad: report the whole state */
    sim_error_set(&e, SIM_EDIVERGED, d->t, "state", "the state became non-finite");
  }
  char hint[400];
  sim_run_hint(m, cfg, hint, sizeof hint);
  return sim_error_set(err, SIM_EDIVERGED, e.t_s, e.where, "%s. Hint: %s", e.message, hint);
}

/* One guard estimate: fails the run when dt omega_max exceeds the integrator's bound; in the
 * automatic mode asks for a new step (*rechoose) when it comes within SIM_DT_AUTO_RECHOOSE of it.
 */
static int guard_check(const sim_model *m, sim_data *d, const sim_run_config *cfg, double dt,
                       sim_omega *g, double wlimit, sim_run_report *rep, int *rechoose,
                       sim_error *err) {
  double w = sim_omega_estimate(m, d, g, 0);
  rep->guard_checks++;
  rep->omega_max_rad_s = w;
  rep->dt_limit_s = w > 0.0 ? wlimit / w : 0.0;
  rep->guard_line = g->line;
  if (cfg->dt_auto && w * dt > SIM_DT_AUTO_RECHOOSE * wlimit) *rechoose = 1;
  if (!(w * dt > wlimit)) return 0;
  char where[SIM_NAME_MAX + 16] = "system";
  if (g->line >= 0) snprintf(where, sizeof where, "line '%s'", m->lines[g->line].name);
  return sim_error_set(err, SIM_EDIVERGED, d->t, where,
                       "unstable time step (bounded, nothing overflowed yet): the fastest mode, "
                       "mostly in %s, has omega_max = %.4g rad/s (%.4g Hz), and %s with dt_s = "
                       "%.4g s has omega dt = %.3g > %.3g. Hint: the largest stable dt is %.4g "
                       "s; use dt_s \"auto\" or a dt_s below it",
                       where, w, w / (2.0 * SIM_PI), cfg->integrator->name, dt, w * dt, wlimit,
                       wlimit / w);
}

/* The automatic step (sim/run.h): dt_safety x the bound over omega_max at d's state, at most
 * SIM_DT_AUTO_MAX, shortened so that period_s (else output_dt_s) is a whole number of steps. */
static double choose_dt(const sim_model *m, sim_data *d, const sim_run_config *cfg, sim_omega *g,
                        double wlimit, int n_iter, sim_run_report *rep) {
  double w = sim_omega_estimate(m, d, g, n_iter);
  double safety = cfg->dt_safety > 0.0 && cfg->dt_safety < 1.0 ? cfg->dt_safety : 0.8;
  const double dmax = cfg->integrator->implicit ? SIM_DT_AUTO_MAX_IMPLICIT : SIM_DT_AUTO_MAX;
  double dt = w > 0.0 ? fmin(safety * wlimit / w, dmax) : dmax;
  const double per = cfg->period_s > 0.0 ? cfg->period_s : cfg->output_dt_s;
  if (per > 0.0) {
    double n = ceil(per / dt * (1.0 - 1e-12));
    if (n < 1.0) n = 1.0;
    dt = per / n;
  }
  for (int l = 0; l < m->n_lines; l++)
    g->len_ref[l] = d->line_length[l];
  rep->dt_s = dt;
  rep->dt_choices++;
  rep->omega_max_rad_s = w;
  rep->dt_limit_s = w > 0.0 ? wlimit / w : 0.0;
  rep->guard_line = g->line;
  sim_update_outputs(m, d); /* d's work arrays back at its state */
  return dt;
}

/* 1 when a line's length moved by more than SIM_DT_AUTO_RELEN since the step was chosen. */
static int lengths_moved(const sim_model *m, const sim_data *d, const sim_omega *g) {
  for (int l = 0; l < m->n_lines; l++)
    if (fabs(d->line_length[l] - g->len_ref[l]) > SIM_DT_AUTO_RELEN * g->len_ref[l]) return 1;
  return 0;
}

double sim_run_stats_start(const sim_model *m, const sim_run_config *cfg, double t0) {
  long nsteps = cfg->dt_s > 0.0 ? (long)llround(cfg->duration_s / cfg->dt_s) : 1;
  if (nsteps < 1) nsteps = 1;
  double w0 = cfg->stats_start_s >= 0.0 ? cfg->stats_start_s : sim_wind_settle_s(&m->wind);
  if (w0 > t0 + nsteps * cfg->dt_s) w0 = t0; /* nothing would be left */
  if (w0 < t0) w0 = t0;
  return w0;
}

int sim_run(const sim_model *m, sim_data *d, const sim_channels *c, const sim_run_config *cfg,
            const sim_run_hooks *hooks, double *row, sim_stats *stats, sim_run_report *rep,
            sim_error *err) {
  memset(rep, 0, sizeof *rep);
  rep->slack_elem_first = -1;
  rep->guard_line = -1;
  if (!cfg->integrator || !(cfg->duration_s > 0.0) || cfg->check_every < 1 ||
      (!cfg->dt_auto && !(cfg->dt_s > 0.0)))
    return sim_error_set(err, SIM_EINVAL, d->t, "run", "dt_s and duration_s must be > 0");
  rep->dt_stable_s = m->dt_stable * cfg->integrator->stability_scale;
  /* the bounded-instability guard and the automatic step (sim/stepguard.h); the guard runs only
     at steps where the outputs are evaluated anyway, so that it changes nothing the run
     computes */
  const double wlimit = sim_omega_dt_limit(cfg->integrator->name);
  if (cfg->dt_auto && !(wlimit > 0.0))
    return sim_error_set(err, SIM_EINVAL, d->t, "run",
                         "dt_s \"auto\" needs an integrator with a stability bound (rk4, "
                         "semi_implicit_euler or ros2), not %s",
                         cfg->integrator->name);
  sim_omega *guard = NULL;
  if ((cfg->guard_every > 0 || cfg->dt_auto) && wlimit > 0.0) {
    guard = sim_omega_create(m);
    if (!guard) return sim_error_set(err, SIM_ENOMEM, d->t, "run", "out of memory");
    guard->residual = cfg->integrator->implicit;
  }
  long guard_every = cfg->guard_every > 0 ? cfg->guard_every : 0;
  if (guard_every % cfg->check_every) /* round up to a multiple of check_every */
    guard_every += cfg->check_every - guard_every % cfg->check_every;
  int rc = 0, rechoose = 0;
  double dt = cfg->dt_auto ? choose_dt(m, d, cfg, guard, wlimit, 0, rep) : cfg->dt_s;
  if (!cfg->dt_auto) rep->dt_s = dt;
  const double t_start = d->t, t_end = t_start + cfg->duration_s;
  double t0 = t_start; /* start of the current stretch of equal steps */
  long nsteps = 0, every = 1, prog_every = 1;
#define STRETCH()                                                                                  \
  do {                                                                                             \
    nsteps = (long)llround((t_end - t0) / dt);                                                     \
    if (nsteps < 1) nsteps = 1;                                                                    \
    every = cfg->output_dt_s > 0.0 ? (long)llround(cfg->output_dt_s / dt) : 1;                     \
    if (every < 1) every = 1;                                                                      \
    double prog_dt = cfg->progress_every_s > 0.0 ? cfg->progress_every_s : 0.01 * cfg->duration_s; \
    prog_every = (long)llround(prog_dt / dt);                                                      \
    if (prog_every < 1) prog_every = 1;                                                            \
  } while (0)
  STRETCH();
  sim_gust_cache_set_step(m->gust, d->gust_cache, dt);
  const int ns = m->n_state;

  for (int k = 0; k < c->n; k++)
    sim_stats_init(&stats[k]);
  double w0 = cfg->stats_start_s >= 0.0 ? cfg->stats_start_s : sim_wind_settle_s(&m->wind);
  if (w0 > t0 + nsteps * dt) w0 = t0; /* nothing would be left */
  if (w0 < t0) w0 = t0;
  rep->stats_start_s = w0;
  const double w0_eps = w0 - 1e-9 * dt;

  for (long step = 0; step <= nsteps; step++) {
    const int sample = step % every == 0 || step == nsteps;
    const int check = sample || step % cfg->check_every == 0;
    if (step > 0) {
      if (hooks && hooks->before_step) {
        rc = hooks->before_step(hooks->actuator, m, d, dt, err);
        if (rc) goto out;
      }
      if (cfg->integrator->step(m, d, dt)) { /* ros2: the matrix lost positive definiteness */
        rc = diverged(m, d, cfg, err);
        goto out;
      }
      d->t = t0 + step * dt; /* no drift from repeated addition */
      rep->steps++;
      /* the actuator's end-of-step state where something looks at it: the checks, the samples
         and the break check (the winches' lengths at d->t; sim/run.h) */
      if (hooks && hooks->after_step && (check || m->breakable)) {
        rc = hooks->after_step(hooks->actuator, m, d, dt, err);
        if (rc) goto out;
      }
      double sum = 0.0;
      for (int i = 0; i < ns; i++)
        sum += d->y[i];
      if (!isfinite(sum)) {
        rc = diverged(m, d, cfg, err);
        goto out;
      }
      if (m->breakable) rep->breaks += sim_break_check(m, d, dt); /* sim/break.h */
      if (m->n_gas) sim_gas_vent(m, d);                           /* sim/gas.h */
    }
    if (check) {
      sim_update_outputs(m, d);
      if (sim_check_state(m, d, NULL)) {
        rc = diverged(m, d, cfg, err);
        goto out;
      }
      if (guard && guard_every && step % guard_every == 0) {
        rc = guard_check(m, d, cfg, dt, guard, wlimit, rep, &rechoose, err);
        sim_update_outputs(m, d); /* d's work arrays back at its state */
        if (rc) goto out;
      }
    }
    if (sample) {
      if (hooks && hooks->before_sample && c->n_extra)
        hooks->before_sample(hooks->actuator, m, d, c->extra);
      sim_channels_eval(m, d, c, row);
      if (step == 0)
        for (int k = 0; k < c->n; k++)
          stats[k].initial = row[k];
      if (d->t >= w0_eps)
        for (int k = 0; k < c->n; k++)
          sim_stats_add(&stats[k], d->t, row[k]);
      rep->samples++;
      int n_slack = d->n_slack;
      for (int e = 0; d->n_breaks && e < m->n_elements; e++) /* a removed element is not slack */
        n_slack -= d->elem_broken[e] && d->elem_strain[e] <= 0.0;
      if (n_slack > 0 && rep->slack_samples == 0) {
        rep->slack_t_first_s = d->t;
        for (int e = 0; e < m->n_elements && rep->slack_elem_first < 0; e++)
          if (d->elem_strain[e] <= 0.0 && !sim_element_broken(d, e)) rep->slack_elem_first = e;
      }
      if (n_slack > 0) rep->slack_samples++;
      if (n_slack > rep->max_slack) rep->max_slack = n_slack;
      for (int e = 0; e < m->n_elements; e++)
        if (d->elem_strain[e] > rep->max_strain && !sim_element_broken(d, e))
          rep->max_strain = d->elem_strain[e];
      if (hooks && hooks->on_sample && hooks->on_sample(hooks->user, d->t, row, c->n)) {
        rc = SIM_CANCELLED;
        goto out;
      }
    }
    double frac = cfg->dt_auto ? (d->t - t_start) / cfg->duration_s : (double)step / (double)nsteps;
    if (hooks && hooks->on_progress && (step % prog_every == 0 || step == nsteps) &&
        hooks->on_progress(hooks->user, d->t, frac)) {
      rc = SIM_CANCELLED;
      goto out;
    }
    /* the automatic step follows the winches: a new step at a sample, from here on */
    if (cfg->dt_auto && sample && step > 0 && step < nsteps &&
        (rechoose || lengths_moved(m, d, guard))) {
      double ndt = choose_dt(m, d, cfg, guard, wlimit, 3 * SIM_OMEGA_ITER_WARM, rep);
      rechoose = 0;
      if (ndt != dt) {
        dt = ndt;
        t0 = d->t;
        STRETCH();
        sim_gust_cache_set_step(m->gust, d->gust_cache, dt);
        step = 0; /* the loop's increment makes it 1: this sample is not taken twice */
      }
    }
  }
#undef STRETCH
out:
  sim_omega_free(guard);
  rep->t_end_s = d->t;
  return rc;
}
