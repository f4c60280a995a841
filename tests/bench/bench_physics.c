/* tests/bench/bench_physics.c - `make bench`: the cost of issue 20's physics.
 *
 * The ballonet (sim/ballonet.h) on the TCOM example: api/examples/tcom365-thunderstorm.json
 * against api/examples/tcom365-ballonet.json (the same with the ballonet air moving), 200 s at
 * the examples' dt_s = 1 ms, trajectories off (no sink), interleaved, 5 repetitions each;
 * prints the load, wall min and median and their ratios (target: the ballonet <= +5%). Then a
 * line that can break (a breaking load on the tether that it never reaches: the per-step check
 * and the ground) against none, the same way.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cjson/cJSON.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "tests/support.h"

#define REPS 5

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static api_scenario *scenario(const char *path, int breakable) {
  cJSON *doc = support_load_json(path);
  cJSON *sim = cJSON_GetObjectItemCaseSensitive(doc, "simulation");
  cJSON_ReplaceItemInObjectCaseSensitive(sim, "duration_s", cJSON_CreateNumber(200));
  if (breakable) {
    cJSON *l0 = cJSON_GetArrayItem(cJSON_GetObjectItemCaseSensitive(doc, "lines"), 0);
    cJSON_AddNumberToObject(l0, "breaking_load_N", 1e9);
  }
  api_scenario *sc = support_parse_doc(doc);
  cJSON_Delete(doc);
  return sc;
}

static double run(const api_scenario *sc) {
  cJSON *sum = NULL;
  sim_error err;
  double t0 = now();
  if (api_run(sc, NULL, &sum, &err) != 0) {
    fprintf(stderr, "run failed: %s: %s\n", err.where, err.message);
    exit(1);
  }
  double w = now() - t0;
  cJSON_Delete(sum);
  return w;
}

static void pair(const char *what, const api_scenario *a, const api_scenario *b) {
  double wa[REPS], wb[REPS];
  for (int i = 0; i < REPS; i++) {
    wa[i] = run(a);
    wb[i] = run(b);
  }
  support_sort(wa, REPS);
  support_sort(wb, REPS);
  printf("%s: without %.3f s min, %.3f s median; with %.3f s min, %.3f s median; ratio min "
         "%.4f, median %.4f\n",
         what, wa[0], wa[REPS / 2], wb[0], wb[REPS / 2], wb[0] / wa[0],
         wb[REPS / 2] / wa[REPS / 2]);
}

int main(void) {
  printf("load: %s\n", support_loadavg());
  api_scenario *off = scenario("api/examples/tcom365-thunderstorm.json", 0);
  api_scenario *on = scenario("api/examples/tcom365-ballonet.json", 0);
  pair("ballonet, TCOM 365 in the storm, 200 s at 1 ms", off, on);
  api_scenario *brk = scenario("api/examples/tcom365-thunderstorm.json", 1);
  pair("a breakable tether (never breaking), TCOM 365, 200 s at 1 ms", off, brk);
  printf("load: %s\n", support_loadavg());
  api_scenario_free(off);
  api_scenario_free(on);
  api_scenario_free(brk);
  return 0;
}
