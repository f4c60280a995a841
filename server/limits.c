/* server/limits.c - this server's bounds on a scenario (see limits.h). */
#include "server/limits.h"

#include <math.h>

void server_output_size(const api_scenario *sc, double *rows, double *values_per_row) {
  const sim_system_def *s = &sc->system;
  double ch = 0.0;
  for (int i = 0; i < s->n_points; i++) /* position (3), free: velocity (3), body: 6 outputs */
    ch += 3.0 + (s->points[i].kind == SIM_POINT_FREE ? 9.0 : 0.0);
  for (int l = 0; l < s->n_lines; l++) /* end tensions, interior nodes, a leash's pull */
    ch += 2.0 + 3.0 * (s->lines[l].n_elements - 1) + 3.0;
  ch += 3.0 * (double)sc->total_nodes - 3.0 * s->n_points; /* attachment (slaved) nodes */
  if (ch < 0) ch = 0;
  if (sc->has_control) ch += 4.0 * sc->control.n_winches + 6.0;
  const sim_run_config *r = &sc->run;
  double n = r->output_dt_s > 0 && r->dt_s > 0
                 ? floor(r->duration_s / fmax(r->output_dt_s, r->dt_s) + 1e-9)
                 : sc->total_steps;
  *rows = sc->trajectory ? n + 1.0 : 0.0; /* simulation.trajectory false: nothing stored */
  *values_per_row = ch + 1.0;
}

int server_limits_check(const server_limits *l, const api_scenario *sc, api_errors *errs) {
  int n0 = errs->n + errs->truncated;
  if (l->max_nodes > 0 && sc->total_nodes > l->max_nodes)
    api_errors_add(errs, "/lines", "the model has %ld nodes; this server accepts at most %ld",
                   sc->total_nodes, l->max_nodes);
  if (l->max_steps > 0 && sc->total_steps > l->max_steps)
    api_errors_add(errs, "/simulation/duration_s",
                   "the run takes %.0f steps (duration_s / dt_s); this server accepts at most %.0f",
                   sc->total_steps, l->max_steps);
  if (l->max_statics_iterations > 0 && sc->relax.max_iter > l->max_statics_iterations)
    api_errors_add(errs, "/simulation/statics_max_iterations",
                   "%ld iterations; this server allows at most %ld (its --max-statics-iterations)",
                   sc->relax.max_iter, l->max_statics_iterations);
  double rows, per_row;
  server_output_size(sc, &rows, &per_row);
  if (l->max_samples > 0 && rows > l->max_samples)
    api_errors_add(errs, "/simulation/output_dt_s",
                   "the run would write %.0f trajectory rows (duration_s / output_dt_s + 1); "
                   "this server keeps at most %.0f per run: raise output_dt_s to at least %.6g s",
                   rows, l->max_samples, sc->run.duration_s / (l->max_samples - 1));
  double bytes = rows * per_row * SERVER_STORED_BYTES_PER_VALUE;
  if (l->max_traj_bytes > 0 && bytes > l->max_traj_bytes)
    api_errors_add(errs, "/simulation/output_dt_s",
                   "the trajectory would take about %.0f MB (%.0f rows x %.0f values x %.0f B); "
                   "this server keeps at most %.0f MB per run: raise output_dt_s or shorten "
                   "duration_s",
                   bytes / 1048576.0, rows, per_row, SERVER_STORED_BYTES_PER_VALUE,
                   l->max_traj_bytes / 1048576.0);
  return errs->n + errs->truncated - n0;
}
