/* sim/stepguard.h - the highest frequency of the linearised system: automatic time step and the
 * bounded-instability guard.
 *
 * DESIGN
 * An explicit integrator is unstable for a mode whose omega dt exceeds its stability bound
 * (RK4: 2 sqrt(2) on the imaginary axis). In a tether the fastest mode is an axial one of the
 * shortest elements; tension-only elements clip its growth, so above the limit a run can stay
 * bounded and finish with garbage (issue 15). Both the automatic step and the guard use one
 * estimate of omega_max, by power iteration on the stiffness at the current state:
 *   A = -d(acc)/d(pos)  (3 n_free x 3 n_free, free node positions, velocities held),
 *   A v by a forward difference of sim_derivative: A v = -(acc(x + eps v) - acc(x)) / eps,
 *   iterated in mass-weighted coordinates w = M^1/2 v, B = M^1/2 A M^-1/2 (symmetric for the
 *   elastic forces), Rayleigh quotient omega^2 = w.Bw / w.w (a lower bound that converges to
 *   omega_max^2 as (omega_2/omega_max)^2k).
 * The first estimate starts from the alternating (Nyquist) pattern along every line, which is
 * close to the top axial mode, and iterates SIM_OMEGA_ITER_FIRST times; later estimates warm
 * start from the last vector with a few iterations. The evaluations run with the mean wind
 * only (d->steady_air) and perturb positions by 1e-6 of the shortest element, so they leave the
 * run's gust cache and state untouched; afterwards the caller re-evaluates d at its state.
 * For the linearly implicit integrator (ros2, sim/implicit.h) the same iteration runs on the
 * residual A - M^-1 K_W, K_W the tether stiffness its matrix holds: what is left to its explicit
 * part (air loads' position dependence, rigid bodies' couplings it approximates), bounded by
 * omega dt <= 0.5 (with A = 0 ros2 is Heun's method, whose amplification on the imaginary axis
 * is 1 + (omega dt)^4/8: 0.8% per step at 0.5, which the air's damping must beat).
 * Line attribution: the line that holds the largest share of the mode's strain energy
 * sum_e EA/l_u ((v_b - v_a).q)^2. No allocation after sim_omega_create.
 */
#ifndef SIM_STEPGUARD_H
#define SIM_STEPGUARD_H

#include "sim/model.h"

#define SIM_OMEGA_ITER_FIRST 40 /* power iterations of a first estimate (-) */
#define SIM_OMEGA_ITER_WARM  4  /* power iterations of a warm-started re-estimate (-) */

typedef struct sim_omega {
  int n3;          /* 3 n_free */
  int started;     /* 0 until the first estimate */
  double *w;       /* current vector, mass-weighted coordinates (3 n_free) */
  double *v;       /* M^-1/2 w (3 n_free) */
  double *y1;      /* perturbed state (n_state) */
  double *f0, *f1; /* derivatives (n_state each) */
  double omega2;   /* last estimate of omega_max^2 (1/s^2) */
  int line;        /* line holding most of the mode's strain energy, -1 if none */
  double *len_ref; /* line lengths at the last automatic step choice (m) (n_lines) */
  int residual;    /* 1: estimate the residual A - M^-1 K_W, what a linearly implicit integrator
                      leaves explicit (K_W the tethers' stiffness it holds, sim/implicit.h) */
  double *kv;      /* K_W v (3 n_free) */
  double *el;      /* K_W's element data at the estimate's state (SIM_IMP_EL x n_elements) */
} sim_omega;

/* Workspace for model m (one allocation); NULL when out of memory. */
sim_omega *sim_omega_create(const sim_model *m);
void sim_omega_free(sim_omega *o);

/* Estimates omega_max (rad/s) of the linearised system at d's state (d->y, line lengths) with
 * n_iter power iterations (0: SIM_OMEGA_ITER_FIRST on the first call, SIM_OMEGA_ITER_WARM
 * after). d's work arrays are left at a perturbed state: re-evaluate (sim_update_outputs)
 * before using them. Sets o->line. */
double sim_omega_estimate(const sim_model *m, sim_data *d, sim_omega *o, int n_iter);

/* The stability bound omega dt of an integrator by name: rk4 2 sqrt(2), semi_implicit_euler
 * 2, ros2 0.5 (of the residual); 0 when it has none for undamped oscillation (euler). */
double sim_omega_dt_limit(const char *integrator_name);

#endif
