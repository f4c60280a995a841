/* tests/bench/bench.c - `make bench`: per-node-step cost of the tether core.
 *
 * (a) one 300 m, 6 mm UHMWPE line (EA 1.0575e6 N, 0.02375 kg/m, Cd 1.2) fixed at
 *     (0,0,0) and (200,0,200) m, in still air, 10/30/100 elements, RK4 at 1 ms
 *     (0.5 ms for 100), 100 s simulated;
 * (b) seed 000's LAR spherical system (3 tethers x 10 + leash x 2), 1000 s at 1 ms,
 *     in a 5 m/s power-law wind.
 * Prints wall time, real-time factor and ns per node-step = wall / (steps x nodes),
 * counting the fixed end nodes. Best of 3 repetitions (the machine is shared).
 * (c)/(b): the 6-DOF streamlined LAR against the point-mass spherical one, both at 1 ms,
 * interleaved over BENCH_REPS (default 5) repetitions of 200 s each: min and median of the
 * per-node-step costs and of their ratio per repetition.
 *
 * usage: bench sixdof b|c DURATION_S - one run of (b) or (c) alone, for callgrind
 * (tools/bench_sixdof.sh: instructions per node-step, load-independent).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sim/integrate.h"
#include "sim/model.h"
#include "sim/statics.h"
#include "tests/models.h"

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double run_k(const char *label, sim_system_def *def, double dt, double duration, int simd,
                    int reps) {
  sim_model *m = NULL;
  sim_error err;
  if (sim_model_create(def, &m, &err)) {
    printf("%s: model error: %s\n", label, err.message);
    return NAN;
  }
  if (simd >= 0) sim_model_set_simd(m, simd);
  sim_data *d = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  long steps = (long)llround(duration / dt);
  double best = INFINITY, zsum = 0.0;
  for (int rep = 0; rep < reps; rep++) {
    sim_data_reset(m, d);
    sim_statics_relax(m, d, &rc, NULL, &err);
    d->y[3 * m->n_free + 1] = 1.0; /* a little motion so nothing is trivially at rest */
    double t0 = now();
    for (long k = 0; k < steps; k++)
      sim_integrator_rk4.step(m, d, dt);
    double w = now() - t0;
    if (w < best) best = w;
    zsum += d->y[2];
  }
  double ns = 1e9 * best / ((double)steps * m->n_nodes);
  printf("%-34s nodes %4d  steps %8ld  wall %7.3f s  real-time x%8.1f  %6.1f ns/node-step"
         "  %4.1fx faster than 720 ns  (check %.3f)\n",
         label, m->n_nodes, steps, best, duration / best, ns, 720.0 / ns, zsum / reps);
  sim_data_free(d);
  sim_model_free(m);
  return ns;
}

static double run(const char *label, sim_system_def *def, double dt, double duration) {
  return run_k(label, def, dt, duration, -1, 3);
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double median(double *v, int n) {
  qsort(v, (size_t)n, sizeof *v, cmp_double);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double min_of(const double *v, int n) {
  double x = v[0];
  for (int i = 1; i < n; i++)
    x = fmin(x, v[i]);
  return x;
}

static void lar(int streamlined, sim_system_def *def) {
  if (streamlined)
    tm_lar_streamlined(def, 5.0);
  else
    tm_lar_spherical(def, 5.0);
}

static void print_load(void) {
  char buf[128] = "?";
  FILE *f = fopen("/proc/loadavg", "r");
  if (f) {
    if (!fgets(buf, sizeof buf, f)) buf[0] = 0;
    fclose(f);
  }
  printf("load (/proc/loadavg): %s", buf);
}

int main(int argc, char **argv) {
  if (argc == 4 && strcmp(argv[1], "sixdof") == 0) { /* one run, for callgrind */
    sim_system_def def;
    lar(strcmp(argv[2], "c") == 0, &def);
    run_k(argv[2][0] == 'c' ? "(c) LAR streamlined 6-DOF" : "(b) LAR spherical", &def, 1e-3,
          atof(argv[3]), -1, 1);
    tm_free(&def);
    return 0;
  }
  printf("aerotether bench: RK4, best of 3; ns/node-step = wall / (steps x nodes incl. fixed)\n");
  print_load();
  const int ne[3] = {10, 30, 100};
  for (int i = 0; i < 3; i++) {
    sim_system_def def;
    tm_bench_line(&def, ne[i], 0.0);
    char label[64];
    double dt = ne[i] == 100 ? 5e-4 : 1e-3;
    snprintf(label, sizeof label, "(a) line %3d elements, dt %.1f ms", ne[i], dt * 1e3);
    run(label, &def, dt, 100.0);
    tm_free(&def);
  }
  {
    const char *env = getenv("BENCH_REPS");
    int reps = env ? atoi(env) : 5;
    if (reps < 1 || reps > 50) reps = 5;
    double nb[50], nc[50], r[50];
    for (int i = 0; i < reps; i++) {
      sim_system_def def;
      char label[64];
      lar(0, &def);
      snprintf(label, sizeof label, "(b) LAR spherical, 200 s, rep %d", i + 1);
      nb[i] = run_k(label, &def, 1e-3, 200.0, -1, 1);
      tm_free(&def);
      lar(1, &def);
      snprintf(label, sizeof label, "(c) LAR streamlined 6-DOF, rep %d", i + 1);
      nc[i] = run_k(label, &def, 1e-3, 200.0, -1, 1);
      tm_free(&def);
      r[i] = nc[i] / nb[i];
    }
    double bmin = min_of(nb, reps), cmin = min_of(nc, reps), rmin = min_of(r, reps);
    double bmed = median(nb, reps), cmed = median(nc, reps), rmed = median(r, reps);
    printf("(b) spherical ns/node-step: min %.1f median %.1f; (c) streamlined: min %.1f median "
           "%.1f\n",
           bmin, bmed, cmin, cmed);
    printf("(c)/(b) streamlined / spherical cost per node-step, %d interleaved repetitions: "
           "min/min %.3f, per-repetition ratio min %.3f median %.3f (issue 15 goal <= 1.15)\n",
           reps, cmin / bmin, rmin, rmed);
    print_load();
  }
  {
    /* the element kernel: scalar against AVX2 (sim/line.h), interleaved, same invocation */
    char l0[64], l1[64];
    double sc[3], ve[3];
    for (int i = 0; i < 3; i++) {
      sim_system_def def;
      tm_bench_line(&def, 30, 0.0);
      snprintf(l0, sizeof l0, "(d) line 30, scalar kernel, rep %d", i + 1);
      sc[i] = run_k(l0, &def, 1e-3, 30.0, 0, 3);
      snprintf(l1, sizeof l1, "(d) line 30, AVX2 kernel,   rep %d", i + 1);
      ve[i] = run_k(l1, &def, 1e-3, 30.0, 1, 3);
      tm_free(&def);
    }
    double bs = fmin(sc[0], fmin(sc[1], sc[2])), bv = fmin(ve[0], fmin(ve[1], ve[2]));
    printf("(d) scalar / AVX2 cost per node-step: %.2f (best of 3 each; 1.00 when the CPU has no "
           "AVX2)\n",
           bs / bv);
  }
  print_load();
  printf("target (issue): <= 90 ns/node-step for (a) at 10 elements; 720 ns is the best open\n"
         "lumped-mass code measured on this machine class (MoorDyn-C, per the issue)\n");
  return 0;
}
