/* sim/break.h - tether breaks and what follows them: the element removed, free flight, the
 * ground under the falling parts.
 *
 * DESIGN
 * A line can break when it has a breaking load (sim_line_def.breaking_load_N, else its
 * material's) or a scheduled break (sim_system_def.events). The model then is "breakable"
 * (m->breakable): only such models pay for the checks below, so every other run computes
 * exactly what it did before (bit for bit).
 *   - After every step sim_run calls sim_break_check: scheduled breaks whose time has come,
 *     and every element of an intact breakable line whose axial force N exceeds the line's
 *     breaking load. The tensions of the step's last derivative evaluation (RK4: its fourth
 *     stage, at t + dt) pre-select the candidates (N > SIM_BREAK_PREFILTER x load); the
 *     outputs are then evaluated at the state at t + dt and an element breaks when its
 *     exact N there exceeds the load.
 *   - A break removes the element: its stiffness EA, damping C_v and drag factor become
 *     0 (in d->elements and the kernel's arrays), so it passes no force between its two end
 *     nodes. Its mass stays lumped half at each end, and every node keeps its position and
 *     velocity: momentum is unchanged by the break (tests/test_break.c). The two parts fly
 *     free; a body whose last line broke is a free body and its channels go on.
 *   - A line breaks at most once (one gap; the renderer draws the line in two parts): once
 *     broken, its remaining elements are not checked, and the scenario allows one scheduled
 *     break per line.
 *   - Each break is recorded in d->breaks (time, line, element, tension, cause) for the
 *     run's events; the channel "<line>.broken_element" (sim/run.h) is the broken element
 *     (1 from end a) or 0.
 * Ground (breakable models only, m->ground): a falling tether part lands. Every free node
 * below the ground plane z = 0 gets a penalty force per unit of its mass (real + added,
 * 1/inv_mass), critically damped, and a regularised Coulomb friction:
 *   F_z = m (w_g^2 (-z) - 2 zeta_g w_g v_z), at least 0
 *   F_h = -mu_g F_z v_h / sqrt(|v_h|^2 + v_eps^2)
 * with w_g = SIM_GROUND_OMEGA, zeta_g = 1, mu_g = SIM_GROUND_MU, v_eps = SIM_GROUND_VEPS (a
 * resting node sinks g / w_g^2 = 2.5 cm). A rigid body touches with its node O only.
 * No allocation: the flags and records are sized with the data (sim/model.h).
 */
#ifndef SIM_BREAK_H
#define SIM_BREAK_H

#include "sim/model.h"

#define SIM_BREAK_PREFILTER 0.98 /* stage tension / load above which the exact check runs (-) */
#define SIM_GROUND_OMEGA    20.0 /* ground contact stiffness per unit mass, sqrt (rad/s) */
#define SIM_GROUND_ZETA     1.0  /* its damping ratio (-) */
#define SIM_GROUND_MU       0.5  /* friction coefficient on the ground (-) */
#define SIM_GROUND_VEPS     0.05 /* friction regularisation speed (m/s) */

/* The breaking load of line l of a definition (N): the line's, else its material's; 0 =
 * unbreakable. */
double sim_line_breaking_load(const sim_line_def *l);

/* Breaks due at d->t (scheduled, or a tension above the load) applied; the outputs are then
 * those of d's state with the new topology. Returns the number of new breaks (0 when none:
 * d is then untouched except for the outputs when a candidate was checked). */
int sim_break_check(const sim_model *m, sim_data *d, double dt);

/* Removes element k (of line l) now, recording tension_N (N) and the cause (1 scheduled, 0
 * load). Returns 0, or SIM_EINVAL when the line is already broken or k is out of range. */
int sim_break_element(const sim_model *m, sim_data *d, int k, double tension_N, int scheduled);

/* Every element intact again, nothing recorded (sim_data_rewind). */
void sim_break_reset(const sim_model *m, sim_data *d);

/* Adds the ground's forces to d->force (sim_derivative, when m->ground). */
void sim_ground_forces(const sim_model *m, sim_data *d);

/* 1 when element k is removed. */
static inline int sim_element_broken(const sim_data *d, int k) {
  return d->n_breaks > 0 && d->elem_broken[k];
}

#endif
