#include "sim/integrate.h"

#include <string.h>

#include "sim/implicit.h"

/* The stage updates are elementwise (no reassociation): the AVX2 clone (chosen at load time
 * when the CPU has it) gives the same numbers as the default one. */
#if defined(__x86_64__) && !defined(SIM_NO_AVX2)
__attribute__((target_clones("avx2", "default")))
#endif
static int
step_rk4(const sim_model *m, sim_data *d, double dt) {
  const int n = m->n_state;
  double *y = d->y, *k1 = d->k[0], *k2 = d->k[1], *k3 = d->k[2], *k4 = d->k[3], *yt = d->ytmp;
  const double t = d->t, h2 = 0.5 * dt;
  sim_derivative(m, d, t, y, k1);
  for (int i = 0; i < n; i++)
    yt[i] = y[i] + h2 * k1[i];
  sim_derivative(m, d, t + h2, yt, k2);
  for (int i = 0; i < n; i++)
    yt[i] = y[i] + h2 * k2[i];
  sim_derivative(m, d, t + h2, yt, k3);
  for (int i = 0; i < n; i++)
    yt[i] = y[i] + dt * k3[i];
  sim_derivative(m, d, t + dt, yt, k4);
  const double h6 = dt / 6.0;
  for (int i = 0; i < n; i++)
    y[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
  d->t = t + dt;
  return 0;
}

static int step_euler(const sim_model *m, sim_data *d, double dt) {
  const int n = m->n_state;
  double *y = d->y, *k1 = d->k[0];
  sim_derivative(m, d, d->t, y, k1);
  for (int i = 0; i < n; i++)
    y[i] += dt * k1[i];
  d->t += dt;
  return 0;
}

static int step_semi_implicit_euler(const sim_model *m, sim_data *d, double dt) {
  const int n3 = 3 * m->n_free;
  double *y = d->y, *k1 = d->k[0];
  sim_derivative(m, d, d->t, y, k1);
  for (int i = 0; i < n3; i++)
    y[n3 + i] += dt * k1[n3 + i];
  for (int i = 0; i < n3; i++)
    y[i] += dt * y[n3 + i];
  for (int i = 2 * n3; i < m->n_state; i++)
    y[i] += dt * k1[i]; /* rigid attitudes, rates */
  d->t += dt;
  return 0;
}

const sim_integrator_type sim_integrator_rk4 = {"rk4", 4, 4, 1.0, step_rk4, 0};
const sim_integrator_type sim_integrator_euler = {"euler", 1, 1, 0.0, step_euler, 0};
const sim_integrator_type sim_integrator_semi_implicit_euler = {"semi_implicit_euler",    1, 1, 0.8,
                                                                step_semi_implicit_euler, 0};

const sim_integrator_type sim_integrator_ros2 = {"ros2", 2, 2, 0.0, sim_implicit_step_ros2, 1};

const sim_integrator_type *const sim_integrators[] = {&sim_integrator_rk4, &sim_integrator_euler,
                                                      &sim_integrator_semi_implicit_euler,
                                                      &sim_integrator_ros2, NULL};

const sim_integrator_type *sim_integrator_find(const char *name) {
  for (int i = 0; sim_integrators[i]; i++)
    if (strcmp(sim_integrators[i]->name, name) == 0) return sim_integrators[i];
  return NULL;
}
