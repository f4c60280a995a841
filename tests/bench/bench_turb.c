/* tests/bench/bench_turb.c - one run of the LAR spherical turbulent example for instruction
 * counts (tools/bench_turb.sh runs it under callgrind or `perf stat`).
 *
 * usage: bench_turb DT_S|auto TURBULENCE(0|1) DURATION_S [INTEGRATOR]
 * api/examples/lar-spherical-turbulent.json with simulation.dt_s and duration_s (and the
 * integrator, e.g. ros2 at 10-20 ms) replaced and, with TURBULENCE 0, the turbulence removed;
 * trajectories off (no sink). Two durations give the cost per simulated second free of the set-up
 * (statics, tables).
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
 *
 * usage: bench_turb wall REPS DURATION_S DT_S|auto[:INTEGRATOR]...
 * Wall clock, in this one invocation: REPS rounds, each running every step given (e.g.
 * 0.001 auto 0.01:ros2 0.02:ros2) with and without the turbulence (the order of the pair
 * alternating between rounds); per step the min and median of each and of the per-pair
 * ratio, in wall time and in the thread's CPU time (less disturbed by other processes on a
 * loaded machine), the load before and after.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cjson/cJSON.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "sim/gust.h"
#include "sim/model.h"
#include "sim/statics.h"
#include "tests/support.h"

/* The example at step dt ("auto" or seconds) for duration (s), with or without the turbulence,
 * with its integrator or the one named (NULL: the example's, RK4). */
static api_scenario *scenario(const char *dt, int turb, double duration, const char *integrator) {
  return support_lar_turbulent(strcmp(dt, "auto") == 0 ? 0.0 : atof(dt), turb, integrator, 0,
                               duration);
}

static int calls(int argc, char **argv) {
  if (argc != 6) {
    fprintf(stderr, "usage: bench_turb calls DT_S STAGES(2|4) TURBULENCE(-1|0|1) DURATION_S\n");
    return 2;
  }
  const double dt = atof(argv[2]), duration = atof(argv[5]);
  const int stages = atoi(argv[3]), turb = atoi(argv[4]);
  api_scenario *sc = scenario("auto", 1, 10.0, NULL);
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

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void min_median(double *v, int n, double *mn, double *med) {
  *med = support_median(v, n);
  *mn = v[0];
}

#define WALL_MAX_REPS  50
#define WALL_MAX_STEPS 8

static double cpu_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One run of the example (trajectories off): its wall and CPU time (s); -1 if it failed. */
static int wall_run(const char *dt, int turb, double duration, const char *integrator, double *w,
                    double *cpu) {
  api_scenario *sc = scenario(dt, turb, duration, integrator);
  cJSON *sum = NULL;
  sim_error err;
  double t0 = now(), c0 = cpu_now();
  int rc = api_run(sc, NULL, &sum, &err);
  *w = now() - t0;
  *cpu = cpu_now() - c0;
  api_scenario_free(sc);
  cJSON_Delete(sum);
  if (rc) fprintf(stderr, "run failed: %s: %s\n", err.where, err.message);
  return rc ? -1 : 0;
}

/* min and median of with / without and of their per-pair ratio, as one line */
static void wall_line(const char *what, double *with, double *without, int reps) {
  double ratio[WALL_MAX_REPS], a, am, b, bm, r, rm;
  for (int i = 0; i < reps; i++)
    ratio[i] = with[i] / without[i];
  min_median(with, reps, &a, &am);
  min_median(without, reps, &b, &bm);
  min_median(ratio, reps, &r, &rm);
  printf("  %s: with %.3f s min %.3f median, without %.3f min %.3f median: turbulence %+.1f%% "
         "(min/min) %+.1f%% (median/median); per-pair %+.1f%% min %+.1f%% median\n",
         what, a, am, b, bm, 100.0 * (a / b - 1.0), 100.0 * (am / bm - 1.0), 100.0 * (r - 1.0),
         100.0 * (rm - 1.0));
}

static int wall(int argc, char **argv) {
  if (argc < 5 || argc - 4 > WALL_MAX_STEPS) {
    fprintf(stderr,
            "usage: bench_turb wall REPS DURATION_S DT_S|auto[:INTEGRATOR]... (at most %d)\n",
            WALL_MAX_STEPS);
    return 2;
  }
  int reps = atoi(argv[2]);
  if (reps < 1 || reps > WALL_MAX_REPS) reps = 5;
  const double duration = atof(argv[3]);
  const int ns = argc - 4;
  char dt[WALL_MAX_STEPS][32];
  const char *integ[WALL_MAX_STEPS];
  static double w[2][WALL_MAX_STEPS][WALL_MAX_REPS], c[2][WALL_MAX_STEPS][WALL_MAX_REPS];
  for (int s = 0; s < ns; s++) {
    snprintf(dt[s], sizeof dt[s], "%s", argv[4 + s]);
    char *colon = strchr(dt[s], ':');
    integ[s] = colon ? argv[4 + s] + (colon - dt[s]) + 1 : NULL;
    if (colon) *colon = 0;
  }
  printf("load (/proc/loadavg) before: %s\n", support_loadavg());
  for (int i = 0; i < reps; i++)
    for (int s = 0; s < ns; s++)
      for (int q = 0; q < 2; q++) {
        const int turb = (q + i) % 2 == 0; /* with first in even rounds, without first in odd */
        if (wall_run(dt[s], turb, duration, integ[s], &w[turb][s][i], &c[turb][s][i])) return 1;
      }
  for (int s = 0; s < ns; s++) {
    printf("LAR turbulent, %s, dt %s, %g s, %d rounds:\n", integ[s] ? integ[s] : "rk4", dt[s],
           duration, reps);
    wall_line("wall", w[1][s], w[0][s], reps);
    wall_line("CPU ", c[1][s], c[0][s], reps);
  }
  printf("load (/proc/loadavg) after: %s\n", support_loadavg());
  return 0;
}

int main(int argc, char **argv) {
  if (argc > 1 && strcmp(argv[1], "calls") == 0) return calls(argc, argv);
  if (argc > 1 && strcmp(argv[1], "wall") == 0) return wall(argc, argv);
  if (argc != 4 && argc != 5) {
    fprintf(stderr, "usage: bench_turb DT_S|auto TURBULENCE(0|1) DURATION_S [INTEGRATOR]\n");
    return 2;
  }
  api_scenario *sc =
      scenario(argv[1], atoi(argv[2]) != 0, atof(argv[3]), argc > 4 ? argv[4] : NULL);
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
