/* sim/break.c - tether breaks, free flight and the ground (sim/break.h). */
#include "sim/break.h"

#include <math.h>

#include "sim/system.h"

double sim_line_breaking_load(const sim_line_def *l) {
  return l->breaking_load_N > 0.0 ? l->breaking_load_N : l->material.breaking_load_N;
}

/* The line holding element k. */
static int line_of(const sim_model *m, int k) {
  int l = 0;
  while (l + 1 < m->n_lines && m->line_elem0[l + 1] <= k)
    l++;
  return l;
}

int sim_break_element(const sim_model *m, sim_data *d, int k, double tension_N, int scheduled) {
  if (k < 0 || k >= m->n_elements) return SIM_EINVAL;
  const int l = line_of(m, k);
  if (d->line_broken[l] || d->n_breaks >= m->n_lines) return SIM_EINVAL;
  sim_element *el = &d->elements[k];
  el->ea = 0.0;
  el->cv = 0.0;
  el->kd = 0.0;
  sim_data_sync_elements(d, k, k + 1);
  d->elem_broken[k] = 1;
  d->line_broken[l] = k - m->line_elem0[l] + 1;
  sim_break_record *r = &d->breaks[d->n_breaks++];
  r->t_s = d->t;
  r->line = l;
  r->element = k - m->line_elem0[l];
  r->tension_N = tension_N;
  r->scheduled = scheduled;
  return 0;
}

void sim_break_reset(const sim_model *m, sim_data *d) {
  for (int l = 0; l < m->n_lines; l++) {
    if (!d->line_broken[l]) continue;
    const int k = m->line_elem0[l] + d->line_broken[l] - 1;
    const double s = d->line_length[l] / m->lines[l].length_m; /* sim_data_set_line_length */
    sim_element *el = &d->elements[k];
    el->ea = m->elements[k].ea;
    el->cv = m->elements[k].cv;
    el->kd = m->elements[k].kd * s;
    sim_data_sync_elements(d, k, k + 1);
    d->elem_broken[k] = 0;
    d->line_broken[l] = 0;
  }
  d->n_breaks = 0;
  d->next_event = 0;
}

int sim_break_check(const sim_model *m, sim_data *d, double dt) {
  if (!m->breakable) return 0;
  int n = 0, evaluated = 0;
  /* scheduled breaks due by the end of this step */
  while (d->next_event < m->n_events && m->events[d->next_event].t_s <= d->t + 1e-9 * dt) {
    const sim_event_def *ev = &m->events[d->next_event++];
    if (d->line_broken[ev->line]) continue; /* already broken by load */
    if (!evaluated) {
      sim_update_outputs(m, d);
      evaluated = 1;
    }
    const int k = m->line_elem0[ev->line] + ev->element;
    if (sim_break_element(m, d, k, d->elem_tension[k], 1) == 0) n++;
  }
  /* tensions above the breaking load: the stage tensions pre-select, the state decides */
  int candidate = 0;
  for (int l = 0; l < m->n_lines && !candidate; l++) {
    if (d->line_broken[l]) continue;
    const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
    for (int k = e0; k < e0 + ne; k++)
      if (m->elem_break[k] > 0.0 && d->elem_tension[k] > SIM_BREAK_PREFILTER * m->elem_break[k]) {
        candidate = 1;
        break;
      }
  }
  if (candidate) {
    if (!evaluated) sim_update_outputs(m, d);
    evaluated = 1;
    for (int l = 0; l < m->n_lines; l++) {
      if (d->line_broken[l]) continue;
      const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
      int worst = -1;
      double over = 0.0; /* the element most over its load breaks (one per line) */
      for (int k = e0; k < e0 + ne; k++)
        if (m->elem_break[k] > 0.0 && d->elem_tension[k] > m->elem_break[k] &&
            d->elem_tension[k] / m->elem_break[k] > over) {
          over = d->elem_tension[k] / m->elem_break[k];
          worst = k;
        }
      if (worst >= 0 && sim_break_element(m, d, worst, d->elem_tension[worst], 0) == 0) n++;
    }
  }
  if (n) sim_update_outputs(m, d); /* the outputs of the new topology */
  return n;
}

void sim_ground_forces(const sim_model *m, sim_data *d) {
  const double w = SIM_GROUND_OMEGA, w2 = w * w, c = 2.0 * SIM_GROUND_ZETA * w;
  const double ve2 = SIM_GROUND_VEPS * SIM_GROUND_VEPS;
  for (int n = 0; n < m->n_free; n++) {
    const double z = d->pos[3 * n + 2];
    if (!(z < 0.0)) continue;
    const double *v = d->vel + 3 * n;
    const double mass = 1.0 / d->inv_mass[n];
    double fz = mass * (w2 * (-z) - c * v[2]);
    if (fz < 0.0) fz = 0.0;
    const double vh = sqrt(v[0] * v[0] + v[1] * v[1] + ve2);
    const double ff = -SIM_GROUND_MU * fz / vh;
    double *f = d->force + 3 * n;
    f[0] += ff * v[0];
    f[1] += ff * v[1];
    f[2] += fz;
  }
}
