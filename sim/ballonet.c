/* sim/ballonet.c - ballonet geometry, pressure height, static shift (sim/ballonet.h). */
#include "sim/ballonet.h"

#include <math.h>

#include "sim/consts.h"
#include "sim/model.h"
#include "sim/quat.h"
#include "sim/rigid.h"

#define GEOM_N 2000 /* stations of the hull integrals (build time only) */

sim_ballonet_def sim_default_ballonet_def(void) {
  sim_ballonet_def b = {.air_fraction = 0.0,
                        .air_mass_kg = 0.0,
                        .gas_density_ratio = SIM_HELIUM_AIR_RATIO,
                        .frequency_hz = 0.0,
                        .spring_N_m = 0.0,
                        .damping_ratio = 0.1,
                        .extent_m = {0.0, 0.0}};
  return b;
}

/* Area below z = hz of a circle of radius r about z = 0 (m^2), and the first moment about
 * z = 0 (m^3). */
static void segment(double r, double hz, double *area, double *mz) {
  if (!(r > 0.0) || hz <= -r) {
    *area = *mz = 0.0;
    return;
  }
  if (hz >= r) {
    *area = SIM_PI * r * r;
    *mz = 0.0;
    return;
  }
  const double c = sqrt(r * r - hz * hz);
  *area = r * r * acos(-hz / r) + hz * c;
  *mz = -(2.0 / 3.0) * c * c * c; /* the segment below: its centroid is below the axis */
}

/* Volume below hz between the stations s0, s1 (m^3). */
static double volume_below(const sim_hull *h, double s0, double s1, double hz) {
  const double ds = (s1 - s0) / GEOM_N;
  double v = 0.0;
  for (int i = 0; i < GEOM_N; i++) {
    double a, mz;
    segment(sim_hull_radius(h, s0 + (i + 0.5) * ds), hz, &a, &mz);
    v += a * ds;
  }
  return v;
}

int sim_ballonet_geometry(const sim_hull *h, double f, const double extent[2],
                          sim_ballonet_geom *g) {
  if (!(f > 0.0 && f < 1.0)) return -1;
  const double L = h->length_m;
  double s0 = extent[0], s1 = extent[1];
  if (s0 == 0.0 && s1 == 0.0) {
    s0 = 0.25 * L;
    s1 = 0.75 * L;
  }
  if (!(s0 >= 0.0 && s1 > s0 && s1 <= L)) return -1;
  const double target = f * h->volume_m3, R = h->max_radius_m;
  if (!(volume_below(h, s0, s1, R) > target)) return -1; /* it does not fit */
  double lo = -R, hi = R;
  for (int it = 0; it < 80; it++) { /* bisection on the interface height */
    double mid = 0.5 * (lo + hi);
    if (volume_below(h, s0, s1, mid) < target)
      lo = mid;
    else
      hi = mid;
  }
  const double hz = 0.5 * (lo + hi), ds = (s1 - s0) / GEOM_N;
  double v = 0.0, mx = 0.0, mzs = 0.0;
  for (int i = 0; i < GEOM_N; i++) {
    const double s = s0 + (i + 0.5) * ds, x = h->x_cb_m - s; /* body x relative to B */
    double a, mz;
    segment(sim_hull_radius(h, s), hz, &a, &mz);
    v += a * ds;
    mx += a * x * ds;
    mzs += mz * ds;
  }
  const double xc = mx / v;
  double inertia = 0.0;
  for (int i = 0; i < GEOM_N; i++) {
    const double s = s0 + (i + 0.5) * ds, x = h->x_cb_m - s, r = sim_hull_radius(h, s);
    if (r > fabs(hz)) inertia += 2.0 * sqrt(r * r - hz * hz) * (x - xc) * (x - xc) * ds;
  }
  g->interface_z_m = hz;
  g->centroid_m[0] = xc;
  g->centroid_m[1] = mzs / v;
  g->bm_m = inertia / v;
  g->volume_m3 = v;
  return 0;
}

double sim_ballonet_pressure_height(const sim_atmosphere_def *a, double h0, double f) {
  const double target = (1.0 - f) * sim_atmosphere_density(a, h0);
  double lo = h0, hi = SIM_ISA_CEILING_M;
  if (sim_atmosphere_density(a, hi) > target) return hi;
  for (int it = 0; it < 80; it++) {
    double mid = 0.5 * (lo + hi);
    if (sim_atmosphere_density(a, mid) > target)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

double sim_ballonet_spring(const sim_rigid *r, double s, double *energy) {
  double f = -r->bal_k * s, e = 0.5 * r->bal_k * s * s, over = fabs(s) - r->bal_slim;
  if (over > 0.0) {
    f -= copysign(r->bal_kstop * over, s);
    e += 0.5 * r->bal_kstop * over * over;
  }
  if (energy) *energy = e;
  return f;
}

void sim_ballonet_set_equilibrium(const sim_model *m, double *y) {
  for (int i = 0; i < m->n_rigid; i++) {
    const sim_rigid *r = &m->rigids[i];
    if (!r->bal_on) continue;
    double rot[9];
    sim_quat_to_matrix(y + r->y0, rot);
    /* e_x . (m_s g_b) = k s (+ the end stop), g_b = R^T (0, 0, -g): its x is -g R[2][0] */
    const double fx = -r->bal_m * m->gravity * rot[6];
    double s = fx / r->bal_k;
    if (fabs(s) > r->bal_slim)
      s = (fx + copysign(r->bal_kstop * r->bal_slim, fx)) / (r->bal_k + r->bal_kstop);
    y[r->bal_y] = s;
    y[r->bal_y + 1] = 0.0;
  }
}
