/* sim/ballonet.h - the ballonet air of a streamlined aerostat: a 1-DOF moving mass (seed 002
 * "Buoyancy, Gravity, and Ballonet Slosh", after DeLaurier 1980) coupled to the 6-DOF body.
 *
 * DESIGN (docs/model.md §23 has the derivation)
 * The ballonet air fills the bottom of the hull below a horizontal interface, between the
 * ballonet's fore and aft ends s_f..s_a (stations from the nose; default the middle half of
 * the hull). Geometry (our choice of the seed's "ballonet curves", from the hull profile r(s)):
 * at level attitude the air volume V_a = f V (f the air volume fraction of the whole hull, or
 * m_air / rho_air) sits below the interface height h in every section of the ballonet, A(s) = r^2
 * acos(-h/r) + h sqrt(r^2 - h^2); its centroid c0 (body x, z relative to B) and the free surface's
 * second moment about the transverse axis through c0, I = int 2 sqrt(r^2 - h^2) (x - x_c)^2 ds,
 * give the longitudinal metacentric radius BM = I / V_a: pitching the hull by theta moves the air's
 * centroid along the hull by -BM sin(theta) (aft when nose up, the free-surface effect). The air
 * moves only along the body x axis (seed 002: "only in the aerostat's longitudinal direction"), one
 * coordinate s (m, the centroid's displacement from c0), as a point mass m_s = (rho_air - rho_gas)
 * V_a (the air displaces its volume of lifting gas the other way: the net mass that moves; it
 * carries the moving weight and momentum) on a spring k and a damper c along x:
 *   k = m_s g / BM  (the static curve s = -BM sin theta, i.e. the pendulum of length BM:
 *                    omega_s^2 = g / BM), or k = m_s (2 pi f)^2 for a given frequency f,
 *                    or a given k;  c = 2 zeta sqrt(k m_s).
 * The linear curve holds for small pitch; the air cannot leave its ballonet: beyond |s| =
 * s_lim = 0.3 l_b (l_b the ballonet's length) an end stop of stiffness 100 k adds
 * -100 k (s - s_lim sign s) (our choice: the air is then gathered at one end).
 * m_s is part of the body's mass (the point's mass_kg): the body's mass, centre of mass G and
 * inertia are those with the air at its level centroid c0, and the air moves from there.
 * Equations (sim/rigid.c ballonet_accel; Boltzmann-Hamel, docs/model.md §23): the kinetic
 * energy is the rigid body's (air at c0) plus the air's own motion,
 *   T = T_rigid + m_s s_dot e_x.(u + omega x r0) + 1/2 m_s s_dot^2,   r0 = c0 - O,
 * u = R^T v_O, so the coupled 7x7 mass matrix [M6 m_s b; m_s b^T m_s], b = (e_x, r0 x e_x), is
 * constant (its inverse cached until a line mass on the body changes); the potential has the
 * air's weight at its displaced centroid c0 + s e_x (the moment (s e_x) x m_s g_b on the body,
 * the force e_x.(m_s g_b) on the air) and the spring. The rigid body's equations gain
 *   force - m_s s_dot omega x e_x,  moment - omega x m_s s_dot (r0 x e_x) - u x m_s s_dot e_x,
 * and the air's: m_s e_x.(a + omega_dot x r0) + m_s s_ddot = e_x.(m_s g_b) + F_spring - c s_dot
 *   + m_s e_x.(omega x u). The change of the air's share of the inertia with s (m_s s |r0|, m_s
 * s^2: under 1% of the body's for the examples' shifts) is left out of T: that keeps the mass
 * matrix constant (the cost, tests/bench/bench_physics.c) and the system exactly conservative.
 * State: after all rigid bodies' blocks, 2 per ballonet: s (m), s_dot (m/s).
 * Statics: s at its static equilibrium s_eq = e_x.(m_s g_b) / k for the attitude (the static
 * shift of the centre of mass), s_dot = 0 (sim_ballonet_set_equilibrium).
 * Pressure height: the gas (at ambient temperature) fills the hull where the air density has
 * fallen to (1 - f) of the initial height's: rho(h_p) = (1 - f) rho(h_0).
 */
#ifndef SIM_BALLONET_H
#define SIM_BALLONET_H

#include "sim/atmosphere.h"
#include "sim/hull.h"

struct sim_model;

#define SIM_HELIUM_AIR_RATIO 0.1382 /* M_He / M_air = 4.0026 / 28.966 (-) */

/* What the user gives (sim_rigid_def.ballonet); air_fraction 0 and air_mass_kg 0: none. */
typedef struct sim_ballonet_def {
  double air_fraction;      /* V_air / V_hull at the initial height (-), (0, 0.9) */
  double air_mass_kg;       /* > 0: the air's mass instead (kg), V_air = m / rho_air */
  double gas_density_ratio; /* rho_gas / rho_air (-), default SIM_HELIUM_AIR_RATIO */
  double frequency_hz;      /* > 0: the slosh mode's natural frequency (Hz) */
  double spring_N_m;        /* > 0: the spring constant k (N/m); neither: k = m_s g / BM */
  double damping_ratio;     /* zeta of the slosh mode (-), default 0.1 */
  double extent_m[2];       /* the ballonet's fore and aft ends, stations from the nose (m);
                               the air stays between them; both 0 (default): the middle half
                               of the hull, 0.25 L to 0.75 L */
} sim_ballonet_def;

sim_ballonet_def sim_default_ballonet_def(void);

/* The geometry of air volume fraction f (0..1, of the hull's volume) in hull h, between the
 * stations extent_m (from the nose, m; both 0: 0.25 L..0.75 L): interface height (body z,
 * from the axis, m), centroid (x, z) relative to B (body axes, m), metacentric radius BM (m).
 * Returns 0, or -1 when f is outside (0, 1) or the air does not fit between the ends. */
typedef struct sim_ballonet_geom {
  double interface_z_m; /* interface height from the hull axis (m) */
  double centroid_m[2]; /* air centroid x (forward), z (up) relative to B (m) */
  double bm_m;          /* longitudinal metacentric radius I / V_a (m) */
  double volume_m3;     /* V_a (m^3) */
} sim_ballonet_geom;
int sim_ballonet_geometry(const sim_hull *h, double fraction, const double extent_m[2],
                          sim_ballonet_geom *g);

/* The pressure height (m above sea level): where the air density is (1 - f) of that at h0_m
 * (m above sea level); SIM_ISA_CEILING_M when the model's air never gets that thin. */
double sim_ballonet_pressure_height(const sim_atmosphere_def *a, double h0_m, double fraction);

/* Every ballonet's s at its static equilibrium for the attitude in y, s_dot = 0. */
void sim_ballonet_set_equilibrium(const struct sim_model *m, double *y);

struct sim_rigid;
/* The spring and end stop's force on the air at s (N) and their energy (J) of body r. */
double sim_ballonet_spring(const struct sim_rigid *r, double s, double *energy);

#endif
