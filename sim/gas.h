/* sim/gas.h - the lifting gas of a streamlined aerostat: lift from the ideal-gas law, the
 * superheat, the ballonet's fill, venting above the pressure height (issue 20).
 *
 * DESIGN (docs/model.md §24)
 * With body.gas the body's gross lift is no longer a constant (or a density-scaled) lift_N but
 * the buoyancy of a gas mass m_g at the air's pressure and at the air's temperature plus a
 * superheat (seed 004 eq 2-4, read as in sim/design.h):
 *   rho_g = rho_a (T_a / T_g) r,   T_g = T_a + superheat(t),
 *   r = P rho_g0 R_air 273.15 K / 101325 Pa + (1 - P)    (P the purity, rho_g0 the pure gas at
 *                                                        0 degC and 1 atm; the impure rest is air)
 *   V_g = min(V, m_g / rho_g),   lift = g (rho_a - rho_g) V_g,   ballonet fill = 1 - V_g / V
 * so below the pressure height (V_g < V: the ballonet takes up the difference) the lift is
 * g m_g (rho_a / rho_g - 1), independent of height and growing with the superheat; above it the
 * hull is full and the gas that no longer fits vents: after every step m_g <= rho_g V (the lost
 * gas does not come back when the body descends, the ballonet refills with air).
 * m_g is set at the start so that the lift at the initial height and superheat(0) is the
 * point's lift_N (the hull must hold that gas). The superheat is a constant or a series of
 * (t, K) points, linear between them, held beyond; it is read at the step's start (d->t).
 * T_a is the model atmosphere's (sim_atmosphere_temperature, ISA plus its offset) at the body's
 * node O; rho_a the density there (the air table). The ballonet's moving mass
 * (sim/ballonet.h) stays that of its initial air.
 */
#ifndef SIM_GAS_H
#define SIM_GAS_H

#include "sim/atmosphere.h"

struct sim_model;
struct sim_data;
struct sim_rigid;

#define SIM_GAS_SERIES_MAX 64     /* points of a superheat series (limit) */
#define SIM_GAS_HELIUM_STP 0.1786 /* helium at 0 degC and 101325 Pa (kg/m^3), 003 Table 1 */

typedef struct sim_gas_def {
  int enabled;                  /* 1: the lift follows the gas */
  double gas_density_stp_kg_m3; /* rho_g0 of the pure gas (kg/m^3), default helium 0.1786 */
  double purity;                /* volume fraction of lifting gas (-), (0, 1], default 1 */
  double superheat_K;           /* constant superheat (K) when n_series = 0 */
  int n_series;                 /* points of the superheat series, 0 = constant */
  double series_t_s[SIM_GAS_SERIES_MAX]; /* times (s), increasing */
  double series_K[SIM_GAS_SERIES_MAX];   /* superheat (K) */
} sim_gas_def;

sim_gas_def sim_default_gas_def(void);

/* The superheat at t (s) (K). */
double sim_gas_superheat(const sim_gas_def *g, double t);

/* The gas state of body r with gas mass m_g (kg) at air density rho_a (kg/m^3) and altitude
 * z_asl (m above sea level) at time t: lift (N), and into *fill the ballonet fill (-), into
 * *rho_g the gas density (kg/m^3), into *sh the superheat (K). */
double sim_gas_lift(const struct sim_model *m, const struct sim_rigid *r, double m_g, double rho_a,
                    double z_asl, double t, double *fill, double *rho_g, double *sh);

/* After a step: the gas that no longer fits vents (every gas body). */
void sim_gas_vent(const struct sim_model *m, struct sim_data *d);

#endif
