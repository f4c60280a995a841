/* tests/bench/bench_turb.c - one run of the LAR spherical turbulent example for instruction
 * counts (tools/bench_turb.sh runs it under callgrind or `perf stat`).
 *
 * usage: bench_turb DT_S|auto TURBULENCE(0|1) DURATION_S
 * api/examples/lar-spherical-turbulent.json with simulation.dt_s and duration_s replaced
 * and, with TURBULENCE 0, the turbulence removed; trajectories off (no sink). Two
 * durations give the cost per simulated second free of the set-up (statics, tables).
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "tests/support.h"

int main(int argc, char **argv) {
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
