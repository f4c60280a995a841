/* sim/control.c - winches, PID receiver control and slews; the equations are in
 * sim/control.h (seed 000 §III, eq 19-23). */
#include "sim/control.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/consts.h"

const char *const sim_move_kind_names[SIM_MOVE_KIND_COUNT] = {"closed_loop", "open_loop"};
const char *const sim_derivative_mode_names[SIM_DERIV_COUNT] = {"measurement", "error"};

#define N_PER_WINCH 4 /* channels per winch: length, speed, power, winch_error */
#define N_TARGET_CH 6 /* error, in-plane, out-of-plane, target x y z */

struct sim_control {
  sim_control_def def;
  int nw;
  int node;                                   /* the controlled point's node */
  int winch_node[SIM_CONTROL_MAX_WINCHES];    /* node of each winch (fixed) */
  int n_targets;                              /* 1 + n_moves when there is a target, else 0 */
  double (*lengths)[SIM_CONTROL_MAX_WINCHES]; /* inverse-statics lengths per target */
  double (*p_target)[3];                      /* target positions */
  double given_len[SIM_CONTROL_MAX_WINCHES];  /* the lines' given lengths */
  double *eq_y; /* equilibrium positions of the initial target (3 n_free) */
  /* run state */
  double t_next;                           /* time of the next control update (s) */
  double t_stop;                           /* end of the current period: the winches stop (s) */
  double v[SIM_CONTROL_MAX_WINCHES];       /* winch speeds over the current period (m/s) */
  double len[SIM_CONTROL_MAX_WINCHES];     /* the winches' line lengths L_j at d->t (m) */
  double len_end[SIM_CONTROL_MAX_WINCHES]; /* L_j at the end of the step under way (m) */
  double t_len;                            /* the time len is at (s) */
  double integ[SIM_CONTROL_MAX_WINCHES];   /* int e dt (m s) */
  double dl[SIM_CONTROL_MAX_WINCHES];      /* the PID's last dL_j (m) */
  double held[SIM_CONTROL_MAX_WINCHES];    /* dL_j when the PID went off, faded out (m) */
  double held_t0, held_t1;                 /* the fade's span (s) */
  double e[SIM_CONTROL_MAX_WINCHES];       /* e_j at the last update (m) */
  double tension[SIM_CONTROL_MAX_WINCHES]; /* T_j at the last update (N) */
  int sat[SIM_CONTROL_MAX_WINCHES];        /* saturated over the current period */
  int pid_was_on;
  double metrics_start; /* resolved metrics window start (s) */
  double wind_dir;      /* mean wind direction theta_w (rad) */
  sim_control_metrics metrics;
  char names[SIM_CONTROL_MAX_WINCHES * N_PER_WINCH + N_TARGET_CH][SIM_NAME_MAX + 24];
};

sim_control_def sim_default_control_def(void) {
  sim_control_def d;
  memset(&d, 0, sizeof d);
  d.point = -1;
  d.enabled = 0;
  d.kp = 5.0; /* 000 §III.B */
  d.kd_s = 3.0;
  d.ki_1_s = 1.0;
  d.control_dt_s = 0.0;
  d.lengths_from_target = 1;
  d.target.spherical = 1;
  d.target.radius_m = 500.0;
  d.inverse = sim_default_inverse_config();
  d.derivative = SIM_DERIV_MEASUREMENT;
  d.n_gain_sets = 0;
  d.metrics_start_s = -1.0;
  return d;
}

static double wrap_2pi(double a) {
  double w = fmod(a, 2.0 * SIM_PI);
  if (w < 0.0) w += 2.0 * SIM_PI;
  return w >= 2.0 * SIM_PI ? 0.0 : w;
}

int sim_control_gain_set_at(const sim_control_def *def, double theta_w_rad, double theta_az_rad) {
  double rel = wrap_2pi(theta_w_rad - theta_az_rad);
  for (int i = 0; i < def->n_gain_sets; i++) {
    const sim_gain_set *g = &def->gain_sets[i];
    double a = wrap_2pi(g->from_rad), b = wrap_2pi(g->to_rad);
    if (g->to_rad - g->from_rad >= 2.0 * SIM_PI) return i; /* the whole circle */
    int in = a <= b ? (rel >= a && rel < b) : (rel >= a || rel < b);
    if (in) return i;
  }
  return -1;
}

void sim_target_position(const sim_target_def *t, double p[3]) {
  if (!t->spherical) {
    memcpy(p, t->pos_m, sizeof(double) * 3);
    return;
  }
  double sz = sin(t->zenith_rad), cz = cos(t->zenith_rad);
  p[0] = t->center_m[0] + t->radius_m * cos(t->azimuth_rad) * sz;
  p[1] = t->center_m[1] + t->radius_m * sin(t->azimuth_rad) * sz;
  p[2] = t->center_m[2] + t->radius_m * cz;
}

/* 000 eq 23 ramp shape s(tau) on [0, 1]. */
static double ramp(double tau) {
  if (tau <= 0.0) return 0.0;
  if (tau >= 1.0) return 1.0;
  return tau - sin(2.0 * SIM_PI * tau) / (2.0 * SIM_PI);
}

/* The move active at t (the latest that has started), or -1. */
static int move_at(const sim_control_def *d, double t) {
  int k = -1;
  for (int i = 0; i < d->n_moves; i++)
    if (t >= d->moves[i].start_s) k = i;
  return k;
}

static const sim_target_def *target_def(const sim_control_def *d, int k) {
  return k == 0 ? &d->target : &d->moves[k - 1].target;
}

void sim_control_target_at(const sim_control *c, double t, double p[3]) {
  const sim_control_def *d = &c->def;
  if (!c->n_targets) {
    p[0] = p[1] = p[2] = 0.0;
    return;
  }
  int k = move_at(d, t);
  if (k < 0) {
    memcpy(p, c->p_target[0], sizeof(double) * 3);
    return;
  }
  const sim_move_def *mv = &d->moves[k];
  double s = ramp((t - mv->start_s) / mv->duration_s);
  if (mv->kind == SIM_MOVE_OPEN_LOOP || s >= 1.0) {
    /* open loop: the target jumps to B at the start (the error then measures the slew) */
    memcpy(p, c->p_target[k + 1], sizeof(double) * 3);
    return;
  }
  const sim_target_def *a = target_def(d, k), *b = &mv->target;
  if (a->spherical && b->spherical && a->center_m[0] == b->center_m[0] &&
      a->center_m[1] == b->center_m[1] && a->center_m[2] == b->center_m[2]) {
    sim_target_def m = *a;
    m.zenith_rad = a->zenith_rad + s * (b->zenith_rad - a->zenith_rad);
    m.azimuth_rad = a->azimuth_rad + s * (b->azimuth_rad - a->azimuth_rad);
    m.radius_m = a->radius_m + s * (b->radius_m - a->radius_m);
    sim_target_position(&m, p);
    return;
  }
  for (int j = 0; j < 3; j++)
    p[j] = c->p_target[k][j] + s * (c->p_target[k + 1][j] - c->p_target[k][j]);
}

static double dist(const double *a, const double *b) {
  double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return sqrt(x * x + y * y + z * z);
}

/* Nominal length of winch j at time t (m). */
static double nominal_length(const sim_control *c, const double *pw, int j, double t) {
  const sim_control_def *d = &c->def;
  if (!c->n_targets) return c->given_len[j];
  int k = move_at(d, t);
  if (k < 0) return c->lengths[0][j];
  const sim_move_def *mv = &d->moves[k];
  double s = ramp((t - mv->start_s) / mv->duration_s);
  double la = c->lengths[k][j], lb = c->lengths[k + 1][j];
  if (mv->kind == SIM_MOVE_OPEN_LOOP || s >= 1.0) return la + (lb - la) * s;
  double p[3];
  sim_control_target_at(c, t, p);
  double ca = dist(c->p_target[k], pw), cb = dist(c->p_target[k + 1], pw), ct = dist(p, pw);
  return la + (ct - ca) + s * ((lb - la) - (cb - ca));
}

static int pid_on(const sim_control *c, double t) {
  if (!c->def.enabled || !c->n_targets) return 0;
  int k = move_at(&c->def, t);
  return k < 0 || c->def.moves[k].kind == SIM_MOVE_CLOSED_LOOP;
}

void sim_control_free(sim_control *c) {
  free(c);
}

int sim_control_create(const sim_model *m, const sim_control_def *def, sim_control **out,
                       sim_error *err) {
  *out = NULL;
  const int nw = def->n_winches;
  if (nw < 0 || nw > SIM_CONTROL_MAX_WINCHES)
    return sim_error_set(err, SIM_EINVAL, 0, "control", "at most %d winches",
                         SIM_CONTROL_MAX_WINCHES);
  if (def->n_moves < 0 || def->n_moves > SIM_CONTROL_MAX_MOVES)
    return sim_error_set(err, SIM_EINVAL, 0, "control", "at most %d moves", SIM_CONTROL_MAX_MOVES);
  for (int j = 0; j < nw; j++) {
    int l = def->winches[j].line;
    if (l < 0 || l >= m->n_lines)
      return sim_error_set(err, SIM_EINVAL, 0, "control", "winch %d: no such line", j);
    if (m->points[m->lines[l].point_a].kind != SIM_POINT_FIXED)
      return sim_error_set(err, SIM_EINVAL, 0, m->lines[l].name,
                           "a winch sits at its line's first end (\"from\"), which must be a "
                           "fixed point; '%s' is free",
                           m->points[m->lines[l].point_a].name);
    for (int i = 0; i < j; i++)
      if (def->winches[i].line == l)
        return sim_error_set(err, SIM_EINVAL, 0, m->lines[l].name, "two winches on one line");
  }
  if ((int)def->derivative < 0 || def->derivative >= SIM_DERIV_COUNT)
    return sim_error_set(err, SIM_EINVAL, 0, "control", "unknown derivative mode");
  if (!isfinite(def->metrics_start_s))
    return sim_error_set(err, SIM_EINVAL, 0, "control", "metrics start must be finite (s)");
  if (def->n_gain_sets < 0 || def->n_gain_sets > SIM_CONTROL_MAX_GAIN_SETS)
    return sim_error_set(err, SIM_EINVAL, 0, "control", "at most %d gain sets",
                         SIM_CONTROL_MAX_GAIN_SETS);
  for (int i = 0; i < def->n_gain_sets; i++) {
    const sim_gain_set *g = &def->gain_sets[i];
    if (!isfinite(g->from_rad) || !isfinite(g->to_rad) || !(g->kp >= 0.0) || !(g->kd_s >= 0.0) ||
        !(g->ki_1_s >= 0.0) || !isfinite(g->kp + g->kd_s + g->ki_1_s))
      return sim_error_set(err, SIM_EINVAL, 0, "control",
                           "gain set %d: sector bounds must be finite and gains finite, >= 0", i);
  }
  const int need_target = def->enabled || def->n_moves > 0;
  if (need_target && !def->has_target)
    return sim_error_set(err, SIM_EINVAL, 0, "control",
                         "the controller and the moves need an initial target");
  if (def->has_target &&
      (def->point < 0 || def->point >= m->n_points || m->point_node[def->point] >= m->n_free))
    return sim_error_set(err, SIM_EINVAL, 0, "control",
                         "the controlled point must be a free point");
  if (def->has_target && nw < 1)
    return sim_error_set(err, SIM_EINVAL, 0, "control", "a target needs winches");
  for (int i = 0; i < def->n_moves; i++) {
    const sim_move_def *mv = &def->moves[i];
    double prev_end = i ? def->moves[i - 1].start_s + def->moves[i - 1].duration_s : 0.0;
    if (!(mv->duration_s > 0.0) || !(mv->start_s >= prev_end))
      return sim_error_set(err, SIM_EINVAL, 0, "control",
                           "move %d must start (%.6g s) at or after the previous one ends "
                           "(%.6g s) and last > 0 s",
                           i, mv->start_s, prev_end);
  }
  const int nt = def->has_target ? 1 + def->n_moves : 0;
  const size_t n3 = (size_t)(3 * m->n_free);
  size_t bytes = sizeof(sim_control) +
                 (size_t)(nt ? nt : 1) * sizeof(double[SIM_CONTROL_MAX_WINCHES]) +
                 (size_t)(nt ? nt : 1) * sizeof(double[3]) + n3 * sizeof(double);
  sim_control *c = calloc(1, bytes);
  if (!c) return sim_error_set(err, SIM_ENOMEM, 0, "control", "out of memory");
  c->def = *def;
  c->nw = nw;
  c->lengths = (double(*)[SIM_CONTROL_MAX_WINCHES])(c + 1);
  c->p_target = (double(*)[3])(c->lengths + (nt ? nt : 1));
  c->eq_y = (double *)(c->p_target + (nt ? nt : 1));
  c->n_targets = nt;
  c->wind_dir = m->wind.direction_rad;
  c->metrics_start =
      def->metrics_start_s >= 0.0 ? def->metrics_start_s : sim_wind_settle_s(&m->wind);
  c->node = def->point >= 0 && def->point < m->n_points ? m->point_node[def->point] : -1;
  for (int j = 0; j < nw; j++) {
    const sim_line_def *ld = &m->lines[def->winches[j].line];
    c->winch_node[j] = m->point_node[ld->point_a];
    c->given_len[j] = ld->length_m;
    snprintf(c->names[N_PER_WINCH * j], sizeof c->names[0], "%s.length", ld->name);
    snprintf(c->names[N_PER_WINCH * j + 1], sizeof c->names[0], "%s.speed", ld->name);
    snprintf(c->names[N_PER_WINCH * j + 2], sizeof c->names[0], "%s.power", ld->name);
    snprintf(c->names[N_PER_WINCH * j + 3], sizeof c->names[0], "%s.winch_error", ld->name);
  }
  static const char *const tn[N_TARGET_CH] = {
      "control.error",    "control.error_in_plane", "control.error_out_of_plane",
      "control.target_x", "control.target_y",       "control.target_z"};
  for (int i = 0; i < N_TARGET_CH; i++)
    snprintf(c->names[N_PER_WINCH * nw + i], sizeof c->names[0], "%s", tn[i]);

  if (nt) {
    sim_data *s = sim_data_create(m);
    if (!s) {
      free(c);
      return sim_error_set(err, SIM_ENOMEM, 0, "control", "out of memory");
    }
    sim_inverse_config ic = def->inverse;
    ic.point = def->point;
    ic.n_lines = nw;
    for (int j = 0; j < nw; j++)
      ic.lines[j] = def->winches[j].line;
    int rc = 0;
    for (int k = 0; k < nt && rc == 0; k++) {
      sim_target_position(target_def(def, k), c->p_target[k]);
      memcpy(ic.target_m, c->p_target[k], sizeof ic.target_m);
      /* each target from the given geometry, shifted: independent of the order */
      sim_data_reset(m, s);
      for (int j = 0; j < nw; j++)
        sim_data_set_line_length(m, s, ic.lines[j], c->given_len[j]);
      ic.start_from_chords = 1;
      sim_error e2;
      rc = sim_statics_inverse(m, s, &ic, c->lengths[k], NULL, &e2);
      if (rc) {
        char where[64];
        snprintf(where, sizeof where, k ? "control move %d target" : "control target", k - 1);
        sim_error_set(err, rc, 0, where, "no tether lengths put '%s' at (%.2f, %.2f, %.2f) m: %s",
                      m->points[def->point].name, c->p_target[k][0], c->p_target[k][1],
                      c->p_target[k][2], e2.message);
      }
      if (k == 0 && rc == 0) memcpy(c->eq_y, s->y, sizeof(double) * n3);
    }
    sim_data_free(s);
    if (rc) {
      free(c);
      return rc;
    }
  }
  *out = c;
  return 0;
}

const double *sim_control_target_lengths(const sim_control *c, int k) {
  return k >= 0 && k < c->n_targets ? c->lengths[k] : NULL;
}

void sim_control_start(sim_control *c, const sim_model *m, sim_data *d, int at_equilibrium) {
  for (int j = 0; j < c->nw; j++) {
    double L = c->n_targets && c->def.lengths_from_target ? c->lengths[0][j] : c->given_len[j];
    if (c->n_targets && !c->def.lengths_from_target) c->lengths[0][j] = L;
    sim_data_set_line_length(m, d, c->def.winches[j].line, L);
    c->len[j] = c->len_end[j] = d->line_length[c->def.winches[j].line];
    c->v[j] = c->integ[j] = c->e[j] = c->dl[j] = c->held[j] = 0.0;
    c->sat[j] = 0;
  }
  if (at_equilibrium && c->n_targets && c->def.lengths_from_target) {
    memcpy(d->y, c->eq_y, sizeof(double) * 3 * (size_t)m->n_free);
    memset(d->y + 3 * m->n_free, 0, sizeof(double) * 3 * (size_t)m->n_free);
  }
  c->t_next = c->t_stop = c->t_len = d->t;
  c->pid_was_on = -1;
  memset(&c->metrics, 0, sizeof c->metrics);
  c->metrics.start_s = c->metrics_start;
  c->metrics.gain_set = -1;
  sim_update_outputs(m, d);
}

static const double *node_pos(const sim_model *m, const sim_data *d, int n) {
  return n < m->n_free ? d->y + 3 * n : d->fixed_pos + 3 * (n - m->n_free);
}

/* Axial force of the line's bottom element (N) with the line at length L_m (the winch's
 * length at d->t; d may hold the step's mean length, sim_control_step). */
static double winch_tension(const sim_model *m, const sim_data *d, int line, double L_m) {
  const sim_element *el = &d->elements[m->line_elem0[line]];
  const double *pa = node_pos(m, d, el->a), *pb = node_pos(m, d, el->b);
  const double s = L_m / d->line_length[line];
  double l = dist(pa, pb), strain = (l - el->lu * s) * (el->inv_lu / s);
  return strain > 0.0 ? el->ea * strain : 0.0;
}

/* Errors of the point against p_d: |p - p_d|, in-plane and out-of-plane parts. */
static void split_error(const sim_control *c, const double *p, const double *pd, double out[3]) {
  const double *cen = c->def.target.spherical ? c->def.target.center_m : NULL;
  double n[3] = {0.0, 0.0, 1.0}, e[3];
  if (cen) {
    double r = dist(pd, cen);
    if (r > 0.0)
      for (int j = 0; j < 3; j++)
        n[j] = (pd[j] - cen[j]) / r;
  } else {
    double r = sqrt(pd[0] * pd[0] + pd[1] * pd[1] + pd[2] * pd[2]);
    if (r > 0.0)
      for (int j = 0; j < 3; j++)
        n[j] = pd[j] / r;
  }
  for (int j = 0; j < 3; j++)
    e[j] = p[j] - pd[j];
  double eo = e[0] * n[0] + e[1] * n[1] + e[2] * n[2];
  double ix = e[0] - eo * n[0], iy = e[1] - eo * n[1], iz = e[2] - eo * n[2];
  out[0] = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
  out[1] = sqrt(ix * ix + iy * iy + iz * iz);
  out[2] = eo;
}

int sim_control_step(const sim_model *m, sim_control *c, sim_data *d, double dt, sim_error *err) {
  (void)err;
  const double t = d->t;
  if (t > c->t_len) { /* the caller did not call sim_control_after_step: the step's end is now */
    for (int j = 0; j < c->nw; j++)
      c->len[j] = c->len_end[j];
    c->t_len = t;
  }
  if (t >= c->t_next - 1e-9 * dt) {
    const double tc = c->def.control_dt_s > 0.0 ? c->def.control_dt_s : dt;
    c->t_next = c->t_stop = t + tc;
    const int on = pid_on(c, t);
    if (on != c->pid_was_on) {
      /* bumpless switch-off: the last correction fades out with 1 - s over the open-loop
       * move (or 10 s); switching on starts from a zero integral */
      int k = move_at(&c->def, t);
      c->held_t0 = t;
      c->held_t1 = t + (k >= 0 ? c->def.moves[k].duration_s : 10.0);
      for (int j = 0; j < c->nw; j++) {
        c->held[j] = on ? 0.0 : c->dl[j];
        c->integ[j] = 0.0;
        c->dl[j] = 0.0;
      }
    }
    c->pid_was_on = on;
    double pd[3] = {0, 0, 0}, pdm[3], pdp[3];
    const double *p = c->node >= 0 ? d->y + 3 * c->node : NULL;
    const double *v = c->node >= 0 ? d->y + 3 * (m->n_free + c->node) : NULL;
    const int in_window = t >= c->metrics_start - 1e-9 * dt;
    double kp = c->def.kp, kd = c->def.kd_s, ki = c->def.ki_1_s;
    if (c->n_targets) {
      sim_control_target_at(c, t, pd);
      sim_control_target_at(c, t - 5e-4, pdm);
      sim_control_target_at(c, t + 5e-4, pdp);
      double es[3];
      split_error(c, p, pd, es);
      sim_control_metrics *mt = &c->metrics;
      if (in_window) {
        if (es[0] > mt->e_max_m) {
          mt->e_max_m = es[0];
          mt->t_e_max_s = t;
        }
        if (es[1] > mt->e_in_plane_max_m) mt->e_in_plane_max_m = es[1];
        if (fabs(es[2]) > mt->e_out_plane_max_m) mt->e_out_plane_max_m = fabs(es[2]);
      }
      if (c->def.n_gain_sets) {
        const double *cen = c->def.target.spherical ? c->def.target.center_m : NULL;
        double ax = pd[0] - (cen ? cen[0] : 0.0), ay = pd[1] - (cen ? cen[1] : 0.0);
        /* azimuth of the target; at the zenith (no azimuth) that of the initial target */
        double az = ax * ax + ay * ay > 1e-12 ? atan2(ay, ax) : c->def.target.azimuth_rad;
        int gs = sim_control_gain_set_at(&c->def, c->wind_dir, az);
        mt->gain_set = gs;
        if (gs >= 0) {
          kp = c->def.gain_sets[gs].kp;
          kd = c->def.gain_sets[gs].kd_s;
          ki = c->def.gain_sets[gs].ki_1_s;
          mt->gain_set_updates++;
        }
      }
    }
    for (int j = 0; j < c->nw; j++) {
      const sim_winch_def *w = &c->def.winches[j];
      const double *pw = node_pos(m, d, c->winch_node[j]);
      double L = c->len[j];
      double lnom = nominal_length(c, pw, j, t + tc);
      double cmd = lnom;
      if (c->n_targets) {
        double r = dist(p, pw);
        c->e[j] = r - dist(pd, pw); /* 000 eq 19 */
        if (on) {
          double rdot =
              r > 0.0 ? ((p[0] - pw[0]) * v[0] + (p[1] - pw[1]) * v[1] + (p[2] - pw[2]) * v[2]) / r
                      : 0.0;
          /* derivative on the measurement: the target's rate is left out (no kick) */
          double edot = c->def.derivative == SIM_DERIV_ERROR
                            ? rdot - (dist(pdp, pw) - dist(pdm, pw)) / 1e-3
                            : rdot;
          if (!c->sat[j]) c->integ[j] += c->e[j] * tc;
          c->dl[j] = -(kp * c->e[j] + kd * edot + ki * c->integ[j]);
          cmd += c->dl[j];
        } else if (c->held[j] != 0.0) {
          cmd += c->held[j] * (1.0 - ramp((t + tc - c->held_t0) / (c->held_t1 - c->held_t0)));
        }
      }
      double vel = (cmd - L) / tc, T = winch_tension(m, d, w->line, L);
      if (d->n_breaks && d->line_broken[w->line]) { /* its line broke: the winch stops */
        vel = 0.0;
        c->integ[j] = 0.0;
      }
      int sat = 0;
      if (w->max_speed_m_s > 0.0 && fabs(vel) > w->max_speed_m_s) {
        vel = copysign(w->max_speed_m_s, vel);
        sat = 1;
      }
      if (w->max_power_W > 0.0 && fabs(T * vel) > w->max_power_W) {
        vel = copysign(w->max_power_W / T, vel);
        sat = 1;
      }
      c->v[j] = vel;
      c->sat[j] = sat;
      c->tension[j] = T;
      sim_control_metrics *mt = &c->metrics;
      double pw_ = fabs(T * vel);
      if (in_window) {
        if (pw_ > mt->p_max_winch_W[j]) mt->p_max_winch_W[j] = pw_;
        if (pw_ > mt->p_max_W) {
          mt->p_max_W = pw_;
          mt->t_p_max_s = t;
        }
        if (fabs(vel) > mt->speed_max_m_s[j]) mt->speed_max_m_s[j] = fabs(vel);
      }
      mt->saturated_updates[j] += sat;
    }
    c->metrics.updates++;
  }
  /* The winch runs at v_j until the period ends (t_stop), then holds: over this step it runs
   * for a = min(dt, t_stop - t), so L_j(t + dt) = L_j + v_j a. The line keeps, over the step,
   * the mean of that ramp, L_j + v_j (a - a^2 / (2 dt)) (the midpoint of a full ramp: second
   * order in dt, where holding the start or end value is first order and shifts the winch's
   * phase by dt/2); sim_control_after_step sets L_j(t + dt) at the step's end. */
  const double a = fmax(0.0, fmin(dt, c->t_stop - t));
  for (int j = 0; j < c->nw; j++) {
    int l = c->def.winches[j].line;
    const double lmin = 1e-3 * m->lines[l].length_m; /* never <= 0 */
    double v = c->v[j];
    c->len_end[j] = fmax(c->len[j] + v * a, lmin);
    double mean = fmax(c->len[j] + v * (a - 0.5 * a * a / dt), lmin);
    if (mean != d->line_length[l]) sim_data_set_line_length(m, d, l, mean);
  }
  return 0;
}

int sim_control_after_step(const sim_model *m, sim_control *c, sim_data *d) {
  for (int j = 0; j < c->nw; j++) {
    int l = c->def.winches[j].line;
    c->len[j] = c->len_end[j];
    if (c->len[j] != d->line_length[l]) sim_data_set_line_length(m, d, l, c->len[j]);
  }
  c->t_len = d->t;
  return 0;
}

double sim_control_winch_length(const sim_control *c, int j) {
  return j >= 0 && j < c->nw ? c->len[j] : 0.0;
}

int sim_control_channel_count(const sim_control *c) {
  return N_PER_WINCH * c->nw + (c->n_targets ? N_TARGET_CH : 0);
}

const char *sim_control_channel_name(const sim_control *c, int i) {
  return i >= 0 && i < sim_control_channel_count(c) ? c->names[i] : "";
}

const char *sim_control_channel_unit(const sim_control *c, int i) {
  if (i < 0 || i >= sim_control_channel_count(c)) return "";
  if (i < N_PER_WINCH * c->nw) {
    static const char *const u[N_PER_WINCH] = {"m", "m/s", "W", "m"};
    return u[i % N_PER_WINCH];
  }
  return "m";
}

void sim_control_channel_values(const sim_model *m, const sim_control *c, const sim_data *d,
                                double *out) {
  double pd[3] = {0, 0, 0};
  if (c->n_targets) sim_control_target_at(c, d->t, pd);
  for (int j = 0; j < c->nw; j++) {
    int l = c->def.winches[j].line;
    double T = winch_tension(m, d, l, c->len[j]);
    out[N_PER_WINCH * j] = c->len[j];
    out[N_PER_WINCH * j + 1] = c->v[j];
    out[N_PER_WINCH * j + 2] = T * c->v[j];
    out[N_PER_WINCH * j + 3] = c->n_targets
                                   ? dist(d->y + 3 * c->node, node_pos(m, d, c->winch_node[j])) -
                                         dist(pd, node_pos(m, d, c->winch_node[j]))
                                   : 0.0;
  }
  if (c->n_targets) {
    double es[3];
    split_error(c, d->y + 3 * c->node, pd, es);
    double *o = out + N_PER_WINCH * c->nw;
    o[0] = es[0];
    o[1] = es[1];
    o[2] = es[2];
    o[3] = pd[0];
    o[4] = pd[1];
    o[5] = pd[2];
  }
}

const sim_control_metrics *sim_control_get_metrics(const sim_control *c) {
  return &c->metrics;
}

int sim_control_hook_step(void *control, const sim_model *m, sim_data *d, double dt,
                          sim_error *err) {
  return sim_control_step(m, control, d, dt, err);
}

int sim_control_hook_after_step(void *control, const sim_model *m, sim_data *d, double dt,
                                sim_error *err) {
  (void)dt;
  (void)err;
  return sim_control_after_step(m, control, d);
}

void sim_control_hook_sample(void *control, const sim_model *m, const sim_data *d, double *extra) {
  sim_control_channel_values(m, control, d, extra);
}
