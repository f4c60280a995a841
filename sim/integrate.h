/* sim/integrate.h - fixed-step integrators as named variants (after GSL's step types).
 *
 * DESIGN
 * Each integrator is a const table entry; a scenario names one. A step advances
 * d->t and d->y by dt using only the stage buffers in sim_data (no allocation).
 *   rk4                 classic 4th-order Runge-Kutta (the papers' choice, 000 §II.F)
 *   euler               explicit Euler, y += dt f(y) (seed 002's choice; 1st order,
 *                       unstable for undamped oscillation at any dt: use with care)
 *   semi_implicit_euler velocities first, then positions with the new velocities
 *                       (symplectic, 1st order, one evaluation per step)
 *   ros2                linearly implicit 2nd-order Rosenbrock (W-) method, the tethers'
 *                       elasticity implicit (sim/implicit.h): steps far above the explicit
 *                       methods' limit; two evaluations and one factorisation per step
 */
#ifndef SIM_INTEGRATE_H
#define SIM_INTEGRATE_H

#include "sim/system.h"

typedef struct sim_integrator_type {
  const char *name;
  int order;              /* global order of accuracy (-) */
  int evals_per_step;     /* derivative evaluations per step (-) */
  double stability_scale; /* multiplies the model's RK4 dt_stable for this method (-) */
  int (*step)(const sim_model *m, sim_data *d, double dt);
  int implicit; /* 1: the tethers' elasticity is implicit (sim/implicit.h): the guard and the
                   automatic step look at the rest of the system only (sim/stepguard.h) */
} sim_integrator_type;

extern const sim_integrator_type sim_integrator_rk4;
extern const sim_integrator_type sim_integrator_euler;
extern const sim_integrator_type sim_integrator_semi_implicit_euler;
extern const sim_integrator_type sim_integrator_ros2; /* sim/implicit.h */

/* NULL-terminated list of all integrators. */
extern const sim_integrator_type *const sim_integrators[];

/* Looks an integrator up by name; NULL when unknown. */
const sim_integrator_type *sim_integrator_find(const char *name);

#endif
