/* sim/statics.h - static equilibrium of a tethered network in steady air, forward and inverse.
 *
 * DESIGN
 * Forces are the real static forces of sim_derivative with every velocity zero and the
 * air steady (d->steady_air set while solving: mean wind, no gusts): line tension, weight,
 * lift and the drag of the mean wind on nodes at rest. F(x) is the net force on each free
 * node (3 n_free), x their positions; equilibrium is F(x) = 0. Rigid bodies (sim/rigid.h):
 * 3 more unknowns each, a rotation vector phi (inertial axes) times the hull length L applied
 * to the body's quaternion (q = exp(phi/2) (x) q_base, re-normalised, folded into q_base after
 * each step), with the residual = the body's moment about O / L (N); hold_attitude keeps the
 * given attitude. The relaxation fallback turns the attitudes too (unless hold_attitude). Converged
 * when the largest residual force on a free node is below tol_rel times the force scale (the
 * largest constant nodal force or element tension).
 *
 * Newton (sim_statics_solve). The Jacobian J = dF/dx is dense, by central differences of
 * F, h = 1e-6 times the shortest element (2 x 3 n_free evaluations; 90 unknowns for the
 * LAR system). The step solves (K + mu D) dx = F with K = -J (the tangent stiffness),
 * D = diag of the nodal stiffness sums sum EA/l_u (Barnes' fictitious masses), mu = 0 for a
 * pure Newton step and raised x10 when a step fails (Levenberg-Marquardt: large mu turns
 * the step into a relaxation step F / (mu D)), lowered /10 after a success. Each step is
 * capped so no node moves more than half the shortest element, then a backtracking line
 * search (Armijo, c = 1e-4, halving, at most 30 times) on phi = |F|^2 / 2. Dense LU with
 * partial pivoting. Systems with more than max_unknowns unknowns use relaxation only.
 * Order: Newton from the given state; if it stalls, dynamic relaxation to a loose
 * tolerance (1e-4) and Newton again; if that fails too, relaxation to the full
 * tolerance; if that fails, SIM_ENOCONVERGE with the residual and a hint.
 *
 * Dynamic relaxation with kinetic damping (Barnes; sim_statics_relax): pseudo-time steps
 * of 1 with fictitious nodal masses m_i = sum over the elements at node i of EA/l_u (twice
 * the Gershgorin bound for stability), velocities zeroed at each peak of the kinetic
 * energy. Robust from a rough (straight-line) start, slow near the solution. With
 * attitude set (the fallback of sim_statics_solve unless hold_attitude), each rigid body
 * also turns by a pseudo rotation vector Omega (inertial, rad per step) with Omega += M_O / J,
 * q <- exp(Omega) (x) q, J = 2 (sum over the elements at its attachment points of
 * EA/l_u |r_k|^2 + |L r_B| + |W r_G| + sum |F_k| |r_k| + rho |u_O|^2 V^(2/3) l) (N m: elastic,
 * lift, weight, line-tension and a hull aerodynamic bound on the rotational stiffness about
 * O); its kinetic energy J |Omega|^2 joins the nodes' in the peak test.
 *
 * Inverse statics (sim_statics_inverse): the unstretched lengths L of chosen lines (the
 * winch tethers) that put a chosen point (the confluence point) at a target p_d in the
 * given steady wind. Outer Newton on L for r(L) = p(L) - p_d with the forward equilibrium
 * x(L) solved at each L (warm-started). The sensitivity comes from the implicit function
 * theorem at the converged x: dx/dL_j = K^-1 dF/dL_j, one back-substitution per line with
 * dF/dL_j by a central difference in L_j at fixed x. With more lines than 3 the step is the
 * minimum-norm change of L (dL = S^T (S S^T)^-1 (p_d - p)). Backtracking halves the step
 * when |r| does not fall. Converged when |r| <= tol_m.
 *
 * Allocation: the solvers allocate their work (Jacobian, pivots, vectors) per call; they
 * run before the step loop, never inside it.
 */
#ifndef SIM_STATICS_H
#define SIM_STATICS_H

#include "sim/system.h"

/* A cancellation hook (the caller's; no globals): stop(user) nonzero makes the statics give
 * up with SIM_CANCELLED. Relaxation polls it every SIM_STATICS_POLL_ITER iterations, Newton at
 * every iteration, every 32 Jacobian columns and every 32 LU pivots, the inverse statics at
 * every outer iteration, so a cancel takes effect within milliseconds of work. The server
 * points it at the same flag as the run's step loop (and an analysis' deadline). */
typedef struct sim_cancel {
  int (*stop)(void *user); /* NULL: never stops */
  void *user;
} sim_cancel;

#define SIM_STATICS_POLL_ITER 256

typedef struct sim_relax_config {
  double tol_rel;    /* residual / force scale at convergence (-) */
  long max_iter;     /* iteration cap */
  int attitude;      /* 1: the rigid bodies' attitudes relax too (a pseudo rotation per body driven
                        by its moment about O, fictitious inertia in sim_statics_relax), and their
                        moment / hull length counts in the residual; 0 (default): held */
  sim_cancel cancel; /* polled by the relaxation, and by sim_statics_solve and
                        sim_statics_inverse through the relax config they carry */
} sim_relax_config;

typedef struct sim_relax_report {
  long iterations;      /* pseudo-time steps taken */
  double residual_N;    /* largest residual force on a free node at the end (N) */
  double force_scale_N; /* the force scale used by the criterion (N) */
} sim_relax_report;

sim_relax_config sim_default_relax_config(void);

/* Moves d's free nodes to equilibrium (velocities zero, d->t unchanged). Returns 0,
 * SIM_ENOCONVERGE, or SIM_CANCELLED (cfg->cancel) with the nodes where they got to. */
int sim_statics_relax(const sim_model *m, sim_data *d, const sim_relax_config *cfg,
                      sim_relax_report *rep, sim_error *err);

typedef enum {
  SIM_STATICS_NEWTON,       /* Newton from the given state */
  SIM_STATICS_RELAX_NEWTON, /* relaxation to a loose tolerance, then Newton */
  SIM_STATICS_RELAX,        /* relaxation alone (large systems, or Newton failed) */
  SIM_STATICS_METHOD_COUNT
} sim_statics_method;
extern const char *const sim_statics_method_names[SIM_STATICS_METHOD_COUNT];

typedef struct sim_statics_config {
  double tol_rel;         /* largest residual / force scale at convergence (-), default 1e-10 */
  int max_newton;         /* Newton iterations per attempt (-), default 60 */
  int max_unknowns;       /* largest 3 n_free for dense Newton; above it relaxation only (-),
                             default 3000 (a 72 MB Jacobian) */
  int hold_attitude;      /* 1: the rigid bodies keep their given attitude (positions alone
                             are unknowns); 0 (default): attitudes solved too (-) */
  sim_relax_config relax; /* fallback and initialiser (its tol_rel is used for the final
                             relaxation fallback), default sim_default_relax_config() */
} sim_statics_config;

typedef struct sim_statics_report {
  sim_statics_method method; /* what produced the answer */
  int newton_iterations;     /* Newton steps taken, all attempts (-) */
  long relax_iterations;     /* relaxation steps taken (-) */
  int evaluations;           /* force evaluations, Jacobians included (-) */
  double residual_N;         /* largest residual force on a free node (N) */
  double force_scale_N;      /* force scale of the criterion (N) */
  int n_slack;               /* slack elements at the equilibrium (-) */
} sim_statics_report;

sim_statics_config sim_default_statics_config(void);

/* Moves d's free nodes from their current positions to static equilibrium in the mean
 * wind (velocities zero, d->t and the line lengths unchanged). Returns 0, SIM_ENOMEM,
 * SIM_CANCELLED (cfg->relax.cancel), or SIM_ENOCONVERGE with err saying how close it came and
 * what to check. */
int sim_statics_solve(const sim_model *m, sim_data *d, const sim_statics_config *cfg,
                      sim_statics_report *rep, sim_error *err);

#define SIM_INVERSE_MAX_LINES 16

typedef struct sim_inverse_config {
  int point;                        /* the point to place (index into the points) */
  double target_m[3];               /* where, inertial (m) */
  int n_lines;                      /* lines whose lengths are the unknowns, >= 3 for a free
                                       point in 3-D, <= SIM_INVERSE_MAX_LINES */
  int lines[SIM_INVERSE_MAX_LINES]; /* their indices */
  double tol_m;                     /* |p - p_d| at convergence (m), default 1e-6 */
  int max_iter;                     /* outer iterations, default 40 */
  int start_from_chords;            /* 1: first guess L = 0.999 x the chord from the line's
                                       other end to the target, free points shifted so the
                                       point sits at the target; 0: the data's current lengths
                                       and positions. Default 1 */
  sim_statics_config statics;       /* the forward solves */
} sim_inverse_config;

typedef struct sim_inverse_report {
  int iterations;     /* outer iterations (-) */
  int forward_solves; /* forward equilibria computed (-) */
  double error_m;     /* |p - p_d| at the end (m) */
  double residual_N;  /* force residual of the last equilibrium (N) */
} sim_inverse_report;

sim_inverse_config sim_default_inverse_config(void);

/* Finds the lengths; on success (0) d holds the equilibrium with those lengths set
 * (sim_data_set_line_length) and lengths_m[i] the length of cfg->lines[i] (m). Fails with
 * SIM_EINVAL (bad config), SIM_CANCELLED (cfg->statics.relax.cancel), SIM_ENOCONVERGE (no
 * lengths found: a tether would go slack, the target is out of reach, or a forward solve
 * failed; err says which). */
int sim_statics_inverse(const sim_model *m, sim_data *d, const sim_inverse_config *cfg,
                        double *lengths_m, sim_inverse_report *rep, sim_error *err);

#endif
