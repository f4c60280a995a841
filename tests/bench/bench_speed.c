/* tests/bench/bench_speed.c - `make bench`: the automatic step against RK4 1 ms (issue 15).
 *
 * api/examples/lar-spherical-turbulent.json (seed 000's LAR, spherical aerostat, von Karman
 * turbulence at U_g = 10 m/s, winch control) for 600 s, trajectories off (no sink), at
 * dt_s 0.001 and at dt_s "auto", interleaved, 3 repetitions each; prints the load, wall min
 * and median, the real-time factors, their ratio, and E_max, P_max and the leash tension std
 * of the automatic run relative to the 1 ms run (targets: >= 1000x real time; within 1%, 3%,
 * 2%). Then the cost of the turbulence at the automatic step and at 1 ms, and with ros2 at its
 * automatic step and at 20 ms: the same scenario without turbulence, interleaved (target:
 * <= +15% at any dt; 5 rounds at RK4 auto, 7 for ros2, 3 at 1 ms; tests/bench/bench_turb.c
 * wall runs all four steps in one invocation).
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

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void load(void) {
  printf("load: %s\n", support_loadavg());
}

#define REPS_MAX 7
typedef struct result {
  double wall[REPS_MAX], e_max, p_max, t_std, dt;
  int n; /* repetitions run */
} result;

/* The example for duration (0: 600 s) at dt (<= 0: "auto"), with or without turbulence, the
 * integrator and the tethers' element count (0: as is): support_lar_turbulent. */
static api_scenario *scenario_with(double dt, int turbulence, const char *integrator,
                                   int tether_elements, double duration) {
  return support_lar_turbulent(dt, turbulence, integrator, tether_elements,
                               duration > 0.0 ? duration : 600.0);
}

static api_scenario *scenario(double dt, int turbulence) {
  return scenario_with(dt, turbulence, NULL, 0, 0.0);
}

static double num(const cJSON *o, const char *a, const char *b) {
  const cJSON *x = cJSON_GetObjectItemCaseSensitive(o, a);
  if (b) x = cJSON_GetObjectItemCaseSensitive(x, b);
  return cJSON_IsNumber(x) ? x->valuedouble : NAN;
}

static void run(api_scenario *sc, result *r, int rep) {
  cJSON *sum = NULL;
  sim_error err;
  double t0 = now();
  int rc = api_run(sc, NULL, &sum, &err);
  r->wall[rep] = now() - t0;
  if (rc) {
    printf("run failed: %s: %s\n", err.where, err.message);
    exit(1);
  }
  r->e_max = num(cJSON_GetObjectItemCaseSensitive(sum, "control"), "E_max_m", NULL);
  r->p_max = num(cJSON_GetObjectItemCaseSensitive(sum, "control"), "P_max_W", NULL);
  r->t_std = num(cJSON_GetObjectItemCaseSensitive(sum, "channels"), "leash.tension_b", "std");
  r->dt = num(sum, "run", "dt_s");
  cJSON_Delete(sum);
}

static double wmed(const result *r) {
  double w[REPS_MAX];
  memcpy(w, r->wall, sizeof(double) * (size_t)r->n);
  return support_median(w, r->n);
}
static double wmin(const result *r) {
  double m = r->wall[0];
  for (int i = 1; i < r->n; i++)
    m = fmin(m, r->wall[i]);
  return m;
}

/* reps rounds of a then b (interleaved; reps <= REPS_MAX) */
static void pair(const char *what, api_scenario *a, api_scenario *b, result *ra, result *rb,
                 int reps) {
  load();
  for (int rep = 0; rep < reps; rep++) {
    run(a, ra, rep);
    run(b, rb, rep);
  }
  ra->n = rb->n = reps;
  load();
  printf("%s\n", what);
}

int main(void) {
  result r1, ra, rn;
  api_scenario *s1 = scenario(1e-3, 1), *sa = scenario(0.0, 1), *sn = scenario(0.0, 0);
  pair("LAR spherical turbulent, 600 s, trajectories off: RK4 1 ms vs dt auto (interleaved x3)", s1,
       sa, &r1, &ra, 3);
  printf("  1 ms : wall min %.3f s median %.3f s, real time x%.0f (best)\n", wmin(&r1), wmed(&r1),
         600.0 / wmin(&r1));
  printf("  auto : dt %.4g s, wall min %.3f s median %.3f s, real time x%.0f (best), x%.0f "
         "(median)\n",
         ra.dt, wmin(&ra), wmed(&ra), 600.0 / wmin(&ra), 600.0 / wmed(&ra));
  printf("  speed-up auto / 1 ms: %.2f (min), %.2f (median)\n", wmin(&r1) / wmin(&ra),
         wmed(&r1) / wmed(&ra));
  printf("  auto vs 1 ms: E_max %+.3f%% (%.5g m), P_max %+.3f%% (%.5g W), leash tension std "
         "%+.3f%% (%.5g N)\n",
         100.0 * (ra.e_max / r1.e_max - 1.0), ra.e_max, 100.0 * (ra.p_max / r1.p_max - 1.0),
         ra.p_max, 100.0 * (ra.t_std / r1.t_std - 1.0), ra.t_std);
  result rt;
  pair("turbulence cost at dt auto: with vs without (interleaved x5)", sa, sn, &rt, &rn, 5);
  printf("  with %.3f s, without %.3f s (min): turbulence +%.1f%% (min), +%.1f%% (median)\n",
         wmin(&rt), wmin(&rn), 100.0 * (wmin(&rt) / wmin(&rn) - 1.0),
         100.0 * (wmed(&rt) / wmed(&rn) - 1.0));
  api_scenario *s1n = scenario(1e-3, 0);
  result r1t, r1n;
  pair("turbulence cost at dt 1 ms: with vs without (interleaved x3)", s1, s1n, &r1t, &r1n, 3);
  printf("  with %.3f s, without %.3f s (min): turbulence +%.1f%% (min), +%.1f%% (median)\n",
         wmin(&r1t), wmin(&r1n), 100.0 * (wmin(&r1t) / wmin(&r1n) - 1.0),
         100.0 * (wmed(&r1t) / wmed(&r1n) - 1.0));
  api_scenario_free(s1n);
  /* the linearly implicit integrator (sim/implicit.h) at its automatic step and at 20 ms */
  result r2, r20;
  api_scenario *s2 = scenario_with(0.0, 1, "ros2", 0, 0.0),
               *s20 = scenario_with(0.02, 1, "ros2", 0, 0.0);
  pair("LAR spherical turbulent, 600 s, trajectories off: ros2 auto vs ros2 20 ms (interleaved x5)",
       s2, s20, &r2, &r20, 5);
  const result *rr[2] = {&r2, &r20};
  for (int i = 0; i < 2; i++) {
    const result *r = rr[i];
    printf("  ros2 %s: dt %.4g s, wall min %.3f s median %.3f s, real time x%.0f (best), x%.0f "
           "(median); vs RK4 1 ms: speed-up %.2f (min), E_max %+.3f%%, P_max %+.3f%%, leash "
           "tension std %+.3f%%\n",
           i ? "20 ms" : "auto ", r->dt, wmin(r), wmed(r), 600.0 / wmin(r), 600.0 / wmed(r),
           wmin(&r1) / wmin(r), 100.0 * (r->e_max / r1.e_max - 1.0),
           100.0 * (r->p_max / r1.p_max - 1.0), 100.0 * (r->t_std / r1.t_std - 1.0));
  }
  printf("  ros2 auto / RK4 auto: speed-up %.2f (min), %.2f (median) (target: >= 1000x real time "
         "at the automatic step)\n",
         wmin(&ra) / wmin(&r2), wmed(&ra) / wmed(&r2));
  /* the turbulence's cost at the implicit integrator's steps (the same scenarios without it) */
  api_scenario *s2n = scenario_with(0.0, 0, "ros2", 0, 0.0),
               *s20n = scenario_with(0.02, 0, "ros2", 0, 0.0);
  const char *what2[2] = {"turbulence cost at ros2 auto: with vs without (interleaved x7)",
                          "turbulence cost at ros2 20 ms: with vs without (interleaved x7)"};
  api_scenario *sw2[2] = {s2, s20}, *sn2[2] = {s2n, s20n};
  for (int i = 0; i < 2; i++) {
    result rw, rno;
    pair(what2[i], sw2[i], sn2[i], &rw, &rno, 7);
    printf("  with %.3f s, without %.3f s (min): turbulence %+.1f%% (min), %+.1f%% (median)\n",
           wmin(&rw), wmin(&rno), 100.0 * (wmin(&rw) / wmin(&rno) - 1.0),
           100.0 * (wmed(&rw) / wmed(&rno) - 1.0));
  }
  api_scenario_free(s2n);
  api_scenario_free(s20n);
  api_scenario_free(s2);
  api_scenario_free(s20);
  /* fine tethers: 80 elements each (issue 15 item 7: >= 3x faster than RK4 at equal accuracy,
     E_max within 1% of RK4 1 ms): RK4 at its automatic step against ros2 at its automatic step
     and at 20 ms */
  result f4, f2, f20, f1;
  api_scenario *sf4 = scenario_with(0.0, 1, "rk4", 80, 120.0),
               *sf2 = scenario_with(0.0, 1, "ros2", 80, 120.0),
               *sf20 = scenario_with(0.02, 1, "ros2", 80, 120.0),
               *sf1 = scenario_with(1e-3, 1, "rk4", 80, 120.0);
  pair("LAR turbulent with 80 elements per tether, 120 s: RK4 auto vs ros2 auto (interleaved x3)",
       sf4, sf2, &f4, &f2, 3);
  pair("  ... and ros2 20 ms vs RK4 auto (interleaved x3)", sf20, sf4, &f20, &f4, 3);
  run(sf1, &f1, 0);
  f1.n = 1;
  printf("  RK4 auto: dt %.4g s, wall min %.3f s median %.3f s; ros2 auto: dt %.4g s, wall min "
         "%.3f s median %.3f s; ros2 20 ms: wall min %.3f s median %.3f s\n",
         f4.dt, wmin(&f4), wmed(&f4), f2.dt, wmin(&f2), wmed(&f2), wmin(&f20), wmed(&f20));
  printf("  speed-up over RK4 auto: ros2 auto %.2f (min) %.2f (median), ros2 20 ms %.2f (min) %.2f "
         "(median)\n",
         wmin(&f4) / wmin(&f2), wmed(&f4) / wmed(&f2), wmin(&f4) / wmin(&f20),
         wmed(&f4) / wmed(&f20));
  printf("  vs RK4 1 ms (%.3f s): E_max RK4 auto %+.3f%%, ros2 auto %+.3f%%, ros2 20 ms %+.3f%%; "
         "P_max %+.3f%%, %+.3f%%, %+.3f%%\n",
         f1.wall[0], 100.0 * (f4.e_max / f1.e_max - 1.0), 100.0 * (f2.e_max / f1.e_max - 1.0),
         100.0 * (f20.e_max / f1.e_max - 1.0), 100.0 * (f4.p_max / f1.p_max - 1.0),
         100.0 * (f2.p_max / f1.p_max - 1.0), 100.0 * (f20.p_max / f1.p_max - 1.0));
  api_scenario_free(sf20);
  api_scenario_free(sf4);
  api_scenario_free(sf2);
  api_scenario_free(sf1);
  api_scenario_free(s1);
  api_scenario_free(sa);
  api_scenario_free(sn);
  return 0;
}
