/* tests/bench/bench_instr.c - the line kernel for `make bench-instr` (callgrind).
 *
 * usage: bench_instr N_ELEMENTS STEPS
 * Builds tests/bench/bench.c's line (a): one 300 m, 6 mm UHMWPE line fixed at (0,0,0) and
 * (200,0,200) m, still air, at its relaxed statics, and takes STEPS RK4 steps of 1 ms.
 * tools/bench_instr.sh runs it under callgrind with two step counts; the difference of the
 * instruction counts over the difference of node-steps (nodes incl. the fixed ends) is the
 * kernel's cost per node-step, free of the set-up.
 */
#include <stdio.h>
#include <stdlib.h>

#include "sim/integrate.h"
#include "sim/statics.h"
#include "tests/models.h"

int main(int argc, char **argv) {
  if (argc != 3) {
    fprintf(stderr, "usage: bench_instr N_ELEMENTS STEPS\n");
    return 2;
  }
  int ne = atoi(argv[1]);
  long steps = atol(argv[2]);
  sim_system_def def;
  tm_bench_line(&def, ne, 0.0);
  sim_model *m = NULL;
  sim_error err;
  if (sim_model_create(&def, &m, &err)) {
    fprintf(stderr, "model error: %s\n", err.message);
    return 1;
  }
  sim_data *d = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  sim_statics_relax(m, d, &rc, NULL, &err);
  d->y[3 * m->n_free + 1] = 1.0; /* as bench.c: a little motion */
  for (long k = 0; k < steps; k++)
    sim_integrator_rk4.step(m, d, 1e-3);
  printf("nodes %d z %.6f\n", m->n_nodes, d->y[2]);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
  return 0;
}
