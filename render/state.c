/* render/state.c - the render state builder (see render/state.h). */
#include "render/state.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render/mesh.h"
#include "render/views.h"
#include "sim/consts.h"
#include "sim/line.h"
#include "sim/rigid.h"
#include "sim/run.h"

struct render_builder {
  const sim_model *m;
  render_builder_config cfg;
  int ia;              /* aerostat point or -1 */
  int ri;              /* its rigid body or -1 */
  int *pos_col;        /* 3 n_nodes */
  int *ten_col;        /* n_elements, -1 = not recorded */
  int *len_col;        /* n_lines, -1 = the defined length */
  int *brk_col;        /* n_lines: "<line>.broken_element", -1 = the line cannot break */
  int wind_col[3];     /* air at the aerostat, -1 = none */
  int att_col[3];      /* psi theta phi of the aerostat's rigid body, -1 = none */
  double att_scale[3]; /* column value -> rad: SIM_DEG for "_deg" columns, 1 for older files */
  int tgt_col[3];      /* control.target_x/y/z, -1 = none */
  int cp_col[3];       /* the controlled point's position */
  render_tension_source source;
  /* per-row keeps */
  long rows, seen, stride;
  int n_trace;
  double *trace, *trace_t, *trace_psi; /* RENDER_TRACE_MAX x 3, x 1, x 1 */
  double *focal_uv, *focal_e;          /* RENDER_TRACE_MAX x 2, x 1 */
  int has_focal;
  double e_max, t_e_max;
  double *frame_pos; /* RENDER_FRAMES_MAX x 3 n_nodes */
  double frame_t[RENDER_FRAMES_MAX];
  int frame_done[RENDER_FRAMES_MAX];
  render_frame frames[RENDER_FRAMES_MAX];
  unsigned char *frame_broken; /* RENDER_FRAMES_MAX x n_elements */
  /* breaks seen so far: the marks, the removed elements */
  int n_marks;
  render_mark marks[RENDER_MARKS_MAX];
  int *brk_seen;         /* n_lines: broken element seen (1 from end a), 0 none */
  unsigned char *broken; /* n_elements, at the state's row */
  int any_break;         /* some line can break */
  /* the state */
  double *pos, *tension, *line_len;
  render_body body;
};

render_builder_config render_builder_default_config(void) {
  render_builder_config c;
  memset(&c, 0, sizeof c);
  c.control_point = -1;
  return c;
}

double render_row_array(const void *row, int col) {
  return ((const double *)row)[col];
}

typedef struct name_col {
  const char *name;
  int col;
} name_col;

static int cmp_name(const void *a, const void *b) {
  return strcmp(((const name_col *)a)->name, ((const name_col *)b)->name);
}

static int lookup(const name_col *idx, int n, const char *name) {
  name_col key = {name, 0};
  const name_col *hit = bsearch(&key, idx, (size_t)n, sizeof *idx, cmp_name);
  return hit ? hit->col : -1;
}

void render_builder_free(render_builder *b) {
  if (!b) return;
  free(b->pos_col);
  free(b->ten_col);
  free(b->len_col);
  free(b->brk_col);
  free(b->brk_seen);
  free(b->broken);
  free(b->frame_broken);
  free(b->trace);
  free(b->trace_t);
  free(b->trace_psi);
  free(b->focal_uv);
  free(b->focal_e);
  free(b->frame_pos);
  free(b->pos);
  free(b->tension);
  free(b->line_len);
  free(b);
}

render_builder *render_builder_create(const sim_model *m, int ncol, const char *const *names,
                                      const render_builder_config *cfg, char *err, size_t errlen) {
  render_builder *b = calloc(1, sizeof *b);
  name_col *idx = calloc((size_t)(ncol > 0 ? ncol : 1), sizeof *idx);
  sim_channels *ch = sim_channels_create(m);
  const size_t nn = (size_t)m->n_nodes, ne = (size_t)(m->n_elements ? m->n_elements : 1),
               nl = (size_t)(m->n_lines ? m->n_lines : 1);
  if (b) {
    b->pos_col = malloc(sizeof(int) * 3 * nn);
    b->ten_col = malloc(sizeof(int) * ne);
    b->len_col = malloc(sizeof(int) * nl);
    b->brk_col = malloc(sizeof(int) * nl);
    b->brk_seen = calloc(nl, sizeof(int));
    b->broken = calloc(ne, 1);
    b->frame_broken = calloc(ne * RENDER_FRAMES_MAX, 1);
    b->trace = malloc(sizeof(double) * 3 * RENDER_TRACE_MAX);
    b->trace_t = malloc(sizeof(double) * RENDER_TRACE_MAX);
    b->trace_psi = malloc(sizeof(double) * RENDER_TRACE_MAX);
    b->focal_uv = malloc(sizeof(double) * 2 * RENDER_TRACE_MAX);
    b->focal_e = malloc(sizeof(double) * RENDER_TRACE_MAX);
    b->frame_pos = calloc(3 * nn * (size_t)(cfg->n_frames > 0 ? cfg->n_frames : 1), sizeof(double));
    b->pos = calloc(3 * nn, sizeof(double));
    b->tension = calloc(ne, sizeof(double));
    b->line_len = calloc(nl, sizeof(double));
  }
  if (!b || !idx || !ch || !b->pos_col || !b->ten_col || !b->len_col || !b->brk_col ||
      !b->brk_seen || !b->broken || !b->frame_broken || !b->trace || !b->trace_t || !b->trace_psi ||
      !b->focal_uv || !b->focal_e || !b->frame_pos || !b->pos || !b->tension || !b->line_len) {
    snprintf(err, errlen, "out of memory");
    goto fail;
  }
  b->m = m;
  b->cfg = *cfg;
  if (b->cfg.n_frames > RENDER_FRAMES_MAX) b->cfg.n_frames = RENDER_FRAMES_MAX;
  if (b->cfg.n_frames < 0) b->cfg.n_frames = 0;
  b->stride = 1;
  b->e_max = -1.0;
  for (int c = 0; c < ncol; c++)
    idx[c] = (name_col){names[c], c};
  qsort(idx, (size_t)ncol, sizeof *idx, cmp_name);

  b->ia = render_aerostat_point(m);
  b->ri = -1;
  for (int i = 0; b->ia >= 0 && i < m->n_rigid; i++)
    if (m->rigids[i].point == b->ia) b->ri = i;
  for (size_t i = 0; i < 3 * nn; i++)
    b->pos_col[i] = -1;
  for (size_t e = 0; e < ne; e++)
    b->ten_col[e] = -1;
  for (size_t l = 0; l < nl; l++)
    b->brk_col[l] = -1;
  for (int j = 0; j < 3; j++)
    b->wind_col[j] = b->att_col[j] = b->tgt_col[j] = b->cp_col[j] = -1;
  int have_ten = 0;
  for (int k = 0; k < ch->n; k++) {
    const sim_channel *c = &ch->ch[k];
    int col = lookup(idx, ncol, c->name);
    switch (c->kind) {
    case SIM_CH_POINT_POS:
      b->pos_col[3 * m->point_node[c->index] + c->comp] = col;
      if (c->index == b->cfg.control_point) b->cp_col[c->comp] = col;
      break;
    case SIM_CH_NODE_POS:
      b->pos_col[3 * c->index + c->comp] = col;
      break;
    case SIM_CH_POINT_WIND:
      if (c->index == b->ia) b->wind_col[c->comp] = col;
      break;
    case SIM_CH_RIGID:
      if (c->index == b->ri && c->comp < 3) {
        /* "<point>.psi_deg" (degrees, api_channel_out), else an older file's "<point>.psi" */
        char dn[sizeof c->name + 4];
        snprintf(dn, sizeof dn, "%s_deg", c->name);
        int dcol = lookup(idx, ncol, dn);
        b->att_col[c->comp] = dcol >= 0 ? dcol : col;
        b->att_scale[c->comp] = dcol >= 0 ? SIM_DEG : 1.0;
      }
      break;
    case SIM_CH_ELEM_TENSION:
      b->ten_col[c->index] = col;
      have_ten += col >= 0;
      break;
    case SIM_CH_LINE_BROKEN:
      b->brk_col[c->index] = col;
      b->any_break |= col >= 0;
      break;
    default:
      break;
    }
  }
  for (size_t i = 0; i < 3 * nn; i++)
    if (b->pos_col[i] < 0) {
      char where[96];
      sim_node_name(m, (int)(i / 3), where, sizeof where);
      snprintf(err, errlen, "the rows have no position of %s", where);
      goto fail;
    }
  int have_len = 0;
  for (int l = 0; l < m->n_lines; l++) {
    char name[SIM_NAME_MAX + 16];
    snprintf(name, sizeof name, "%s.length", m->lines[l].name);
    b->len_col[l] = lookup(idx, ncol, name);
    have_len += b->len_col[l] >= 0;
  }
  b->source = have_ten == m->n_elements ? RENDER_TENSION_RECORDED
              : have_len                ? RENDER_TENSION_LINE_LENGTHS
                                        : RENDER_TENSION_DEFINED;
  static const char *const tn[3] = {"control.target_x", "control.target_y", "control.target_z"};
  for (int j = 0; j < 3; j++)
    b->tgt_col[j] = lookup(idx, ncol, tn[j]);
  b->has_focal = b->cfg.control_point >= 0 && b->tgt_col[0] >= 0 && b->tgt_col[1] >= 0 &&
                 b->tgt_col[2] >= 0 && b->cp_col[0] >= 0;
  if (b->ia >= 0) b->body = render_body_from_rigid(m, b->ia);
  free(idx);
  sim_channels_free(ch);
  return b;
fail:
  free(idx);
  sim_channels_free(ch);
  render_builder_free(b);
  return NULL;
}

long render_builder_rows(const render_builder *b) {
  return b->rows;
}

render_tension_source render_builder_tension_source(const render_builder *b) {
  return b->source;
}

/* The controlled point's error in the focal plane: uv (m) and |p - p_d| (m). */
static double focal_error(const render_builder *b, const double p[3], const double pd[3],
                          double uv[2]) {
  double n[3] = {pd[0] - b->cfg.focal_centre[0], pd[1] - b->cfg.focal_centre[1],
                 pd[2] - b->cfg.focal_centre[2]};
  double ln = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (ln > 0.0)
    for (int j = 0; j < 3; j++)
      n[j] /= ln;
  else
    n[2] = 1.0;
  double u[3] = {-n[1], n[0], 0.0}; /* Z x n */
  double lu = sqrt(u[0] * u[0] + u[1] * u[1]);
  if (lu < 1e-9) {
    u[0] = 1.0;
    u[1] = 0.0;
  } else {
    u[0] /= lu;
    u[1] /= lu;
  }
  double v[3] = {n[1] * u[2] - n[2] * u[1], n[2] * u[0] - n[0] * u[2], n[0] * u[1] - n[1] * u[0]};
  double e[3] = {p[0] - pd[0], p[1] - pd[1], p[2] - pd[2]};
  uv[0] = e[0] * u[0] + e[1] * u[1] + e[2] * u[2];
  uv[1] = e[0] * v[0] + e[1] * v[1] + e[2] * v[2];
  return sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
}

void render_builder_add(render_builder *b, double t, render_row_get get, const void *u) {
  const sim_model *m = b->m;
  const size_t nn3 = 3 * (size_t)m->n_nodes;
  b->rows++;
  for (int l = 0; b->any_break && l < m->n_lines; l++) { /* a new break: its mark */
    if (b->brk_col[l] < 0 || b->brk_seen[l]) continue;
    double v = get(u, b->brk_col[l]);
    if (!(v >= 1.0 && v <= m->lines[l].n_elements)) continue;
    b->brk_seen[l] = (int)v;
    b->broken[m->line_elem0[l] + (int)v - 1] = 1;
    if (b->n_marks < RENDER_MARKS_MAX) {
      render_mark *mk = &b->marks[b->n_marks++];
      mk->t = t;
      int n = b->ia >= 0 ? m->point_node[b->ia] : m->elements[m->line_elem0[l] + (int)v - 1].b;
      for (int j = 0; j < 3; j++)
        mk->pos[j] = get(u, b->pos_col[3 * n + j]);
      snprintf(mk->label, sizeof mk->label, "%.40s broke", m->lines[l].name);
    }
  }
  for (int f = 0; f < b->cfg.n_frames; f++)
    if (!b->frame_done[f] && t >= b->cfg.frames_s[f] - b->cfg.half_sample_s) {
      double *fp = b->frame_pos + (size_t)f * nn3;
      for (size_t i = 0; i < nn3; i++)
        fp[i] = get(u, b->pos_col[i]);
      if (m->n_elements)
        memcpy(b->frame_broken + (size_t)f * (size_t)m->n_elements, b->broken,
               (size_t)m->n_elements);
      b->frame_done[f] = 1;
      b->frame_t[f] = t;
    }
  double uv[2] = {0, 0}, e = 0.0;
  if (b->has_focal) {
    double p[3], pd[3];
    for (int j = 0; j < 3; j++) {
      p[j] = get(u, b->cp_col[j]);
      pd[j] = get(u, b->tgt_col[j]);
    }
    e = focal_error(b, p, pd, uv);
    if (e > b->e_max) {
      b->e_max = e;
      b->t_e_max = t;
    }
  }
  if (b->ia < 0 && !b->has_focal) return;
  if (b->seen++ % b->stride) return;
  if (b->n_trace == RENDER_TRACE_MAX) { /* keep every other sample, double the stride */
    for (int i = 0; i < RENDER_TRACE_MAX / 2; i++) {
      memcpy(b->trace + 3 * i, b->trace + 3 * (2 * i), sizeof(double) * 3);
      b->trace_t[i] = b->trace_t[2 * i];
      b->trace_psi[i] = b->trace_psi[2 * i];
      memcpy(b->focal_uv + 2 * i, b->focal_uv + 2 * (2 * i), sizeof(double) * 2);
      b->focal_e[i] = b->focal_e[2 * i];
    }
    b->n_trace = RENDER_TRACE_MAX / 2;
    b->stride *= 2;
    if ((b->seen - 1) % b->stride) return;
  }
  int k = b->n_trace++;
  if (b->ia >= 0) {
    const int *pc = b->pos_col + 3 * m->point_node[b->ia];
    for (int j = 0; j < 3; j++)
      b->trace[3 * k + j] = get(u, pc[j]);
  }
  b->trace_t[k] = t;
  b->trace_psi[k] = b->att_col[0] >= 0 ? b->att_scale[0] * get(u, b->att_col[0]) : 0.0;
  b->focal_uv[2 * k] = uv[0];
  b->focal_uv[2 * k + 1] = uv[1];
  b->focal_e[k] = e;
}

int render_builder_state(render_builder *b, double t, render_row_get get, const void *u,
                         double prev_t, render_row_get prev_get, const void *prev_u,
                         render_state *st, const render_body **body) {
  const sim_model *m = b->m;
  const size_t nn3 = 3 * (size_t)m->n_nodes;
  memset(st, 0, sizeof *st);
  *body = NULL;
  for (size_t i = 0; i < nn3; i++) {
    b->pos[i] = get(u, b->pos_col[i]);
    if (!isfinite(b->pos[i])) return -1;
  }
  if (b->source == RENDER_TENSION_RECORDED) {
    for (int e = 0; e < m->n_elements; e++)
      b->tension[e] = get(u, b->ten_col[e]);
  } else {
    for (int l = 0; l < m->n_lines; l++)
      b->line_len[l] = b->len_col[l] >= 0 ? get(u, b->len_col[l]) : m->lines[l].length_m;
    sim_line_element_tensions(m, b->line_len, b->pos, NULL, b->tension);
  }
  st->t = t;
  st->pos = b->pos;
  st->elem_tension = b->tension;
  if (b->any_break) {
    st->elem_broken = b->broken;
    st->n_marks = b->n_marks;
    st->marks = b->marks;
  }
  if (b->wind_col[0] >= 0 && b->wind_col[1] >= 0 && b->wind_col[2] >= 0) {
    st->has_wind = 1;
    for (int j = 0; j < 3; j++)
      st->wind[j] = get(u, b->wind_col[j]);
  }
  if (b->ia >= 0 && prev_get && t > prev_t) {
    const int *pc = b->pos_col + 3 * m->point_node[b->ia];
    st->has_velocity = 1;
    for (int j = 0; j < 3; j++)
      st->aerostat_vel[j] = (get(u, pc[j]) - prev_get(prev_u, pc[j])) / (t - prev_t);
  }
  if (b->ri >= 0 && b->att_col[0] >= 0 && b->att_col[1] >= 0 && b->att_col[2] >= 0) {
    st->has_attitude = 1;
    for (int j = 0; j < 3; j++)
      st->euler[j] = b->att_scale[j] * get(u, b->att_col[j]);
    *body = &b->body;
  }
  int nf = 0;
  for (int f = 0; f < b->cfg.n_frames; f++)
    if (b->frame_done[f] && b->frame_t[f] < t - 1e-9) {
      b->frames[nf].t = b->frame_t[f];
      b->frames[nf].pos = b->frame_pos + (size_t)f * nn3;
      b->frames[nf].elem_broken =
          b->any_break ? b->frame_broken + (size_t)f * (size_t)m->n_elements : NULL;
      nf++;
    }
  st->n_frames = nf;
  st->frames = b->frames;
  if (b->ia >= 0) {
    st->trace.n = b->n_trace;
    st->trace.pos = b->trace;
    st->trace.t = b->trace_t;
    st->trace.psi = b->ri >= 0 && b->att_col[0] >= 0 ? b->trace_psi : NULL;
  }
  if (b->has_focal && b->n_trace > 0) {
    st->focal.n = b->n_trace;
    st->focal.t = b->trace_t;
    st->focal.uv = b->focal_uv;
    st->focal.e = b->focal_e;
    st->focal.e_max_m = b->e_max;
    st->focal.t_e_max_s = b->t_e_max;
  }
  return 0;
}
