/* sim/line.h - lumped-mass tether elements: the element law, material relations, end forces
 * and the stability limit.
 *
 * Element law (seed 000 eq 3-8; docs/model.md §3): element from node a to node b,
 * unstretched length l_u, stretched l, unit q = (b-a)/l
 *   strain e = (l - l_u)/l_u, rate of extension dl/dt = (v_b - v_a).q
 *   axial force N = EA e + C_v dl/dt   when e > 0, else 0; and N >= 0 always
 *   drag from the relative air velocity at the element centre (mean of its nodes):
 *     v_r = (v_a + v_b)/2 - (U_a + U_b)/2,  v_q = (v_r.q) q,  v_p = v_r - v_q
 *     D = -1/2 rho C_d d l_u (|v_p| v_p + mu |v_q| v_q),  rho the mean of the end nodes'
 *   half of the drag to each end; the weight is in the nodes' constant forces.
 *
 * Internal damping (seed 000 eq 4): P = C_v de l_u, a force proportional to the rate of
 * extension dl/dt = de l_u. C_v is set from a damping ratio zeta of one element's axial
 * mode, taken as a mass m_e = mu_l l_u on a spring k = EA/l_u:
 *   C_v = 2 zeta sqrt(k m_e) = 2 zeta sqrt(EA mu_l)            (N s/m, independent of l_u)
 * (001 Table 1 gives zeta = 0.017 for Plasma rope.)
 *
 * Stable time step. For a chain of equal elements the highest axial frequency is
 * omega = 2 sqrt(k/m); in general (Gershgorin on M^-1 K) omega^2 <= 2 sum_e k_e / m_i
 * over the elements at node i. RK4 is stable for purely oscillatory modes up to
 * omega dt = 2 sqrt(2); we report dt_stable = 2.5/omega_max, a little inside it.
 */
#ifndef SIM_LINE_H
#define SIM_LINE_H

#include <math.h>

#include "sim/model.h"

/* C_v from a damping ratio (N s/m). */
double sim_line_damping_coefficient(const sim_material_def *mat);

/* Weight per length in air (N/m). */
double sim_line_weight_per_length(const sim_material_def *mat, double g);

/* The axial force law: N (N, >= 0) of an element of stiffness ea (N), damping cv (N s/m)
 * at strain (-) and rate of extension ldot (m/s). */
static inline double sim_line_axial_force(double ea, double cv, double strain, double ldot) {
  double n = 0.0;
  if (strain > 0.0) {
    n = ea * strain + cv * ldot;
    if (n < 0.0) n = 0.0;
  }
  return n;
}

/* Forces of element el on its two ends fa, fb (N) (tension + damping + half drag; weight is
 * in the nodes' constant forces) from the node arrays pos, vel, air (3 per node) and rho (1
 * per node); the axial force N (>= 0) and the strain into *n_out, *strain_out. The hot loop
 * of sim_derivative. */
__attribute__((always_inline)) static inline void
sim_line_element_eval(const sim_element *el, const double *pos, const double *vel,
                      const double *air, const double *rho, double fa[3], double fb[3],
                      double *n_out, double *strain_out) {
  const double *pa = pos + 3 * el->a, *pb = pos + 3 * el->b;
  const double *va = vel + 3 * el->a, *vb = vel + 3 * el->b;
  const double *ua = air + 3 * el->a, *ub = air + 3 * el->b;
  double dx = pb[0] - pa[0], dy = pb[1] - pa[1], dz = pb[2] - pa[2];
  double l = sqrt(dx * dx + dy * dy + dz * dz);
  double il = l > 0.0 ? 1.0 / l : 0.0;
  double qx = dx * il, qy = dy * il, qz = dz * il;
  double strain = (l - el->lu) * el->inv_lu;
  double dvx = vb[0] - va[0], dvy = vb[1] - va[1], dvz = vb[2] - va[2];
  double n = sim_line_axial_force(el->ea, el->cv, strain, dvx * qx + dvy * qy + dvz * qz);
  /* relative velocity of the element centre with respect to the air */
  double rx = 0.5 * (va[0] + vb[0] - ua[0] - ub[0]);
  double ry = 0.5 * (va[1] + vb[1] - ua[1] - ub[1]);
  double rz = 0.5 * (va[2] + vb[2] - ua[2] - ub[2]);
  double vq = rx * qx + ry * qy + rz * qz;
  double px = rx - vq * qx, py = ry - vq * qy, pz = rz - vq * qz;
  double vp = sqrt(px * px + py * py + pz * pz);
  double c = -0.5 * (rho[el->a] + rho[el->b]) * el->kd; /* -rho_mean kd = -1/2 rho C_d d l_u */
  double cp = 0.5 * c * vp;                             /* half to each end */
  double cq = 0.5 * c * el->mu * fabs(vq) * vq;
  double hx = cp * px + cq * qx, hy = cp * py + cq * qy, hz = cp * pz + cq * qz;
  fa[0] = n * qx + hx;
  fa[1] = n * qy + hy;
  fa[2] = n * qz + hz;
  fb[0] = -n * qx + hx;
  fb[1] = -n * qy + hy;
  fb[2] = -n * qz + hz;
  *n_out = n;
  *strain_out = strain;
}

/* The element loop of sim_derivative, structure of arrays (d->el_*): for elements [0, n) the
 * forces on the ends into d->el_f (8 per element: end a x y z, -0, end b x y z, -0), the axial
 * force into d->elem_tension and the strain into d->elem_strain, from the node arrays pos,
 * vel, air (3 per node) and rho. simd 1: AVX2, 4 elements at a time over the zero-padded
 * arrays (only when the CPU has it: sim_model_set_simd), 0: scalar. Both do the operations of
 * sim_line_element_eval in its order, without fused multiply-add: the results are bit-identical
 * (tests/test_line.c). The caller adds d->el_f into the nodes in element order (the gather), as the
 * fused loop did. */
void sim_line_forces(int simd, int n, sim_data *d, const double *pos, const double *vel,
                     const double *air, const double *rho);
/* 1 when this CPU (and build) can run the AVX2 kernel. */
int sim_line_simd_available(void);

/* Axial force N (N, >= 0) of one element from its end positions pa, pb (m) and velocities
 * va, vb (m/s) (3 each), its unstretched length lu (m) and its material, by the law and the
 * operations of sim_line_element_eval (the renderer's tension colours: the simulator's
 * numbers, to rounding of 1/l_u). */
double sim_line_element_tension(const double pa[3], const double pb[3], const double va[3],
                                const double vb[3], double lu, const sim_material_def *mat);

/* Axial force of every element (N) (m->n_elements) from node positions pos (m)
 * (n_nodes x 3), the lines' current unstretched lengths line_length (m) (n_lines; NULL =
 * the defined lengths) and node velocities vel (m/s) (n_nodes x 3; NULL = at rest, no
 * damping term), by sim_line_axial_force; each line's elements are scaled by
 * line_length / length_m as sim_data_set_line_length scales them. The renderer's fallback
 * for a trajectory recorded without the element tension channels. */
void sim_line_element_tensions(const sim_model *m, const double *line_length, const double *pos,
                               const double *vel, double *tension);

/* Tension at each end of a line: magnitude of the force the line exerts on its end
 * node, including the half element weight and drag lumped there, i.e. the end tension
 * of the continuous cable (N). Valid after sim_derivative/sim_update_outputs. */
double sim_line_end_tension(const sim_model *m, const sim_data *d, int line, int end_b);
/* The same force as a vector, on the end point, inertial (N) (3). */
void sim_line_end_force(const sim_model *m, const sim_data *d, int line, int end_b, double f[3]);

#endif
