/* sim/implicit.h - the linearly implicit integrator "ros2": tether elasticity implicit, the
 * rest explicit, one block-tridiagonal solve per line and a small dense one for the hubs.
 *
 * DESIGN (docs/model.md §25)
 * ROS2 (Verwer, Spee, Blom and Hundsdorfer 1999, SIAM J. Sci. Comput. 20(4)), a two-stage
 * Rosenbrock method, here with gamma = 1 - 1/sqrt(2) (their 1 + 1/sqrt(2) adds a damping ratio
 * of ~5% to a resolved oscillation at omega h = 0.25, a quarter of its amplitude a cycle;
 * docs/model.md §25):
 *   W k1 = f(t, y)
 *   W k2 = f(t + h, y + h k1) - 2 k1
 *   y(t + h) = y + 3/2 h k1 + 1/2 h k2,        W = I - gamma h A
 * It is second order for ANY matrix A (a W-method), and L-stable when A is the Jacobian
 * (gamma = 1 +- 1/sqrt(2)).
 * A here holds the part of the Jacobian that makes the tethers stiff: for every taut element,
 * d(force)/d(position) = -K_e and d(force)/d(velocity) = -C_e with
 *   K_e = EA/l_u q q^T + N/l (I - q q^T)   (material and geometric stiffness, N/m)
 *   C_e = C_v q q^T                         (internal damping, N s/m)
 * acting on the relative motion of its ends. Everything else (air loads, the rigid bodies'
 * rotation, ballonets, gas) is left to the explicit part (A = 0 there). A line end at a rigid
 * body's attachment point moves, in A, with the body's node O (its rotation is left out).
 * With x' = v, M v' = F the solve reduces to the velocities:
 *   (M + gamma h C + (gamma h)^2 K) k_v = M r_v - gamma h K r_x,   k_x = r_x + gamma h k_v
 * (M: each free node's mass, 1/inv_mass). Along a line the matrix is block tridiagonal; its
 * interior nodes are eliminated end a to end b onto the two end hubs (the free points), whose
 * 3 n_hubs x 3 n_hubs system is then solved by dense Cholesky, and the interior nodes are
 * found back. The factors are built from the state at a step's start (in d->imp_*), every
 * SIM_ROS2_REFACTOR steps while all elements are taut, else every step; O(elements) +
 * O(n_hubs^3), no allocation.
 */
#ifndef SIM_IMPLICIT_H
#define SIM_IMPLICIT_H

#include "sim/model.h"

#define SIM_ROS2_GAMMA 0.29289321881345248 /* 1 - 1/sqrt(2) (-) */
#define SIM_ROS2_REFACTOR                                                                          \
  8 /* steps one W serves while every element is taut (-): a W-method keeps its order with any     \
       matrix; the tensions and directions it holds are then at most 7 steps old */

/* One ROS2 step of dt (s): advances d->t and d->y. Returns 0, or SIM_EDIVERGED when the
 * matrix is not positive definite (a non-finite state). */
int sim_implicit_step_ros2(const sim_model *m, sim_data *d, double dt);

/* Builds the factors of W for step h (s) at the data's last evaluation (d->pos, tensions,
 * strains, masses). Returns 0 or SIM_EDIVERGED (not positive definite). */
int sim_implicit_factor(const sim_model *m, sim_data *d, double h);

/* The elements' stiffness data (SIM_IMP_EL per element, the layout of sim/model.h's imp_el: unit
 * vector, EA/l_u - N/l, N/l) at the data's last evaluation, and the blocks' alpha, beta for step
 * h (s), into out. The factor writes d->imp_el; the guard its own copy, so that the factor a step
 * reuses (SIM_ROS2_REFACTOR) stays the one its solves were built for. */
void sim_implicit_elements(const sim_model *m, const sim_data *d, double h, double *out);

/* out = K v over the free nodes' positions (3 n_free each; N from m): the stiffness the implicit
 * part holds, from el_data (sim_implicit_elements), line ends at attachment points moving with
 * their body's O (sim/stepguard.h's residual estimate). */
void sim_implicit_stiffness(const sim_model *m, const sim_data *d, const double *el_data,
                            const double *v, double *out);

/* Solves W k = r in place for one stage vector (n_state), with the factors of the last
 * sim_implicit_factor: k_v, k_x of the free nodes as above, the other entries k = r. */
void sim_implicit_solve(const sim_model *m, sim_data *d, double h, double *r);

#endif
