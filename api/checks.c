/* api/checks.c - warnings about a scenario before it runs (see checks.h). */
#include "api/checks.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "sim/line.h"
#include "sim/model.h"
#include "sim/run.h"

static void add(cJSON *warnings, const char *code, const char *message, const char *line,
                long count) {
  cJSON *w = cJSON_CreateObject();
  cJSON_AddStringToObject(w, "code", code);
  cJSON_AddStringToObject(w, "message", message);
  if (line) cJSON_AddStringToObject(w, "line", line);
  if (count >= 0) cJSON_AddNumberToObject(w, "count", (double)count);
  cJSON_AddItemToArray(warnings, w);
}

/* Elements with no tension at the given positions, per line. */
static int slack_at_start(const sim_model *m, cJSON *warnings) {
  double *t = calloc((size_t)(m->n_elements > 0 ? m->n_elements : 1), sizeof *t);
  if (!t) return -1;
  sim_line_element_tensions(m, NULL, m->pos0, NULL, t);
  for (int l = 0; l < m->n_lines; l++) {
    int k0 = m->line_elem0[l], k1 = l + 1 < m->n_lines ? m->line_elem0[l + 1] : m->n_elements;
    long slack = 0;
    int first = -1;
    for (int k = k0; k < k1; k++)
      if (!(t[k] > 0.0)) {
        if (first < 0) first = k - k0 + 1;
        slack++;
      }
    if (slack == 0) continue;
    char msg[600];
    snprintf(msg, sizeof msg,
             "%ld of %d elements of line '%s' are slack at t = 0 (the given positions are no "
             "farther apart than the unstretched length; first: element %d): the line snaps taut "
             "as the run starts; use simulation.initial \"static_equilibrium\" or place its ends "
             "farther apart",
             slack, k1 - k0, m->lines[l].name, first);
    add(warnings, "slack-at-start", msg, m->lines[l].name, slack);
  }
  free(t);
  return 0;
}

int api_scenario_warnings(const api_scenario *sc, double rows, double values_per_row,
                          double bytes_per_value, cJSON *warnings) {
  sim_model *m = NULL;
  sim_error err;
  if (sim_model_create(&sc->system, &m, &err)) return -1;
  const sim_run_config *run = &sc->run;
  if (!run->dt_auto && run->integrator->stability_scale > 0.0 &&
      run->dt_s > m->dt_stable * run->integrator->stability_scale) {
    char hint[400];
    sim_run_hint(m, run, hint, sizeof hint);
    add(warnings, "dt-above-estimate", hint, NULL, -1);
  }
  const double tc = sc->has_control ? sc->control.control_dt_s : 0.0;
  if (!run->dt_auto && tc > 0.0 && run->dt_s > 0.0) {
    double n = tc / run->dt_s;
    if (fabs(n - round(n)) > 1e-9 * n) { /* the update period rounds up to whole steps */
      char msg[300];
      double up = ceil(n - 1e-9) * run->dt_s;
      snprintf(msg, sizeof msg,
               "control.control_dt_s (%g s) is not a whole number of steps of dt_s (%g s): the "
               "controller updates every %g s and its winches stop for the rest; use dt_s "
               "\"auto\" (it divides the control period) or a dt_s that divides it",
               tc, run->dt_s, up);
      add(warnings, "control-period-steps", msg, NULL, -1);
    }
  }
  int rc = 0;
  if (sc->initial == API_INITIAL_AS_GIVEN) rc = slack_at_start(m, warnings);
  double bytes = rows * values_per_row * bytes_per_value;
  if (bytes_per_value > 0 && bytes > API_OUTPUT_WARN_BYTES) {
    char msg[300];
    snprintf(msg, sizeof msg,
             "the trajectory may take up to about %.0f MB (%.0f rows x %.0f values); raise "
             "simulation.output_dt_s (now %g s) to write less",
             bytes / 1048576.0, rows, values_per_row, run->output_dt_s);
    add(warnings, "output-large", msg, NULL, -1);
  }
  sim_model_free(m);
  return rc;
}
