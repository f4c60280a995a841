/* sim/rigid.h - a free point that is a 6-DOF rigid body: the streamlined aerostat.
 *
 * DESIGN
 * A free point whose sim_point_def.rigid is set becomes a rigid body. Its node stays an
 * ordinary free node: the node is the body's TETHER ATTACHMENT POINT O (the confluence
 * point, given in body coordinates), so every line ending at the point pulls at O, and the
 * node's position and velocity in the state vector are O's (inertial). Harness lines: a line
 * end may instead name one of the body's attachment points (sim_rigid_def.attach, at most
 * SIM_RIGID_MAX_ATTACH), a slaved node at p_O + R r_k moving with the body; the force on it
 * goes to the body as a force at O and the moment r_k x F, its lumped line mass into the mass
 * matrix at r_k (docs/model.md §16.1). The attitude and
 * the body rates follow the node states (sim/system.h):
 *   y[6 n_free + 7 i + 0..3]  quaternion q = (w, x, y, z) of body i, body -> inertial (-)
 *   y[6 n_free + 7 i + 4..6]  body rates omega in body axes (rad/s)
 * Nothing of this runs when no point is rigid: sim_derivative tests m->n_rigid once.
 *
 * Frames. Inertial X Y Z with Z up (sim/system.h). Body axes x FORWARD (toward the nose,
 * along the hull axis), y LEFT, z UP, origin at the centre of buoyancy B on the hull axis
 * (the reference point): render/render.h's convention, R = Rz(psi) Ry(-theta) Rx(phi),
 * theta > 0 nose up. sim/hull and sim/aero measure stations s from the nose, aft: a station
 * s is at body x = x_B - s, x_B the hull's centre of buoyancy station.
 *
 * Equations (docs/model.md §16 has the derivation and sources):
 *   mass matrix about O, body axes, on (a, omega_dot), a = R^T (inertial acceleration of O):
 *     M = T_G^T diag(m I, I_G) T_G + T_B^T diag(k1, k3, k3, 0, k', k') (rho0 V, I_s) T_B
 *         + diag(m_l I, 0),  T_P = [I, -[r_P]x; 0, I],  r_P = P - O
 *     (real mass m and inertia I_G at the centre of mass G; Lamb's apparent mass of the
 *     equivalent spheroid at B, I_s = rho0 V (a^2 + b^2)/5; m_l the line mass lumped at O)
 *   M [a; omega_dot] = [F - m omega x (omega x r_G); M_O - omega x (I_O omega)]
 *     I_O = I_G - m [r_G]x^2; F, M_O the body-axis sums of the line forces at O, weight at
 *     G, gross lift at B, hull and fin aerodynamics (moments about O).
 *   q_dot = 1/2 q (x) (0, omega) + 10/s (1 - |q|^2) q (holds |q| at 1; R uses q / |q|).
 *   Hull (Jones & DeLaurier, sim/aero.h) in the plane of total incidence: v = R^T (v_O - u)
 *     + omega x r_B, alpha_t = atan2(|v_yz|, v_x) in [0, pi], e_n = -v_yz / |v_yz|:
 *     F_h = q S_ref (-cx e_x + cz e_n), M_nose = q S_ref L cm (e_x x e_n).
 *   Fin i at roll position phi_i (sim_fin_def.dihedral_rad, from +y toward +z), normal
 *     n_i = (0, -sin phi_i, cos phi_i), centre of pressure r_i = (x_B - x_ac, (r(x_ac) +
 *     span/2) (cos phi_i, sin phi_i)); local v_i = R^T (v_O - u) + omega x r_i,
 *     alpha_i = atan2(-v_i.n_i, v_i.x), q_i = 1/2 rho (v_x^2 + v_n^2); in the fin's
 *     (e_x, n_i) plane sim_aero_fin_force (sim/aero.h: attached lift normal to the local
 *     flow faded by the stall weight, its induced drag C_L^2/(pi A e) along the flow (000
 *     eq 10-11), crossflow normal force, zero-lift drag along the chord):
 *     F_i = q_i S_i [C_La l + C_Di u + eta_f Cdc_f s |s| n_i - CD0_i c |c| e_x].
 *   Air (density, mean wind, gusts) of the node O, the mean wind moved to B's height.
 */
#ifndef SIM_RIGID_H
#define SIM_RIGID_H

#include "sim/aero.h"
#include "sim/ballonet.h"
#include "sim/gas.h"
#include "sim/hull.h"
#include "sim/model.h"
#include "sim/quat.h"

struct sim_model;
struct sim_data;

#define SIM_COEF_MAX_ALPHA 64 /* alpha stations of a coefficient table (limit) */
#define SIM_COEF_MAX_BETA  16 /* beta stations (limit) */
enum { SIM_COEF_CX, SIM_COEF_CY, SIM_COEF_CZ, SIM_COEF_CL, SIM_COEF_CM, SIM_COEF_CN, SIM_COEF_N };
/* The rate (dynamic) coefficients: the coefficient, then the rate it is due to. */
enum {
  SIM_COEF_CX_Q, /* axial force (aft) due to the nose-up pitch rate */
  SIM_COEF_CX_R, /* axial force (aft) due to the yaw rate */
  SIM_COEF_CY_R, /* side force (+y) due to the yaw rate */
  SIM_COEF_CZ_Q, /* normal force (up) due to the nose-up pitch rate */
  SIM_COEF_CL_P, /* rolling moment due to the roll rate */
  SIM_COEF_CM_Q, /* pitching moment (nose-up) due to the nose-up pitch rate */
  SIM_COEF_CN_R, /* yawing moment (about +z) due to the yaw rate */
  SIM_COEF_NRATE
};
#define SIM_COEF_RATES_ALL ((1 << SIM_COEF_NRATE) - 1) /* every rate coefficient given */

/* Measured (wind-tunnel, tow-tank) coefficients of the whole body (hull and fins) that
 * replace the hull + fin estimate. alpha, beta as in sim_rigid_outputs (of the air
 * velocity v at B, omega x r_B included), V = |v|, q = 1/2 rho V^2, S = ref_area_m2,
 * l = ref_length_m:
 *   force (body axes x fwd, y left, z up) = q S (-CX, CY, CZ): CX axial positive AFT (drag),
 *     CY side force toward +y (left), CZ normal force up;
 *   moment about B (body axes) = q S l (Cl, -Cm, Cn): Cl about +x, Cm NOSE-UP (about -y),
 *     Cn about +z (nose to the left).
 * Bilinear in (alpha, beta); outside the grid the end values are held; n_beta = 1: no beta
 * dependence.
 * Rate coefficients (optional, seed 002's rotating-arm "dynamic coefficients", and roll
 * damping), on the same grid, bilinear the same way. With the body rates omega = (p, q_y, r)
 * (rad/s, about body +x, +y, +z) the nondimensional rates are
 *   p^ = p l / (2 V),  q^ = -q_y l / (2 V),  r^ = r l / (2 V)   (-)
 * q^ is the NOSE-UP pitch rate (body +y points left, so a positive q_y is nose-down), the
 * sense of Cm; r^ turns the nose to the left, the sense of Cn. They add to the static ones:
 *   CX += CX_q q^ + CX_r r^,  CY += CY_r r^,  CZ += CZ_q q^,
 *   Cl += Cl_p p^,  Cm += Cm_q q^,  Cn += Cn_r r^
 * so a damped body has Cl_p, Cm_q, Cn_r < 0 (as in aircraft practice, whose q is nose-up
 * and whose r, Cn both change sign with z). Absent (bit k of rate_mask clear): zero, not
 * evaluated. No rates at all (rate_mask 0): quasi-steady, only the omega x r_B in the
 * incidence at B. */
typedef struct sim_coef_table {
  int n_alpha;                          /* 2..SIM_COEF_MAX_ALPHA stations (-) */
  int n_beta;                           /* 1..SIM_COEF_MAX_BETA stations (-) */
  double alpha_rad[SIM_COEF_MAX_ALPHA]; /* strictly increasing, within [-pi, pi] (rad) */
  double beta_rad[SIM_COEF_MAX_BETA];   /* strictly increasing, within [-pi/2, pi/2] (rad) */
  double ref_area_m2;                   /* S (m^2), > 0 */
  double ref_length_m;                  /* l (m), > 0 */
  double c[SIM_COEF_N][SIM_COEF_MAX_ALPHA * SIM_COEF_MAX_BETA]; /* coefficient k at
                                         [ib * n_alpha + ia] (-) */
  int rate_mask; /* bit k set: rate coefficient k (SIM_COEF_CX_Q...) is given (-) */
  double rate[SIM_COEF_NRATE][SIM_COEF_MAX_ALPHA * SIM_COEF_MAX_BETA]; /* rate coefficient
                                         k at [ib * n_alpha + ia], per unit of its
                                         nondimensional rate (-); read when bit k is set */
} sim_coef_table;

/* Coefficients at (alpha, beta) (rad) into c[SIM_COEF_N] (-). */
void sim_coef_table_eval(const sim_coef_table *t, double alpha, double beta, double *c);
/* Rate coefficients at (alpha, beta) (rad) into cr[SIM_COEF_NRATE] (-), 0 for those absent. */
void sim_coef_table_eval_rates(const sim_coef_table *t, double alpha, double beta, double *cr);
/* 0, or SIM_EINVAL naming what is wrong (sizes, order, reference values, rate_mask). */
int sim_coef_table_check(const sim_coef_table *t, sim_error *err);

#define SIM_RIGID_MAX_ATTACH 8 /* named attachment points per body (limit) */
#define SIM_RIGID_ATTACH_REACH                                                                     \
  2.0 /* largest distance of an attachment point from B, in hull lengths (-) */

/* A named harness attachment point on the body (a hull patch): a line end names it
 * (sim_line_def.attach_a / attach_b) to pull there instead of at O. */
typedef struct sim_attach_def {
  char name[SIM_NAME_MAX]; /* unique on its body, non-empty */
  double pos_m[3];         /* position relative to B, body axes x fwd, y left, z up (m); at most
                              SIM_RIGID_ATTACH_REACH hull lengths from B */
} sim_attach_def;

/* What the user gives; referenced by sim_point_def.rigid (owned by the caller, copied by
 * sim_model_create). The point's mass_kg is the body's real mass (structure, payload,
 * lifting gas, ballonet air: all that moves with the hull) with its weight at G; lift_N is
 * the gross static lift (buoyancy less the lifting gas weight if that is not in mass_kg), at B
 * (lift_scales_with_density as for any point); pos_m is the initial position of O. The
 * point's drag settings are ignored (the hull and fins replace them). */
typedef struct sim_rigid_def {
  sim_hull_def hull;       /* hull of revolution (sim/hull.h) */
  sim_aero_def aero;       /* Jones-DeLaurier or simple coefficients; fins' dihedral_rad is
                              the fin's roll position around the hull (rad) */
  double inertia_kg_m2[3]; /* real moments of inertia about G, body axes Ixx Iyy Izz
                              (kg m^2); <= 0 each: a solid spheroid of mass m */
  double cg_m[3];          /* centre of mass G relative to B, body axes (m) */
  double attach_m[3];      /* tether attachment point O relative to B, body axes (m) */
  double euler0_rad[3];    /* initial psi, theta, phi (rad) (render's convention) */
  int yaw_into_wind;       /* 1: the initial psi points the nose into the mean wind */
  int added_mass;          /* 1: include Lamb's apparent mass (default); 0: none */
  int aerodynamics;        /* 1: hull and fin air loads (default); 0: none (vacuum tests) */
  const sim_coef_table *coef_table; /* NULL (default): the hull + fin estimate; else these
                                       coefficients (read by sim_model_create only, which copies
                                       them and clears the model's copy of this pointer) */
  int n_attach;                     /* harness attachment points, 0..SIM_RIGID_MAX_ATTACH */
  sim_attach_def attach[SIM_RIGID_MAX_ATTACH]; /* their names and body positions */
  sim_gas_def gas;           /* the lifting gas (sim/gas.h): enabled, the lift follows the
                                ideal-gas law with a superheat and vents above the pressure
                                height; off (default): lift_N as given */
  sim_ballonet_def ballonet; /* the ballonet air as a moving mass (sim/ballonet.h); its
                               air_fraction and air_mass_kg 0 (default): none, the air rigid */
  double harness_cda_m2;     /* drag area C_d A of a flying harness that is not modelled as lines
                                (seed 001: the sum of its cables' projected areas times their C_d),
                                drag 1/2 rho C_d A |u - v_O| (u - v_O) at O with the air u at O
                                (m^2); 0 (default): none */
} sim_rigid_def;

#define SIM_RIGID_NOUT 6 /* per-body outputs: psi theta phi alpha beta airspeed */

/* Rows of sim_rigid.fin_soa: one constant of every fin per row (the AVX2 kernel evaluates four
 * fins at once; sim/rigid.c). */
enum {
  SIM_RIGID_FIN_RY,                          /* fin_r[i][1]: centre of pressure - O, body y (m) */
  SIM_RIGID_FIN_RZ,                          /* fin_r[i][2]: body z (m) */
  SIM_RIGID_FIN_NY,                          /* fin_n[i][1]: unit normal, body y (-) */
  SIM_RIGID_FIN_NZ,                          /* fin_n[i][2]: body z (-) */
  SIM_RIGID_FIN_AX,                          /* fin_m[i][0..2]: fin_r x e_x, three rows x y z (m) */
  SIM_RIGID_FIN_AN = SIM_RIGID_FIN_AX + 3,   /* fin_m[i][3..5]: fin_r x fin_n, three rows (m) */
  SIM_RIGID_FIN_AREA = SIM_RIGID_FIN_AN + 3, /* fin_area (m^2) */
  SIM_RIGID_FIN_CNA,                         /* fin_cna (1/rad) */
  SIM_RIGID_FIN_CDC,                         /* fin_cdc (-) */
  SIM_RIGID_FIN_CD0,                         /* fin_cd0 (-) */
  SIM_RIGID_FIN_KDI,                         /* fin_kdi (-) */
  SIM_RIGID_FIN_SOA
};

/* Compiled body. */
typedef struct sim_rigid {
  int point, node;   /* its point and node (the attachment point O) */
  int y0;            /* index of its quaternion in the state vector */
  double mass;       /* m (kg) */
  double lift;       /* gross lift at rho_ref (N), upward at B */
  double rho_ref;    /* density the lift is referred to (kg/m^3); 0 = constant lift */
  double rho0;       /* density of the apparent mass (initial height) (kg/m^3) */
  double r_g[3];     /* G - O, body (m) */
  double r_b[3];     /* B - O, body (m) */
  double r_nose[3];  /* nose - O, body (m) */
  double m6[36];     /* mass matrix about O without the lumped line mass (kg, kg m, kg m^2) */
  double i_o[9];     /* real inertia about O, body (kg m^2), row-major */
  int aero_on;       /* air loads on */
  sim_hull hull;     /* geometry */
  sim_aero aero;     /* hull-only coefficients (fins below), CD0 fixed at build */
  int hull_jd;       /* 1: Jones-DeLaurier hull, the constants below; 0: sim_aero_eval_sc */
  double hull_kn[2]; /* normal force / q = kn0 sin 2a cos(a/2) + kn1 sin^2 a (m^2) */
  double hull_km[2]; /* moment about the nose / q = -(km0 sin 2a cos(a/2) + km1 sin^2 a) (m^3) */
  double hull_ka0;   /* axial force / q = ka0 cos a |cos a| - kn0 sin 2a sin(a/2) (m^2) */
  double hull_rf[2]; /* rotary force: potential (times rho v_x cos(a/2)), crossflow (times
                        rho |v_c| / 2), on omega_t = (0, r, -q) (m^3) */
  double hull_rm[2]; /* rotary moment about the nose on (0, q, r), same factors (m^4) */
  int n_fins;
  double fin_r[SIM_AERO_MAX_FINS][3]; /* centre of pressure - O, body (m) */
  double fin_n[SIM_AERO_MAX_FINS][3]; /* unit normal, body (-) */
  double fin_m[SIM_AERO_MAX_FINS][6]; /* moment arms fin_r x e_x, fin_r x fin_n, body (m) */
  double fin_area[SIM_AERO_MAX_FINS]; /* planform (m^2) */
  double fin_cna[SIM_AERO_MAX_FINS];  /* eta_f CNa (1/rad) */
  double fin_cdc[SIM_AERO_MAX_FINS];  /* eta_f (Cd_c)_f (-) */
  double fin_cd0[SIM_AERO_MAX_FINS];  /* CD0 on the planform (-) */
  double fin_kdi[SIM_AERO_MAX_FINS];  /* 1 / (pi A e): induced drag factor (-) */
  double fin_soa[SIM_RIGID_FIN_SOA][SIM_AERO_MAX_FINS]; /* the fins' constants again as structure
                                      of arrays for the AVX2 kernel, row SIM_RIGID_FIN_RY... (units
                                      there), fin i in column i, 0 past n_fins */
  double i_o_t[12];      /* i_o transposed (column j at 3 j), then 0 (kg m^2) */
  double fin_stall_s2;   /* sin^2 of the fins' stall incidence (-) */
  double fin_stall_ids2; /* 1 / (sin^2(end of the fade) - sin^2 stall) (-) */
  double q0[4];          /* initial quaternion */
  int use_table;         /* 1: `table` replaces the hull and fin estimate */
  sim_coef_table table;  /* the copied table (when use_table) */
  int n_attach;          /* attachment points (slaved nodes), 0: none */
  int attach_node0; /* node of attachment 0; attachment k is node attach_node0 + k (slaved nodes
                       are numbered after the fixed nodes, sim/system.h) */
  double attach_r[SIM_RIGID_MAX_ATTACH][3]; /* attachment k - O, body (m) */
  double harness_cda;                       /* C_d A of the unmodelled harness, at O (m^2) */
  /* the ballonet (sim/ballonet.h), when bal_on */
  int bal_on;          /* 1: the ballonet air moves (2 states at bal_y) */
  int bal_y;           /* index of its s (m) in the state vector; s_dot (m/s) follows */
  double bal_m;        /* the moving mass m_s = (rho_air - rho_gas) V_air (kg) */
  double bal_r0[3];    /* the air centroid at s = 0 (level attitude) - O, body (m) */
  double bal_k;        /* spring constant along body x (N/m) */
  double bal_c;        /* damping coefficient (N s/m) */
  double bal_slim;     /* |s| beyond which the end stop acts: 0.3 x the ballonet's length (m) */
  double bal_kstop;    /* the end stop's stiffness, 100 k (N/m) */
  double bal_bm;       /* longitudinal metacentric radius of the air (m) */
  double bal_volume;   /* V_air (m^3) */
  double bal_fraction; /* V_air / V_hull (-) */
  double bal_pressure_height; /* the gas fills the hull here (m above sea level) */
  double bal_a7[49];          /* the coupled mass matrix at s = 0 without line masses (SI) */
  /* the lifting gas (sim/gas.h), when gas_on */
  int gas_on;                 /* 1: the lift follows the gas */
  sim_gas_def gas;            /* the copied definition (superheat, series) */
  double gas_ratio;           /* r = P rho_g0 R_air 273.15 / 101325 + (1 - P) (-) */
  double gas_volume;          /* the hull's volume (m^3) */
  double gas_mass0;           /* gas mass at the start, from lift_N (kg) */
  double gas_pressure_height; /* where the gas fills the hull at superheat(0) (m ASL) */
} sim_rigid;

/* Per-run cache of body i at d->rigid_minv + SIM_RIGID_CACHE i (recomputed by
 * sim_rigid_derivative whenever a lumped line mass on the body changes, i.e. winches):
 *   [0, 36)   inverse of the full 6x6 mass matrix about O (SI, row-major)
 *   [36]      the line mass lumped at O it was computed for (kg), NAN: not yet
 *   [37, 45)  the line masses lumped at the attachment nodes it was computed for (kg)
 *   [45, 48)  first moment about O of real mass and attachment masses, m r_G + sum m_k r_k
 *             (kg m, body)
 *   [48, 57)  their inertia about O, I_O + sum m_k (|r_k|^2 I - r_k r_k^T) (kg m^2, body)
 *   [57, 93)  the inverse of [0, 36) transposed (column c at 57 + 6 c), for the AVX2 kernel
 *   [93, 105) the inertia [48, 57) transposed (column j at 93 + 3 j), then 0 (kg m^2)
 * [45, 57) and [93, 105) are used by bodies with attachment points only. */
#define SIM_RIGID_CACHE  (37 + SIM_RIGID_MAX_ATTACH + 12 + 36 + 12)
#define SIM_RIGID_MINV_T (37 + SIM_RIGID_MAX_ATTACH + 12) /* offset of the transposed inverse */
#define SIM_RIGID_IO_T   (SIM_RIGID_MINV_T + 36)          /* offset of the transposed inertia */
/* Per-run cache of body i's ballonet at d->bal_minv + SIM_BALLONET_CACHE i: the inverse of its
 * coupled 7x7 mass matrix (49), the line masses at O and at its attachment points it was
 * computed for (NAN: not yet). */
#define SIM_BALLONET_CACHE (50 + SIM_RIGID_MAX_ATTACH)

sim_rigid_def sim_default_rigid_def(void); /* default hull, Jones-DeLaurier, no fins */

/* Compiles body `point` of model m (called by sim_model_create once nodes and the air table
 * exist). Returns 0 or SIM_EINVAL. */
int sim_rigid_build(const struct sim_model *m, int point, const sim_rigid_def *def, sim_rigid *out,
                    sim_error *err);

/* Body-axis air loads on body r: force (N) and moment about O (N m), from the body-axis
 * velocity of O relative to the air v (m/s), the rates omega (rad/s) and the density. */
void sim_rigid_air_loads(const sim_rigid *r, double rho, const double v[3], const double omega[3],
                         double f[3], double mo[3]);

/* Rigid-body part of sim_derivative: reads d->force at the nodes (line forces and the line
 * weight at O), adds the body's loads, writes the accelerations of the body nodes and the
 * quaternion and rate derivatives, and stores the total inertial force at O back in
 * d->force (the statics' residual) and the outputs in d->rigid_out. */
void sim_rigid_derivative(const struct sim_model *m, struct sim_data *d, const double *y,
                          double *dydt);
/* Fills d->rigid_out (SIM_RIGID_NOUT per body): psi, theta, phi (rad), angle of attack
 * alpha = atan2(-v_z, v_x) and sideslip beta = asin(-v_y / |v|) (rad) of the body's motion
 * v relative to the air at B in body axes (alpha > 0: air from below the nose, beta > 0:
 * air from the right), airspeed |v| (m/s). After sim_derivative at d->y. */
void sim_rigid_outputs(const struct sim_model *m, struct sim_data *d);

/* Positions and velocities of the attachment (slaved) nodes from the state y into d->pos and
 * d->vel: p_k = p_O + R r_k, v_k = v_O + R (omega x r_k). Called by sim_derivative before the
 * air is sampled and the elements are evaluated; only when m->n_slaved > 0. */
void sim_rigid_slaved_kinematics(const struct sim_model *m, struct sim_data *d, const double *y);

/* The full 6x6 mass matrix of body i about O in body axes (SI, row-major, on (a, omega_dot)):
 * real and apparent mass, the line mass lumped at O and at each attachment point (at r_k)
 * with the current line lengths. */
void sim_rigid_mass_matrix(const struct sim_model *m, const struct sim_data *d, int body,
                           double mass6[36]);

/* Kinetic (real + apparent) and potential (weight at G, lift at B) energy of the bodies (J). */
double sim_rigid_energy(const struct sim_model *m, const struct sim_data *d);

/* Quaternion helpers (sim_quat_to_matrix, sim_quat_turn, Euler angles): sim/quat.h. */

/* Centre-of-mass x (body, m) that trims the body at pitch theta (rad) in still air with the
 * tether vertical (lift L at B, weight W at G) with the attachment given
 * (G at height cg_z_m). A streamlined hull is aerodynamically unstable about B (the Munk
 * moment); the tether holds it into the wind only when O is ahead of the aerodynamic
 * centre, so the trim usually comes from G, not from O. */
double sim_rigid_trim_cg_x(double weight_N, double lift_N, const double attach_m[3], double cg_z_m,
                           double theta_rad);

#endif
