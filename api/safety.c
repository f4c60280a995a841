/* api/safety.c - the safety limits of a run (api/safety.h). */
#include "api/safety.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/break.h"
#include "sim/quat.h"
#include "sim/rigid.h"

api_safety_limits api_safety_default_limits(void) {
  api_safety_limits l = {.fos_warn = 2.0,
                         .fos_fail = 0.0,
                         .clearance_m = 0.0,
                         .saturation_fraction = 0.05,
                         .pressure_height_margin_m = 0.0};
  return l;
}

/* the lowest of a set of places at the samples: value, time, where, first crossing */
typedef struct low {
  double min, t;
  int where;      /* node (tethers) or point (bodies) of the minimum, -1 none */
  double t_first; /* first sample below the threshold (s), < 0 none */
  long count;     /* samples below it */
} low;

typedef struct line_track {
  double load;       /* breaking load (N), 0 = none */
  double max, t_max; /* largest tension and when */
  double t_first;    /* first sample with FoS below fos_warn, < 0 none */
  long count;        /* such samples */
} line_track;

struct api_safety {
  const sim_model *m;
  api_safety_limits lim;
  int ncol;
  int *col_line;     /* ncol: line whose tension the column is, -1 other */
  int *node_col;     /* n_nodes: z column of an interior (tether) node, -1 */
  int *body_col;     /* n_points: z column of a free point, -1 */
  int *rigid_of;     /* n_points: its rigid body, -1 */
  int (*att_col)[3]; /* n_rigid: psi theta phi columns */
  line_track *lines; /* n_lines */
  double *tmax;      /* n_lines: scratch of api_safety_add */
  low tether, body;
  int ph_point;       /* pressure height: point, -1 none */
  double ph_m, z_max; /* pressure height (m ASL), the point's highest z (m) */
  int failed;
  double fail_t, fail_fos;
  int fail_line;
};

void api_safety_free(api_safety *s) {
  if (!s) return;
  free(s->col_line);
  free(s->node_col);
  free(s->body_col);
  free(s->rigid_of);
  free(s->att_col);
  free(s->lines);
  free(s->tmax);
  free(s);
}

static size_t n1(int n) {
  return (size_t)(n > 0 ? n : 1);
}

api_safety *api_safety_new(const sim_model *m, const sim_channels *ch,
                           const api_safety_limits *lim) {
  api_safety *s = calloc(1, sizeof *s);
  if (!s) return NULL;
  s->m = m;
  s->lim = *lim;
  s->ncol = ch->n;
  s->col_line = malloc(sizeof(int) * n1(ch->n));
  s->node_col = malloc(sizeof(int) * n1(m->n_nodes));
  s->body_col = malloc(sizeof(int) * n1(m->n_points));
  s->rigid_of = malloc(sizeof(int) * n1(m->n_points));
  s->att_col = calloc(n1(m->n_rigid), sizeof *s->att_col);
  s->lines = calloc(n1(m->n_lines), sizeof *s->lines);
  s->tmax = calloc(n1(m->n_lines), sizeof *s->tmax);
  if (!s->col_line || !s->node_col || !s->body_col || !s->rigid_of || !s->att_col || !s->lines ||
      !s->tmax) {
    api_safety_free(s);
    return NULL;
  }
  for (int n = 0; n < m->n_nodes; n++)
    s->node_col[n] = -1;
  for (int p = 0; p < m->n_points; p++)
    s->body_col[p] = s->rigid_of[p] = -1;
  for (int r = 0; r < m->n_rigid; r++)
    s->rigid_of[m->rigids[r].point] = r;
  for (int k = 0; k < ch->n; k++) {
    const sim_channel *c = &ch->ch[k];
    s->col_line[k] = -1;
    if (c->kind == SIM_CH_LINE_TENSION) s->col_line[k] = c->index;
    if (c->kind == SIM_CH_ELEM_TENSION) {
      int l = 0;
      while (l + 1 < m->n_lines && m->line_elem0[l + 1] <= c->index)
        l++;
      s->col_line[k] = l;
    }
    if (c->kind == SIM_CH_NODE_POS && c->comp == 2 && c->index < m->n_free &&
        m->node_line[c->index] >= 0)
      s->node_col[c->index] = k;
    if (c->kind == SIM_CH_POINT_POS && c->comp == 2 && m->points[c->index].kind == SIM_POINT_FREE)
      s->body_col[c->index] = k;
    if (c->kind == SIM_CH_RIGID && c->comp < 3) s->att_col[c->index][c->comp] = k;
  }
  for (int l = 0; l < m->n_lines; l++) {
    s->lines[l].load = m->elem_break ? m->elem_break[m->line_elem0[l]] : 0.0;
    s->lines[l].max = -1.0;
    s->lines[l].t_first = -1.0;
  }
  s->tether = (low){INFINITY, 0.0, -1, -1.0, 0};
  s->body = (low){INFINITY, 0.0, -1, -1.0, 0};
  s->ph_point = -1;
  s->z_max = -INFINITY;
  return s;
}

void api_safety_set_pressure_height(api_safety *s, int point, double pressure_height_m) {
  s->ph_point = point;
  s->ph_m = pressure_height_m;
}

static void low_add(low *w, double z, double t, int where, double threshold) {
  if (z < w->min) {
    w->min = z;
    w->t = t;
    w->where = where;
  }
  if (z < threshold) {
    if (w->t_first < 0.0) w->t_first = t;
    w->count++;
  }
}

/* Height of a body's lowest point (m) from its row: a sphere's bottom, a hull's lowest point. */
static double body_bottom(const api_safety *s, int p, const double *row) {
  const sim_model *m = s->m;
  const double z = row[s->body_col[p]];
  const int r = s->rigid_of[p];
  if (r < 0) return z - 0.5 * m->points[p].diameter_m;
  const sim_rigid *rb = &m->rigids[r];
  const int *ac = s->att_col[r];
  double q[4], rot[9];
  sim_quat_from_euler(row[ac[0]], row[ac[1]], row[ac[2]], q);
  sim_quat_to_matrix(q, rot);
  double zb = z + rot[6] * rb->r_b[0] + rot[7] * rb->r_b[1] + rot[8] * rb->r_b[2];
  double th = row[ac[1]];
  return zb - (0.5 * rb->hull.length_m * fabs(sin(th)) + rb->hull.max_radius_m * fabs(cos(th)));
}

int api_safety_add(api_safety *s, double t, const double *row) {
  const sim_model *m = s->m;
  double *tm = s->tmax;
  for (int l = 0; l < m->n_lines; l++)
    tm[l] = 0.0;
  for (int k = 0; k < s->ncol; k++) {
    int l = s->col_line[k];
    if (l >= 0 && row[k] > tm[l]) tm[l] = row[k];
  }
  for (int l = 0; l < m->n_lines; l++) {
    line_track *lt = &s->lines[l];
    if (tm[l] > lt->max) {
      lt->max = tm[l];
      lt->t_max = t;
    }
    if (lt->load > 0.0 && tm[l] > 0.0) {
      double fos = lt->load / tm[l];
      if (fos < s->lim.fos_warn) {
        if (lt->t_first < 0.0) lt->t_first = t;
        lt->count++;
      }
      if (s->lim.fos_fail > 0.0 && fos < s->lim.fos_fail && !s->failed) {
        s->failed = 1;
        s->fail_t = t;
        s->fail_fos = fos;
        s->fail_line = l;
      }
    }
  }
  for (int n = 0; n < m->n_nodes; n++)
    if (s->node_col[n] >= 0) low_add(&s->tether, row[s->node_col[n]], t, n, s->lim.clearance_m);
  for (int p = 0; p < m->n_points; p++) {
    if (s->body_col[p] < 0) continue;
    if (s->rigid_of[p] < 0 && !(m->points[p].diameter_m > 0.0)) { /* a bare node */
      low_add(&s->tether, row[s->body_col[p]], t, m->point_node[p], s->lim.clearance_m);
      continue;
    }
    low_add(&s->body, body_bottom(s, p, row), t, p, s->lim.clearance_m);
  }
  if (s->ph_point >= 0 && s->body_col[s->ph_point] >= 0)
    s->z_max = fmax(s->z_max, row[s->body_col[s->ph_point]]);
  return s->failed;
}

void api_safety_failure(const api_safety *s, double *t_s, char *where, size_t wlen, char *msg,
                        size_t mlen) {
  const sim_model *m = s->m;
  *t_s = s->fail_t;
  snprintf(where, wlen, "line '%s'", m->lines[s->fail_line].name);
  snprintf(msg, mlen,
           "factor of safety %.3g below the fail limit %.3g (safety.fos_fail): tension %.6g N "
           "against a breaking load of %.6g N. Hint: a stronger line, a smaller load, or no "
           "fos_fail to let the run go on (and see the tether break)",
           s->fail_fos, s->lim.fos_fail, s->lines[s->fail_line].load / s->fail_fos,
           s->lines[s->fail_line].load);
}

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

static void low_json(const api_safety *s, cJSON *o, const char *key, const low *w, int is_body,
                     cJSON *warnings) {
  const sim_model *m = s->m;
  if (w->where < 0) return;
  cJSON *j = cJSON_AddObjectToObject(o, key);
  char where[128];
  if (is_body)
    snprintf(where, sizeof where, "point '%s'", m->points[w->where].name);
  else
    sim_node_name(m, w->where, where, sizeof where);
  cJSON_AddNumberToObject(j, "min_m", w->min);
  cJSON_AddNumberToObject(j, "t_min_s", w->t);
  cJSON_AddStringToObject(j, "where", where);
  if (w->count > 0) {
    char msg[300];
    snprintf(msg, sizeof msg,
             "%s %.4g m above the ground at t = %.6g s (%s), below the clearance limit %g m at "
             "%ld samples",
             is_body ? "a body came down to" : "the tethers came down to", w->min, w->t, where,
             s->lim.clearance_m, w->count);
    const char *name = is_body ? m->points[w->where].name : NULL;
    int l = is_body ? -1 : m->node_line[w->where];
    cJSON_AddItemToArray(warnings, warning("ground-clearance", msg, is_body ? "point" : "line",
                                           is_body ? name : (l >= 0 ? m->lines[l].name : NULL),
                                           w->t_first, w->count));
  }
}

void api_safety_json(const api_safety *s, const sim_data *d, const sim_control *ctl,
                     const sim_control_def *cd, cJSON *out, cJSON *warnings) {
  const sim_model *m = s->m;
  cJSON *o = cJSON_AddObjectToObject(out, "safety");
  const int n0 = cJSON_GetArraySize(warnings);
  cJSON_AddStringToObject(o, "window", "every sample of the run from t = 0");
  cJSON *th = cJSON_AddObjectToObject(o, "thresholds");
  cJSON_AddNumberToObject(th, "fos_warn", s->lim.fos_warn);
  if (s->lim.fos_fail > 0.0)
    cJSON_AddNumberToObject(th, "fos_fail", s->lim.fos_fail);
  else
    cJSON_AddNullToObject(th, "fos_fail");
  cJSON_AddNumberToObject(th, "clearance_m", s->lim.clearance_m);
  cJSON_AddNumberToObject(th, "saturation_fraction", s->lim.saturation_fraction);
  cJSON_AddNumberToObject(th, "pressure_height_margin_m", s->lim.pressure_height_margin_m);
  cJSON *jl = cJSON_AddObjectToObject(o, "lines");
  double fos_min = INFINITY;
  for (int l = 0; l < m->n_lines; l++) {
    const line_track *lt = &s->lines[l];
    cJSON *x = cJSON_AddObjectToObject(jl, m->lines[l].name);
    cJSON_AddNumberToObject(x, "max_tension_N", fmax(lt->max, 0.0));
    cJSON_AddNumberToObject(x, "t_max_tension_s", lt->t_max);
    if (lt->load > 0.0) {
      double fos = lt->max > 0.0 ? lt->load / lt->max : INFINITY;
      cJSON_AddNumberToObject(x, "breaking_load_N", lt->load);
      if (isfinite(fos)) {
        cJSON_AddNumberToObject(x, "min_factor_of_safety", fos);
        cJSON_AddNumberToObject(x, "t_min_factor_of_safety_s", lt->t_max);
      } else {
        cJSON_AddNullToObject(x, "min_factor_of_safety");
      }
      fos_min = fmin(fos_min, fos);
      if (lt->count > 0) {
        char msg[300];
        snprintf(msg, sizeof msg,
                 "factor of safety %.3g (breaking load %.6g N / tension %.6g N at t = %.6g s) "
                 "below %g at %ld samples",
                 fos, lt->load, lt->max, lt->t_max, s->lim.fos_warn, lt->count);
        cJSON_AddItemToArray(
            warnings, warning("fos-low", msg, "line", m->lines[l].name, lt->t_first, lt->count));
      }
    } else {
      cJSON_AddNullToObject(x, "breaking_load_N");
      cJSON_AddNullToObject(x, "min_factor_of_safety");
    }
    cJSON_AddBoolToObject(x, "broke", d && d->line_broken[l] != 0);
  }
  if (isfinite(fos_min))
    cJSON_AddNumberToObject(o, "min_factor_of_safety", fos_min);
  else
    cJSON_AddNullToObject(o, "min_factor_of_safety");
  cJSON *jc = cJSON_AddObjectToObject(o, "clearance");
  const low *lo = s->tether.min <= s->body.min ? &s->tether : &s->body;
  if (lo->where >= 0) {
    cJSON_AddNumberToObject(jc, "min_m", lo->min);
    cJSON_AddNumberToObject(jc, "t_min_s", lo->t);
  }
  low_json(s, jc, "tethers", &s->tether, 0, warnings);
  low_json(s, jc, "bodies", &s->body, 1, warnings);
  if (ctl && cd && cd->n_winches > 0) {
    const sim_control_metrics *mt = sim_control_get_metrics(ctl);
    cJSON *jw = cJSON_AddObjectToObject(o, "winches");
    for (int j = 0; j < cd->n_winches; j++) {
      const char *name = m->lines[cd->winches[j].line].name;
      double f = mt->updates > 0 ? (double)mt->saturated_updates[j] / (double)mt->updates : 0.0;
      cJSON *w = cJSON_AddObjectToObject(jw, name);
      cJSON_AddNumberToObject(w, "saturation_fraction", f);
      cJSON_AddNumberToObject(w, "saturated_updates", (double)mt->saturated_updates[j]);
      if (f > s->lim.saturation_fraction) {
        char msg[240];
        snprintf(msg, sizeof msg,
                 "winch of line '%s' at its speed or power limit at %.3g%% of the control "
                 "updates (limit %g%%)",
                 name, 100.0 * f, 100.0 * s->lim.saturation_fraction);
        cJSON_AddItemToArray(warnings, warning("winch-saturation", msg, "line", name, -1,
                                               (long)mt->saturated_updates[j]));
      }
    }
  }
  if (s->ph_point >= 0 && isfinite(s->z_max)) {
    cJSON *jp = cJSON_AddObjectToObject(o, "pressure_height");
    const double zmax = s->z_max + m->atmosphere.site_altitude_m, margin = s->ph_m - zmax;
    cJSON_AddStringToObject(jp, "point", m->points[s->ph_point].name);
    cJSON_AddNumberToObject(jp, "pressure_height_m", s->ph_m);
    cJSON_AddNumberToObject(jp, "max_altitude_m", zmax);
    cJSON_AddNumberToObject(jp, "margin_m", margin);
    if (margin < s->lim.pressure_height_margin_m) {
      char msg[240];
      snprintf(msg, sizeof msg,
               "'%s' climbed to %.5g m above sea level, %.4g m %s its pressure height %.5g m "
               "(margin limit %g m): above it the hull vents gas",
               m->points[s->ph_point].name, zmax, fabs(margin), margin < 0 ? "above" : "below",
               s->ph_m, s->lim.pressure_height_margin_m);
      cJSON_AddItemToArray(
          warnings, warning("pressure-height", msg, "point", m->points[s->ph_point].name, -1, -1));
    }
  }
  const int nw = cJSON_GetArraySize(warnings) - n0;
  cJSON_AddStringToObject(o, "status", nw ? "warning" : "ok");
  cJSON_AddNumberToObject(o, "warnings", nw);
}
