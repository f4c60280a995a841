/* sim/gas.c - lift from the gas (sim/gas.h). */
#include "sim/gas.h"

#include <math.h>

#include "sim/consts.h"
#include "sim/model.h"
#include "sim/rigid.h"

sim_gas_def sim_default_gas_def(void) {
  sim_gas_def g = {0};
  g.gas_density_stp_kg_m3 = SIM_GAS_HELIUM_STP;
  g.purity = 1.0;
  return g;
}

double sim_gas_superheat(const sim_gas_def *g, double t) {
  if (g->n_series <= 0) return g->superheat_K;
  if (!(t > g->series_t_s[0])) return g->series_K[0];
  for (int i = 1; i < g->n_series; i++)
    if (t <= g->series_t_s[i]) {
      double w = (t - g->series_t_s[i - 1]) / (g->series_t_s[i] - g->series_t_s[i - 1]);
      return g->series_K[i - 1] + w * (g->series_K[i] - g->series_K[i - 1]);
    }
  return g->series_K[g->n_series - 1];
}

double sim_gas_lift(const sim_model *m, const sim_rigid *r, double m_g, double rho_a, double z_asl,
                    double t, double *fill, double *rho_g, double *sh) {
  const double ta = sim_atmosphere_temperature(&m->atmosphere, z_asl);
  const double s = sim_gas_superheat(&r->gas, t), tg = ta + s;
  const double rg = rho_a * (ta / tg) * r->gas_ratio;
  double vg = m_g / rg;
  if (vg > r->gas_volume) vg = r->gas_volume;
  if (fill) *fill = 1.0 - vg / r->gas_volume;
  if (rho_g) *rho_g = rg;
  if (sh) *sh = s;
  return m->gravity * (rho_a - rg) * vg;
}

void sim_gas_vent(const sim_model *m, sim_data *d) {
  for (int i = 0; i < m->n_rigid; i++) {
    const sim_rigid *r = &m->rigids[i];
    if (!r->gas_on) continue;
    const double z = d->y[3 * r->node + 2];
    double rho_a, rg;
    sim_model_air(m, z, &rho_a, NULL, NULL);
    sim_gas_lift(m, r, d->gas_mass[i], rho_a, z + m->atmosphere.site_altitude_m, d->t, NULL, &rg,
                 NULL);
    const double full = rg * r->gas_volume;
    if (d->gas_mass[i] > full) d->gas_mass[i] = full;
  }
}
