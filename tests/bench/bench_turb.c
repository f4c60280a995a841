/* tests/bench/bench_turb.c - one run of the LAR spherical turbulent example for instruction
 * counts (tools/bench_turb.sh runs it under callgrind or `perf stat`).
 *
 * usage: bench_turb DT_S|auto TURBULENCE(0|1) DURATION_S
 * api/examples/lar-spherical-turbulent.json with simulation.dt_s and duration_s replaced
 * and, with TURBULENCE 0, the turbulence removed; trajectories off (no sink). Two
 * durations give the cost per simulated second free of the set-up (statics, tables).
 *
 * usage: bench_turb calls DT_S STAGES(2|4) TURBULENCE(-1|0|1) DURATION_S
 * The derivative calls alone, at steps where no explicit integrator is stable (the
 * implicit integrators' 10-20 ms): the example's model at its static equilibrium, every
 * free node moved along a prescribed swing (up to ~1 m/s, as a turbulent run's nodes), and
 * per step of DT_S sim_derivative at the stage times of a 2-stage Rosenbrock method (t,
 * t + dt) or of RK4 (t, t + dt/2 twice, t + dt), the gust cache's window set to the step
 * as sim/run.c does. TURBULENCE 0 sets d->steady_air (the same model without the gust
 * call): the difference is the turbulence's cost per derivative call. TURBULENCE -1 makes
 * no call (the prescribed motion's own cost, to subtract).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "sim/gust.h"
#include "sim/model.h"
#include "sim/statics.h"
#include "tests/support.h"

static int calls(int argc, char **argv) {
  if (argc != 6) {
    fprintf(stderr, "usage: bench_turb calls DT_S STAGES(2|4) TURBULENCE(-1|0|1) DURATION_S\n");
    return 2;
  }
  const double dt = atof(argv[2]), duration = atof(argv[5]);
  const int stages = atoi(argv[3]), turb = atoi(argv[4]);
  cJSON *doc = support_load_json("api/examples/lar-spherical-turbulent.json");
  api_scenario *sc = support_parse_doc(doc);
  cJSON_Delete(doc);
  sim_model *m = NULL;
  sim_error err;
  if (sim_model_create(&sc->system, &m, &err) || !m->gust) {
    fprintf(stderr, "model: %s\n", err.message);
    return 1;
  }
  sim_data *d = sim_data_create(m);
  if (sim_statics_relax(m, d, &sc->relax, NULL, &err)) {
    fprintf(stderr, "statics: %s\n", err.message);
    return 1;
  }
  const int nf = m->n_free, ns = m->n_state;
  double *y0 = malloc(sizeof(double) * (size_t)ns), *y = malloc(sizeof(double) * (size_t)ns);
  double *dy = malloc(sizeof(double) * (size_t)ns);
  memcpy(y0, d->y, sizeof(double) * (size_t)ns);
  memcpy(y, y0, sizeof(double) * (size_t)ns);
  memset(dy, 0, sizeof(double) * (size_t)ns);
  d->steady_air = !turb;
  sim_gust_cache_reset(d->gust_cache);
  sim_gust_cache_set_step(m->gust, d->gust_cache, dt);
  const double h4[4] = {0.0, 0.5, 0.5, 1.0}, h2[2] = {0.0, 1.0};
  const double *h = stages == 4 ? h4 : h2;
  const long steps = (long)llround(duration / dt);
  double check = 0.0;
  for (long k = 0; k < steps; k++)
    for (int s = 0; s < (stages == 4 ? 4 : 2); s++) {
      const double t = 10.0 + (k + h[s]) * dt;
      for (int n = 0; n < nf; n++) { /* swing: 0.4 m along, 0.2 m across, 0.1 m up */
        const double a = 0.9 * t + 0.7 * n;
        y[3 * n] = y0[3 * n] + 0.4 * sin(2.0 * a);
        y[3 * n + 1] = y0[3 * n + 1] + 0.2 * cos(1.3 * a);
        y[3 * n + 2] = y0[3 * n + 2] + 0.1 * sin(2.9 * a);
        y[3 * nf + 3 * n] = 0.72 * cos(2.0 * a);
        y[3 * nf + 3 * n + 1] = -0.234 * sin(1.3 * a);
        y[3 * nf + 3 * n + 2] = 0.261 * cos(2.9 * a);
      }
      if (turb >= 0) sim_derivative(m, d, t, y, dy);
      check += dy[3 * nf] + y[0];
    }
  printf("dt %.6g s, %d stages, %ld steps, nodes %d, wind step %.4g ms, check %.6g\n", dt, stages,
         steps, m->n_nodes, 1e3 * sim_gust_wind_dt(m->gust), check);
  free(y0);
  free(y);
  free(dy);
  sim_data_free(d);
  sim_model_free(m);
  api_scenario_free(sc);
  return 0;
}

int main(int argc, char **argv) {
  if (argc > 1 && strcmp(argv[1], "calls") == 0) return calls(argc, argv);
  if (argc != 4) {
    fprintf(stderr, "usage: bench_turb DT_S|auto TURBULENCE(0|1) DURATION_S\n");
    return 2;
  }
  cJSON *doc = support_load_json("api/examples/lar-spherical-turbulent.json");
  cJSON *sim = cJSON_GetObjectItemCaseSensitive(doc, "simulation");
  cJSON_ReplaceItemInObjectCaseSensitive(sim, "duration_s", cJSON_CreateNumber(atof(argv[3])));
  cJSON_DeleteItemFromObjectCaseSensitive(sim, "dt_s");
  if (strcmp(argv[1], "auto") == 0)
    cJSON_AddStringToObject(sim, "dt_s", "auto");
  else
    cJSON_AddNumberToObject(sim, "dt_s", atof(argv[1]));
  if (atoi(argv[2]) == 0)
    cJSON_DeleteItemFromObjectCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(doc, "environment"),
                                         "wind"),
        "turbulence");
  api_scenario *sc = support_parse_doc(doc);
  cJSON_Delete(doc);
  cJSON *sum = NULL;
  sim_error err;
  int rc = api_run(sc, NULL, &sum, &err);
  if (rc) {
    fprintf(stderr, "run failed: %s: %s\n", err.where, err.message);
    return 1;
  }
  const cJSON *run = cJSON_GetObjectItemCaseSensitive(sum, "run");
  const cJSON *dt = cJSON_GetObjectItemCaseSensitive(run, "dt_s");
  printf("dt %.6g s\n", cJSON_IsNumber(dt) ? dt->valuedouble : -1.0);
  cJSON_Delete(sum);
  api_scenario_free(sc);
  return 0;
}
