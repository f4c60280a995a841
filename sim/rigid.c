/* sim/rigid.c - 6-DOF rigid body (streamlined aerostat); equations in sim/rigid.h and
 * docs/model.md §16. */
#include "sim/rigid.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sim/consts.h"
#include "sim/quat.h"

#if defined(__x86_64__) && !defined(SIM_NO_AVX2)
#include <immintrin.h>
#define SIM_RIGID_AVX2 1 /* the AVX2 body kernel (derivative_avx2), chosen by m->simd */
#else
#define SIM_RIGID_AVX2 0
#endif

#define QUAT_GAIN 10.0  /* restoring rate of |q| (1/s) */
#define TINY_V2   1e-12 /* (m/s)^2 below which the air loads vanish */

sim_rigid_def sim_default_rigid_def(void) {
  sim_rigid_def r;
  memset(&r, 0, sizeof r);
  r.hull = sim_default_hull_def();
  r.aero = sim_default_aero_def();
  r.aero.model = SIM_AERO_JONES_DELAURIER;
  r.yaw_into_wind = 1;
  r.added_mass = 1;
  r.aerodynamics = 1;
  r.ballonet = sim_default_ballonet_def();
  r.gas = sim_default_gas_def();
  return r;
}

double sim_rigid_trim_cg_x(double weight_N, double lift_N, const double a[3], double gz,
                           double theta) {
  double ct = cos(theta), st = sin(theta);
  double xa = a[0] * ct - a[2] * st;
  double xg = weight_N != 0.0 ? -xa * (lift_N - weight_N) / weight_N : 0.0;
  return (xg + gz * st) / ct;
}

/* Adds T^T diag(A, B) T at offset r (T = [I, -[r]x; 0, I]) to the 6x6 matrix m. */
static void add_inertia_at(double *m6, const double a[3], const double b[9], const double r[3]) {
  double rx[9] = {0, -r[2], r[1], r[2], 0, -r[0], -r[1], r[0], 0}; /* [r]x */
  double ar[9], rar[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      ar[3 * i + j] = a[i] * rx[3 * i + j]; /* A [r]x */
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      double s = 0.0;
      for (int k = 0; k < 3; k++)
        s += rx[3 * i + k] * ar[3 * k + j];
      rar[3 * i + j] = s; /* [r]x A [r]x */
    }
  for (int i = 0; i < 3; i++) {
    m6[6 * i + i] += a[i];
    for (int j = 0; j < 3; j++) {
      m6[6 * i + 3 + j] -= ar[3 * i + j];   /* -A [r]x */
      m6[6 * (3 + j) + i] -= ar[3 * i + j]; /* its transpose [r]x A */
      m6[6 * (3 + i) + 3 + j] += b[3 * i + j] - rar[3 * i + j];
    }
  }
}

/* The hull's rotary constants (docs/model.md §16): the Jones-DeLaurier terms integrated
 * with the crossflow of a rotating hull, v_c(s) = v_c(B) + (x_B - s) omega_t, instead of a
 * uniform one. Potential part up to x_h: F = -rho v_x dk eta [A v_c] at x_h, M_nose =
 * rho v_x dk eta e_x x int s d(A v_c); crossflow part over the hull with |v_c| of B. */
static void hull_rotary(const sim_hull *h, double dk_eta, double cdc, double rf[2], double rm[2]) {
  const int n = 4096;
  double xh = h->x_h_m, xb = h->x_cb_m, L = h->length_m;
  double vol_h = 0.0, k_h = 0.0, j1 = 0.0, j2 = 0.0, j3 = 0.0;
  for (int i = 0; i < n; i++) { /* midpoint rule; build time only */
    double s = (i + 0.5) * xh / n, rr = sim_hull_radius(h, s), a = SIM_PI * rr * rr;
    vol_h += a * xh / n;
    k_h += a * s * xh / n;
    double t = (i + 0.5) * L / n, rt = sim_hull_radius(h, t);
    j1 += 2.0 * rt * L / n;
    j2 += 2.0 * rt * t * L / n;
    j3 += 2.0 * rt * t * t * L / n;
  }
  double rh = sim_hull_radius(h, xh), ah = SIM_PI * rh * rh;
  rf[0] = dk_eta * ah * (xb - xh);
  rm[0] = dk_eta * (xh * ah * (xb - xh) - xb * vol_h + k_h);
  rf[1] = cdc * (xb * j1 - j2);
  rm[1] = cdc * (xb * j2 - j3);
}

#define bad(err, ...) sim_error_set(err, SIM_EINVAL, 0.0, where, __VA_ARGS__)

/* The ballonet of body r (sim/ballonet.h): geometry, moving mass, spring, damper, pressure
 * height. Nothing when the definition has no air. */
static int build_ballonet(const sim_model *m, const sim_point_def *p, const sim_rigid_def *def,
                          sim_rigid *r, sim_error *err, const char *where) {
  const sim_ballonet_def *b = &def->ballonet;
  if (b->air_fraction == 0.0 && b->air_mass_kg == 0.0) return 0;
  if (!isfinite(b->air_fraction) || !isfinite(b->air_mass_kg) || !isfinite(b->frequency_hz) ||
      !isfinite(b->spring_N_m) || !isfinite(b->damping_ratio) || !isfinite(b->gas_density_ratio) ||
      b->frequency_hz < 0.0 || b->spring_N_m < 0.0 || b->damping_ratio < 0.0 ||
      !(b->gas_density_ratio >= 0.0 && b->gas_density_ratio < 1.0))
    return bad(err, "ballonet values must be finite and >= 0, the gas density ratio below 1");
  double f =
      b->air_mass_kg > 0.0 ? b->air_mass_kg / (r->rho0 * r->hull.volume_m3) : b->air_fraction;
  if (!(f > 0.0 && f <= 0.9))
    return bad(err, "ballonet air volume fraction %.4g outside (0, 0.9]", f);
  sim_ballonet_geom g;
  if (sim_ballonet_geometry(&r->hull, f, b->extent_m, &g))
    return bad(err,
               "the ballonet air (%.4g of the hull) does not fit between its ends (stations "
               "%.4g..%.4g m; 0 0: the middle half of the hull)",
               f, b->extent_m[0], b->extent_m[1]);
  r->bal_on = 1;
  r->bal_fraction = f;
  r->bal_volume = g.volume_m3;
  r->bal_bm = g.bm_m;
  r->bal_m = r->rho0 * g.volume_m3 * (1.0 - b->gas_density_ratio);
  if (!(r->bal_m < r->mass))
    return bad(err, "the ballonet's moving mass %.6g kg is not below the body's mass %.6g kg",
               r->bal_m, r->mass);
  r->bal_r0[0] = g.centroid_m[0] + r->r_b[0];
  r->bal_r0[1] = r->r_b[1];
  r->bal_r0[2] = g.centroid_m[1] + r->r_b[2];
  if (b->spring_N_m > 0.0)
    r->bal_k = b->spring_N_m;
  else if (b->frequency_hz > 0.0)
    r->bal_k = r->bal_m * (2.0 * SIM_PI * b->frequency_hz) * (2.0 * SIM_PI * b->frequency_hz);
  else
    r->bal_k = r->bal_m * m->gravity / g.bm_m;
  if (!(r->bal_k > 0.0))
    return bad(err, "the ballonet needs a spring: give frequency_hz or spring_N_m (no gravity)");
  r->bal_c = 2.0 * b->damping_ratio * sqrt(r->bal_k * r->bal_m);
  const double lb = b->extent_m[0] == 0.0 && b->extent_m[1] == 0.0
                        ? 0.5 * r->hull.length_m
                        : b->extent_m[1] - b->extent_m[0];
  r->bal_slim = 0.3 * lb;
  r->bal_kstop = 100.0 * r->bal_k;
  for (int a = 0; a < 6; a++)
    for (int c = 0; c < 6; c++)
      r->bal_a7[7 * a + c] = r->m6[6 * a + c];
  const double ms = r->bal_m, bb[6] = {ms, 0.0, 0.0, 0.0, ms * r->bal_r0[2], -ms * r->bal_r0[1]};
  for (int a = 0; a < 6; a++) /* m_s (e_x, r x e_x): r x e_x does not depend on s */
    r->bal_a7[7 * a + 6] = r->bal_a7[7 * 6 + a] = bb[a];
  r->bal_a7[48] = ms;
  r->bal_pressure_height =
      sim_ballonet_pressure_height(&m->atmosphere, p->pos_m[2] + m->atmosphere.site_altitude_m, f);
  return 0;
}

/* The lifting gas of body r (sim/gas.h): its mass from lift_N at the start, the pressure
 * height. Nothing when the definition has no gas. */
static int build_gas(const sim_model *m, const sim_point_def *p, const sim_rigid_def *def,
                     sim_rigid *r, sim_error *err, const char *where) {
  const sim_gas_def *g = &def->gas;
  if (!g->enabled) return 0;
  if (!(g->purity > 0.0 && g->purity <= 1.0) || !(g->gas_density_stp_kg_m3 > 0.0) ||
      !isfinite(g->gas_density_stp_kg_m3) || !isfinite(g->superheat_K) || g->n_series < 0 ||
      g->n_series > SIM_GAS_SERIES_MAX)
    return bad(err, "gas: purity in (0, 1], a positive gas density, a finite superheat");
  for (int i = 0; i < g->n_series; i++)
    if (!isfinite(g->series_t_s[i]) || !isfinite(g->series_K[i]) ||
        (i && !(g->series_t_s[i] > g->series_t_s[i - 1])))
      return bad(err, "gas: the superheat series' times must increase");
  if (p->lift_scales_with_density)
    return bad(err, "gas: the lift follows the gas; lift_scales_with_density does not apply");
  r->gas_on = 1;
  r->gas = *g;
  r->gas_ratio = g->purity * g->gas_density_stp_kg_m3 * SIM_ISA_R_J_KGK * 273.15 / SIM_ISA_P0_PA +
                 (1.0 - g->purity);
  r->gas_volume = r->hull.volume_m3;
  const double z0 = p->pos_m[2] + m->atmosphere.site_altitude_m;
  const double ta = sim_atmosphere_temperature(&m->atmosphere, z0), s0 = sim_gas_superheat(g, 0.0);
  const double rg = r->rho0 * ta / (ta + s0) * r->gas_ratio;
  const double vg = r->lift / (m->gravity * (r->rho0 - rg));
  if (!(rg < r->rho0) || !(vg > 0.0) || !(vg <= r->gas_volume))
    return bad(err,
               "gas: lift_N %.6g N needs %.6g m^3 of gas at the initial height, the hull holds "
               "%.6g m^3",
               r->lift, vg, r->gas_volume);
  r->gas_mass0 = rg * vg;
  double lo = z0, hi = SIM_ISA_CEILING_M;
  for (int it = 0; it < 80; it++) { /* where rho_g(h) V = m_g */
    double mid = 0.5 * (lo + hi), t = sim_atmosphere_temperature(&m->atmosphere, mid);
    double rgh = sim_atmosphere_density(&m->atmosphere, mid) * t / (t + s0) * r->gas_ratio;
    if (rgh * r->gas_volume > r->gas_mass0)
      lo = mid;
    else
      hi = mid;
  }
  r->gas_pressure_height = 0.5 * (lo + hi);
  return 0;
}

int sim_rigid_build(const sim_model *m, int point, const sim_rigid_def *def, sim_rigid *r,
                    sim_error *err) {
  const sim_point_def *p = &m->points[point];
  char where[SIM_NAME_MAX + 16];
  snprintf(where, sizeof where, "point '%s' body", p->name);
  memset(r, 0, sizeof *r);
  r->point = point;
  r->node = m->point_node[point];
  if (!(p->mass_kg > 0.0)) return bad(err, "a rigid body needs mass_kg > 0");
  for (int j = 0; j < 3; j++)
    if (!isfinite(def->cg_m[j]) || !isfinite(def->attach_m[j]) || !isfinite(def->euler0_rad[j]) ||
        !isfinite(def->inertia_kg_m2[j]))
      return bad(err, "cg, attachment, attitude and inertia must be finite");
  int rc = sim_hull_build(&def->hull, &r->hull, err);
  if (rc) return rc;
  const sim_hull *h = &r->hull;
  double rho0, nu0;
  sim_model_air(m, p->pos_m[2], &rho0, NULL, &nu0);
  r->rho0 = rho0;
  r->mass = p->mass_kg;
  r->lift = p->lift_N;
  r->rho_ref = p->lift_scales_with_density ? rho0 : 0.0;
  r->aero_on = def->aerodynamics != 0;
  r->use_table = def->coef_table != NULL;
  if (r->use_table) {
    rc = sim_coef_table_check(def->coef_table, err);
    if (rc) return rc;
    r->table = *def->coef_table;
  }
  for (int j = 0; j < 3; j++) {
    r->r_b[j] = -def->attach_m[j];
    r->r_g[j] = def->cg_m[j] - def->attach_m[j];
    r->r_nose[j] = (j == 0 ? h->x_cb_m : 0.0) - def->attach_m[j];
  }
  /* harness attachment points (names checked by sim_model_create) */
  if (def->n_attach < 0 || def->n_attach > SIM_RIGID_MAX_ATTACH)
    return bad(err, "a body has 0..%d attachment points", SIM_RIGID_MAX_ATTACH);
  r->n_attach = def->n_attach;
  for (int k = 0; k < r->n_attach; k++) {
    const double *a = def->attach[k].pos_m;
    double dist = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (!(dist <= SIM_RIGID_ATTACH_REACH * h->length_m))
      return bad(err,
                 "attachment point '%s' is %.4g m from the centre of buoyancy; at most %g hull "
                 "lengths (%.4g m)",
                 def->attach[k].name, dist, SIM_RIGID_ATTACH_REACH,
                 SIM_RIGID_ATTACH_REACH * h->length_m);
    for (int j = 0; j < 3; j++)
      r->attach_r[k][j] = a[j] - def->attach_m[j];
  }
  if (!(def->harness_cda_m2 >= 0.0) || !isfinite(def->harness_cda_m2))
    return bad(err, "harness drag area must be finite and >= 0 m^2");
  r->harness_cda = def->harness_cda_m2;
  /* aerodynamics: a hull-only model, the fins per fin; zero-lift drag at a reference
   * Reynolds number (the larger of the mean wind and 10 m/s at the initial height) */
  double re_ref = fmax(fabs(m->wind.speed_m_s), 10.0) / nu0;
  sim_aero full;
  rc = sim_aero_build(&def->aero, h, &full, err);
  if (rc) return rc;
  sim_aero_def hd = def->aero;
  hd.n_fins = 0;
  hd.hull_cd0 = sim_aero_hull_cd0(&full, re_ref);
  rc = sim_aero_build(&hd, h, &r->aero, err);
  if (rc) return rc;
  /* the hull's coefficients of 000 eq 12 folded into constants (sim/aero.c eval_core) */
  const sim_aero *ha = &r->aero;
  r->hull_jd = def->aero.model == SIM_AERO_JONES_DELAURIER;
  r->hull_kn[0] = ha->dk * ha->eta_k * ha->I1_m2;
  r->hull_kn[1] = def->aero.hull_crossflow_cd * ha->J1_m2;
  r->hull_km[0] = ha->dk * ha->eta_k * ha->I3_m3;
  r->hull_km[1] = def->aero.hull_crossflow_cd * ha->J2_m3;
  r->hull_ka0 = hd.hull_cd0 * ha->ref_area_m2;
  hull_rotary(h, ha->dk * ha->eta_k, def->aero.hull_crossflow_cd, r->hull_rf, r->hull_rm);
  r->n_fins = r->hull_jd ? def->aero.n_fins : 0;
  for (int i = 0; i < r->n_fins; i++) {
    const sim_fin_def *f = &def->aero.fins[i];
    double ph = f->dihedral_rad, rad = sim_hull_radius(h, f->x_ac_m) + 0.5 * f->span_m;
    double c = cos(ph), s = sin(ph);
    r->fin_r[i][0] = h->x_cb_m - f->x_ac_m - def->attach_m[0];
    r->fin_r[i][1] = rad * c - def->attach_m[1];
    r->fin_r[i][2] = rad * s - def->attach_m[2];
    r->fin_n[i][0] = 0.0;
    r->fin_n[i][1] = -s;
    r->fin_n[i][2] = c;
    sim_vec3_cross(r->fin_r[i], (const double[3]){1.0, 0.0, 0.0}, r->fin_m[i]);
    sim_vec3_cross(r->fin_r[i], r->fin_n[i], r->fin_m[i] + 3);
    r->fin_area[i] = f->area_m2;
    r->fin_cna[i] = full.eta_f * full.fin_cna[i];
    r->fin_cdc[i] = full.eta_f * def->aero.fin_crossflow_cd;
    r->fin_cd0[i] = sim_aero_fin_cd0(&full, i, re_ref);
    r->fin_kdi[i] = full.fin_kdi[i];
  }
  r->fin_stall_s2 = full.fin_stall_s2;
  r->fin_stall_ids2 = full.fin_stall_ids2;
  for (int i = 0; i < r->n_fins; i++) { /* the same constants, structure of arrays */
    double(*c)[SIM_AERO_MAX_FINS] = r->fin_soa;
    c[SIM_RIGID_FIN_RY][i] = r->fin_r[i][1];
    c[SIM_RIGID_FIN_RZ][i] = r->fin_r[i][2];
    c[SIM_RIGID_FIN_NY][i] = r->fin_n[i][1];
    c[SIM_RIGID_FIN_NZ][i] = r->fin_n[i][2];
    for (int j = 0; j < 3; j++) {
      c[SIM_RIGID_FIN_AX + j][i] = r->fin_m[i][j];
      c[SIM_RIGID_FIN_AN + j][i] = r->fin_m[i][3 + j];
    }
    c[SIM_RIGID_FIN_AREA][i] = r->fin_area[i];
    c[SIM_RIGID_FIN_CNA][i] = r->fin_cna[i];
    c[SIM_RIGID_FIN_CDC][i] = r->fin_cdc[i];
    c[SIM_RIGID_FIN_CD0][i] = r->fin_cd0[i];
    c[SIM_RIGID_FIN_KDI][i] = r->fin_kdi[i];
  }
  /* mass matrix about O: real mass at G, apparent mass at B */
  double a_sph = 0.5 * h->length_m, vol = h->volume_m3;
  double b_sph = sqrt(3.0 * vol / (4.0 * SIM_PI * a_sph));
  double ig[3];
  for (int j = 0; j < 3; j++) {
    double dflt =
        j == 0 ? 0.4 * r->mass * b_sph * b_sph : 0.2 * r->mass * (a_sph * a_sph + b_sph * b_sph);
    ig[j] = def->inertia_kg_m2[j] > 0.0 ? def->inertia_kg_m2[j] : dflt;
  }
  double mm[3] = {r->mass, r->mass, r->mass};
  double bg[9] = {ig[0], 0, 0, 0, ig[1], 0, 0, 0, ig[2]};
  memset(r->m6, 0, sizeof r->m6);
  add_inertia_at(r->m6, mm, bg, r->r_g);
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      r->i_o[3 * i + j] = r->i_o_t[3 * j + i] = r->m6[6 * (3 + i) + 3 + j];
  if (def->added_mass) {
    double mv = rho0 * vol, is = 0.2 * mv * (a_sph * a_sph + b_sph * b_sph);
    double aa[3] = {h->k1 * mv, h->k3 * mv, h->k3 * mv};
    double bb[9] = {0, 0, 0, 0, h->k_rot * is, 0, 0, 0, h->k_rot * is};
    add_inertia_at(r->m6, aa, bb, r->r_b);
  }
  /* initial attitude */
  double psi = def->euler0_rad[0];
  if (def->yaw_into_wind) psi = atan2(-m->wind_dir[1], -m->wind_dir[0]);
  sim_quat_from_euler(psi, def->euler0_rad[1], def->euler0_rad[2], r->q0);
  rc = build_ballonet(m, p, def, r, err, where);
  return rc ? rc : build_gas(m, p, def, r, err, where);
}

/* Index and weight of x in the increasing grid g (n stations), end values held. */
static int grid_pos(const double *g, int n, double x, double *wt) {
  if (n < 2 || !(x > g[0])) {
    *wt = 0.0;
    return 0;
  }
  if (x >= g[n - 1]) {
    *wt = 1.0;
    return n - 2;
  }
  int lo = 0, hi = n - 1;
  while (hi - lo > 1) {
    int mid = (lo + hi) / 2;
    if (g[mid] <= x)
      lo = mid;
    else
      hi = mid;
  }
  *wt = (x - g[lo]) / (g[lo + 1] - g[lo]);
  return lo;
}

/* Where (alpha, beta) falls in table t: the corner indices and bilinear weights. */
typedef struct coef_cell {
  int lo, hi;    /* [ib n_alpha + ia] of (ia, ib) and of (ia, ib + 1) (ib when one station) */
  double wa, wb; /* weights of ia + 1 and ib + 1 (-) */
} coef_cell;

static coef_cell coef_locate(const sim_coef_table *t, double alpha, double beta) {
  coef_cell k;
  int ia = grid_pos(t->alpha_rad, t->n_alpha, alpha, &k.wa);
  int ib = grid_pos(t->beta_rad, t->n_beta, beta, &k.wb);
  k.lo = ib * t->n_alpha + ia;
  k.hi = (t->n_beta > 1 ? ib + 1 : ib) * t->n_alpha + ia;
  return k;
}

static inline double coef_at(const coef_cell *k, const double *v) {
  double lo = (1.0 - k->wa) * v[k->lo] + k->wa * v[k->lo + 1];
  double hi = (1.0 - k->wa) * v[k->hi] + k->wa * v[k->hi + 1];
  return (1.0 - k->wb) * lo + k->wb * hi;
}

void sim_coef_table_eval(const sim_coef_table *t, double alpha, double beta, double *c) {
  const coef_cell k = coef_locate(t, alpha, beta);
  for (int j = 0; j < SIM_COEF_N; j++)
    c[j] = coef_at(&k, t->c[j]);
}

void sim_coef_table_eval_rates(const sim_coef_table *t, double alpha, double beta, double *cr) {
  const coef_cell k = coef_locate(t, alpha, beta);
  for (int j = 0; j < SIM_COEF_NRATE; j++)
    cr[j] = t->rate_mask & (1 << j) ? coef_at(&k, t->rate[j]) : 0.0;
}

int sim_coef_table_check(const sim_coef_table *t, sim_error *err) {
  const char *where = "coefficient table";
  if (t->n_alpha < 2 || t->n_alpha > SIM_COEF_MAX_ALPHA)
    return bad(err, "a coefficient table needs 2..%d alpha stations", SIM_COEF_MAX_ALPHA);
  if (t->n_beta < 1 || t->n_beta > SIM_COEF_MAX_BETA)
    return bad(err, "a coefficient table needs 1..%d beta stations", SIM_COEF_MAX_BETA);
  for (int i = 0; i < t->n_alpha; i++)
    if (!(fabs(t->alpha_rad[i]) <= SIM_PI + 1e-12) ||
        (i && !(t->alpha_rad[i] > t->alpha_rad[i - 1])))
      return bad(err, "table alpha must increase strictly within -180..180 deg");
  for (int i = 0; i < t->n_beta; i++)
    if (!(fabs(t->beta_rad[i]) <= 0.5 * SIM_PI + 1e-12) ||
        (i && !(t->beta_rad[i] > t->beta_rad[i - 1])))
      return bad(err, "table beta must increase strictly within -90..90 deg");
  if (!(t->ref_area_m2 > 0.0) || !isfinite(t->ref_area_m2) || !(t->ref_length_m > 0.0) ||
      !isfinite(t->ref_length_m))
    return bad(err, "table reference area and length must be positive");
  for (int k = 0; k < SIM_COEF_N; k++)
    for (int i = 0; i < t->n_alpha * t->n_beta; i++)
      if (!isfinite(t->c[k][i])) return bad(err, "table coefficients must be finite");
  if (t->rate_mask & ~SIM_COEF_RATES_ALL)
    return bad(err, "table rate_mask has bits beyond the %d rate coefficients", SIM_COEF_NRATE);
  for (int k = 0; k < SIM_COEF_NRATE; k++)
    for (int i = 0; (t->rate_mask & (1 << k)) && i < t->n_alpha * t->n_beta; i++)
      if (!isfinite(t->rate[k][i])) return bad(err, "table rate coefficients must be finite");
  return 0;
}

/* Rate coefficient j adds to static coefficient rate_coef[j] in proportion to the
 * nondimensional rate rate_axis[j] (0 p^, 1 q^ nose-up, 2 r^); sim/rigid.h. */
static const int rate_coef[SIM_COEF_NRATE] = {SIM_COEF_CX, SIM_COEF_CX, SIM_COEF_CY, SIM_COEF_CZ,
                                              SIM_COEF_CL, SIM_COEF_CM, SIM_COEF_CN};
static const int rate_axis[SIM_COEF_NRATE] = {1, 2, 2, 1, 0, 1, 2};

/* Loads from the table at B's air velocity vb (body) and the body rates w, moments about O. */
static void table_loads(const sim_rigid *r, double rho, const double vb[3], const double w[3],
                        double f[3], double mo[3]) {
  double v2 = vb[0] * vb[0] + vb[1] * vb[1] + vb[2] * vb[2];
  if (!(v2 > TINY_V2)) return;
  const sim_coef_table *tb = &r->table;
  double vv = sqrt(v2), c[SIM_COEF_N], t[3];
  double alpha = atan2(-vb[2], vb[0]), beta = asin(fmax(-1.0, fmin(1.0, -vb[1] / vv)));
  const coef_cell k = coef_locate(tb, alpha, beta);
  for (int j = 0; j < SIM_COEF_N; j++)
    c[j] = coef_at(&k, tb->c[j]);
  if (tb->rate_mask) { /* p^, q^ (nose-up), r^ = rate l / (2 V) */
    const double h = 0.5 * tb->ref_length_m / vv, hat[3] = {h * w[0], -h * w[1], h * w[2]};
    for (int j = 0; j < SIM_COEF_NRATE; j++)
      if (tb->rate_mask & (1 << j)) c[rate_coef[j]] += coef_at(&k, tb->rate[j]) * hat[rate_axis[j]];
  }
  double qs = 0.5 * rho * v2 * tb->ref_area_m2, ql = qs * tb->ref_length_m;
  f[0] = -qs * c[SIM_COEF_CX];
  f[1] = qs * c[SIM_COEF_CY];
  f[2] = qs * c[SIM_COEF_CZ];
  sim_vec3_cross(r->r_b, f, t);
  mo[0] = t[0] + ql * c[SIM_COEF_CL];
  mo[1] = t[1] - ql * c[SIM_COEF_CM];
  mo[2] = t[2] + ql * c[SIM_COEF_CN];
}

/* max(x, 0) as fmax(0, x) (NaN -> 0) but inlined: fmax is a libm call without -ffast-math. */
static inline double pos0(double x) {
  return x > 0.0 ? x : 0.0;
}

/* The hull's air loads on body r (sim_rigid_air_loads' arguments) into f, mo (set, not added);
 * with a coefficient table the whole body's, and the return is 1 (no fins to add). */
static inline int hull_loads(const sim_rigid *r, double rho, const double v[3], const double w[3],
                             double f[3], double mo[3]) {
  double vb[3], t[3];
  f[0] = f[1] = f[2] = 0.0;
  mo[0] = mo[1] = mo[2] = 0.0;
  /* hull, in the plane of total incidence at B */
  sim_vec3_cross(w, r->r_b, vb);
  vb[0] += v[0];
  vb[1] += v[1];
  vb[2] += v[2];
  if (r->use_table) {
    table_loads(r, rho, vb, w, f, mo);
    return 1;
  }
  double c2 = vb[1] * vb[1] + vb[2] * vb[2], v2 = vb[0] * vb[0] + c2;
  if (v2 > TINY_V2) {
    double vv = sqrt(v2), cc = sqrt(c2), en1 = 0.0, en2 = 1.0, hq = 0.5 * rho, fn, fa, mn;
    if (cc > 1e-9 * vv) {
      double ic = 1.0 / cc;
      en1 = -vb[1] * ic;
      en2 = -vb[2] * ic;
    }
    if (r->hull_jd) {
      /* q sin 2a = rho v_x |v_yz|, q sin^2 a = 1/2 rho |v_yz|^2, q cos a |cos a| likewise */
      double iv = 1.0 / vv, ca = vb[0] * iv, ch = sqrt(pos0(0.5 * (1.0 + ca)));
      double sh = sqrt(pos0(0.5 * (1.0 - ca))), s2 = 2.0 * hq * vb[0] * cc, x2 = hq * c2;
      fn = r->hull_kn[0] * s2 * ch + r->hull_kn[1] * x2;
      fa = r->hull_ka0 * hq * vb[0] * fabs(vb[0]) - r->hull_kn[0] * s2 * sh;
      mn = -(r->hull_km[0] * s2 * ch + r->hull_km[1] * x2);
      /* rotary terms: the crossflow varies along the rotating hull (omega_t = (0, r, -q)) */
      double cp = 2.0 * hq * vb[0] * ch, cf = hq * cc;
      double kf = cp * r->hull_rf[0] + cf * r->hull_rf[1],
             km = cp * r->hull_rm[0] + cf * r->hull_rm[1];
      double fr[3] = {0.0, -kf * w[2], kf * w[1]};
      sim_vec3_cross(r->r_nose, fr, t);
      f[1] += fr[1];
      f[2] += fr[2];
      mo[0] += t[0];
      mo[1] += t[1] + km * w[1];
      mo[2] += t[2] + km * w[2];
    } else {
      sim_aero_coef co;
      sim_aero_eval_sc(&r->aero, cc / vv, vb[0] / vv, 0.0, &co);
      double qs = hq * v2 * r->aero.ref_area_m2;
      fn = qs * co.cz;
      fa = qs * co.cx;
      mn = qs * r->aero.length_m * co.cm;
    }
    double fh[3] = {-fa, fn * en1, fn * en2};
    sim_vec3_cross(r->r_nose, fh, t);
    f[0] += fh[0];
    f[1] += fh[1];
    f[2] += fh[2];
    mo[0] += t[0];
    mo[1] += t[1] - mn * en2;
    mo[2] += t[2] + mn * en1;
  }
  return 0;
}

/* The fins' air loads on body r added to f, mo (sim_rigid_air_loads' arguments). */
static inline void fin_loads(const sim_rigid *r, double rho, const double v[3], const double w[3],
                             double f[3], double mo[3]) {
  /* fins, each in its local flow (omega x r: rotational damping); with v_i = v + w x r_i,
   * v_i.x = v_x + (w x r_i)_x, v_i.n = v.n + w.(r_i x n) and the moment
   * r_i x F_i = fx (r_i x e_x) + fn (r_i x n) */
  const double hr = 0.5 * rho;
  for (int i = 0; i < r->n_fins; i++) {
    const double *ri = r->fin_r[i], *ni = r->fin_n[i], *ax = r->fin_m[i], *an = ax + 3;
    double vx = v[0] + w[1] * ri[2] - w[2] * ri[1];
    double vn = v[1] * ni[1] + v[2] * ni[2] + w[0] * an[0] + w[1] * an[1] + w[2] * an[2];
    double fx, fn, hs = hr * r->fin_area[i];
    /* in the fin's (e_x, n_i) plane: sim/aero.h, one square root when it carries lift */
    sim_aero_fin_force(r->fin_cna[i], r->fin_cdc[i], r->fin_cd0[i], r->fin_kdi[i], r->fin_stall_s2,
                       r->fin_stall_ids2, vx, vn, &fx, &fn);
    fx *= hs;
    fn *= hs;
    f[0] += fx;
    f[1] += fn * ni[1];
    f[2] += fn * ni[2];
    for (int j = 0; j < 3; j++)
      mo[j] += fx * ax[j] + fn * an[j];
  }
}

void sim_rigid_air_loads(const sim_rigid *r, double rho, const double v[3], const double w[3],
                         double f[3], double mo[3]) {
  if (!hull_loads(r, rho, v, w, f, mo)) fin_loads(r, rho, v, w, f, mo);
}

/* Solves the symmetric positive definite 7x7 system a x = b in place (Cholesky): the body and
 * its ballonet (sim/ballonet.h). */
static void chol7(double *a, double *b) {
  enum { N = 7 };
  double il[N];
#pragma GCC unroll 8
  for (int j = 0; j < N; j++) {
    double s = a[N * j + j];
#pragma GCC unroll 8
    for (int k = 0; k < j; k++)
      s -= a[N * j + k] * a[N * j + k];
    il[j] = 1.0 / sqrt(s);
#pragma GCC unroll 8
    for (int i = j + 1; i < N; i++) {
      double t = a[N * i + j];
#pragma GCC unroll 8
      for (int k = 0; k < j; k++)
        t -= a[N * i + k] * a[N * j + k];
      a[N * i + j] = t * il[j];
    }
  }
#pragma GCC unroll 8
  for (int i = 0; i < N; i++) {
    double t = b[i];
#pragma GCC unroll 8
    for (int k = 0; k < i; k++)
      t -= a[N * i + k] * b[k];
    b[i] = t * il[i];
  }
#pragma GCC unroll 8
  for (int i = N - 1; i >= 0; i--) {
    double t = b[i];
#pragma GCC unroll 8
    for (int k = i + 1; k < N; k++)
      t -= a[N * k + i] * b[k];
    b[i] = t * il[i];
  }
}

/* Solves the symmetric positive definite 6x6 system a x = b in place (Cholesky). */
static void chol6(double *a, double *b) {
  for (int j = 0; j < 6; j++) {
    double s = a[6 * j + j];
    for (int k = 0; k < j; k++)
      s -= a[6 * j + k] * a[6 * j + k];
    double l = sqrt(s), il = 1.0 / l;
    a[6 * j + j] = l;
    for (int i = j + 1; i < 6; i++) {
      double t = a[6 * i + j];
      for (int k = 0; k < j; k++)
        t -= a[6 * i + k] * a[6 * j + k];
      a[6 * i + j] = t * il;
    }
  }
  for (int i = 0; i < 6; i++) {
    double t = b[i];
    for (int k = 0; k < i; k++)
      t -= a[6 * i + k] * b[k];
    b[i] = t / a[6 * i + i];
  }
  for (int i = 5; i >= 0; i--) {
    double t = b[i];
    for (int k = i + 1; k < 6; k++)
      t -= a[6 * k + i] * b[k];
    b[i] = t / a[6 * i + i];
  }
}

static inline void mul_t(const double r[9], const double v[3], double o[3]) { /* R^T v */
  o[0] = r[0] * v[0] + r[3] * v[1] + r[6] * v[2];
  o[1] = r[1] * v[0] + r[4] * v[1] + r[7] * v[2];
  o[2] = r[2] * v[0] + r[5] * v[1] + r[8] * v[2];
}

static inline void mul(const double r[9], const double v[3], double o[3]) { /* R v */
  o[0] = r[0] * v[0] + r[1] * v[1] + r[2] * v[2];
  o[1] = r[3] * v[0] + r[4] * v[1] + r[5] * v[2];
  o[2] = r[6] * v[0] + r[7] * v[1] + r[8] * v[2];
}

/* The air at B (density, velocity) for body r with the attitude matrix rot. */
static inline void air_at_b(const sim_model *m, const sim_data *d, const sim_rigid *r,
                            const double rot[9], double *rho, double u[3]) {
  double rb[3];
  const int k = r->node;
  const double *po = d->pos + 3 * k;
  mul(rot, r->r_b, rb);
  double zb = po[2] + rb[2];
  *rho = d->rho[k];
  u[0] = d->air_vel[3 * k];
  u[1] = d->air_vel[3 * k + 1];
  u[2] = d->air_vel[3 * k + 2];
  if (m->wind.speed_m_s != 0.0) { /* the mean wind at B's height, not O's */
    double du = sim_model_wind_u(m, zb) - sim_model_wind_u(m, po[2]);
    u[0] += du * m->wind_dir[0];
    u[1] += du * m->wind_dir[1];
  }
}

/* Attitude matrix, the air at B (density, velocity) for body r at state y. */
static void body_air(const sim_model *m, const sim_data *d, const sim_rigid *r, const double *q,
                     double rot[9], double *rho, double u[3]) {
  sim_quat_to_matrix(q, rot); /* of q / |q| */
  air_at_b(m, d, r, rot, rho, u);
}

/* cache[0, 36) = the inverse of the SPD matrix a6 (36), column by column, and the same
 * transposed at cache + SIM_RIGID_MINV_T (sim/rigid.h). */
static void invert6(const double *a6, double *cache) {
  for (int c = 0; c < 6; c++) {
    double a[36], e[6] = {0, 0, 0, 0, 0, 0};
    memcpy(a, a6, sizeof a);
    e[c] = 1.0;
    chol6(a, e);
    for (int j = 0; j < 6; j++)
      cache[6 * j + c] = cache[SIM_RIGID_MINV_T + 6 * c + j] = e[j];
  }
}

/* Adds the line masses lumped at body r's attachment nodes (point masses at r_k) to m6. */
static void add_attach_masses(const sim_rigid *r, const double *node_mass, double *m6) {
  static const double zero[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  for (int k = 0; k < r->n_attach; k++) {
    double mk = node_mass[r->attach_node0 + k], mm[3] = {mk, mk, mk};
    add_inertia_at(m6, mm, zero, r->attach_r[k]);
  }
}

void sim_rigid_mass_matrix(const sim_model *m, const sim_data *d, int body, double mass6[36]) {
  const sim_rigid *r = &m->rigids[body];
  const double ml = d->node_mass[r->node];
  memcpy(mass6, r->m6, sizeof r->m6);
  mass6[0] += ml;
  mass6[7] += ml;
  mass6[14] += ml;
  add_attach_masses(r, d->node_mass, mass6);
}

/* Refreshes the cache of a body with attachment points when a lumped mass changed (layout in
 * sim/rigid.h): the inverse mass matrix, the first moment and the inertia about O. */
static void attach_cache(const sim_data *d, const sim_rigid *r, double *cache) {
  const double ml = d->node_mass[r->node];
  int stale = !(cache[36] == ml);
  for (int k = 0; k < r->n_attach; k++)
    stale |= !(cache[37 + k] == d->node_mass[r->attach_node0 + k]);
  if (!stale) return;
  double a6[36], *s = cache + 37 + SIM_RIGID_MAX_ATTACH, *io = s + 3;
  memcpy(a6, r->m6, sizeof a6);
  a6[0] += ml;
  a6[7] += ml;
  a6[14] += ml;
  add_attach_masses(r, d->node_mass, a6);
  invert6(a6, cache);
  cache[36] = ml;
  for (int j = 0; j < 3; j++)
    s[j] = r->mass * r->r_g[j];
  memcpy(io, r->i_o, sizeof r->i_o);
  for (int k = 0; k < r->n_attach; k++) {
    const double mk = d->node_mass[r->attach_node0 + k], *rk = r->attach_r[k];
    const double r2 = rk[0] * rk[0] + rk[1] * rk[1] + rk[2] * rk[2];
    cache[37 + k] = mk;
    for (int i = 0; i < 3; i++) {
      s[i] += mk * rk[i];
      for (int j = 0; j < 3; j++)
        io[3 * i + j] += mk * ((i == j ? r2 : 0.0) - rk[i] * rk[j]);
    }
  }
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      cache[SIM_RIGID_IO_T + 3 * j + i] = io[3 * i + j];
}

void sim_rigid_slaved_kinematics(const sim_model *m, sim_data *d, const double *y) {
  const int nf = m->n_free;
  for (int i = 0; i < m->n_rigid; i++) {
    const sim_rigid *r = &m->rigids[i];
    if (!r->n_attach) continue;
    const double *q = y + r->y0, *w = q + 4, *po = y + 3 * r->node, *vo = y + 3 * (nf + r->node);
    double rot[9];
    sim_quat_to_matrix(q, rot); /* of q / |q| */
    for (int k = 0; k < r->n_attach; k++) {
      const double *rk = r->attach_r[k];
      double wr[3], p[3], v[3];
      sim_vec3_cross(w, rk, wr);
      mul(rot, rk, p);
      mul(rot, wr, v);
      double *pk = d->pos + 3 * (r->attach_node0 + k), *vk = d->vel + 3 * (r->attach_node0 + k);
      for (int j = 0; j < 3; j++) {
        pk[j] = po[j] + p[j];
        vk[j] = vo[j] + v[j];
      }
    }
  }
}

/* The derivatives of body r from its accelerations b6 = (a, omega_dot) (body axes): the node's
 * acceleration (inertial), the quaternion's rate (with the |q| = 1 restoring term), the rates'. */
static inline void body_rates_out(const sim_model *m, const sim_rigid *r, const double *q,
                                  const double *w, const double rot[9], const double b6[6],
                                  double *dydt) {
  mul(rot, b6, dydt + 3 * m->n_free + 3 * r->node);
  double *dq = dydt + r->y0, *dw = dq + 4;
  double qq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  double g = QUAT_GAIN * (1.0 - qq);
  dq[0] = -0.5 * (q[1] * w[0] + q[2] * w[1] + q[3] * w[2]) + g * q[0];
  dq[1] = 0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1]) + g * q[1];
  dq[2] = 0.5 * (q[0] * w[1] + q[3] * w[0] - q[1] * w[2]) + g * q[2];
  dq[3] = 0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0]) + g * q[3];
  dw[0] = b6[3];
  dw[1] = b6[4];
  dw[2] = b6[5];
}

/* The inverse of body i's coupled 7x7 mass matrix (sim/ballonet.h): the body's 6x6 with its
 * line masses and the coupling m_s (e_x, r0 x e_x), cached in d->bal_minv until a lumped line
 * mass on the body changes (layout: 49 entries, then the masses it was computed for). */
static const double *ballonet_minv(const sim_data *d, const sim_rigid *r, int i) {
  double *c = d->bal_minv + SIM_BALLONET_CACHE * i;
  const double ml = d->node_mass[r->node];
  int stale = !(c[49] == ml);
  for (int k = 0; k < r->n_attach; k++)
    stale |= !(c[50 + k] == d->node_mass[r->attach_node0 + k]);
  if (!stale) return c;
  double a7[49];
  memcpy(a7, r->bal_a7, sizeof a7);
  a7[0] += ml;
  a7[8] += ml;
  a7[16] += ml;
  if (r->n_attach) {
    double extra[36] = {0};
    add_attach_masses(r, d->node_mass, extra);
    for (int a = 0; a < 6; a++)
      for (int b = 0; b < 6; b++)
        a7[7 * a + b] += extra[6 * a + b];
  }
  for (int col = 0; col < 7; col++) {
    double a[49], e[7] = {0, 0, 0, 0, 0, 0, 0};
    memcpy(a, a7, sizeof a);
    e[col] = 1.0;
    chol7(a, e);
    for (int j = 0; j < 7; j++)
      c[7 * j + col] = e[j];
  }
  c[49] = ml;
  for (int k = 0; k < r->n_attach; k++)
    c[50 + k] = d->node_mass[r->attach_node0 + k];
  return c;
}

/* Body i with its ballonet (sim/ballonet.h): the coupled equations, whose mass matrix is
 * constant (the air's kinetic energy T_s = 1/2 m_s |u + omega x r0 + s_dot e_x|^2), solved for
 * the body's (a, omega_dot) into b6 and the ballonet's (s_dot, s_ddot) into ds; fb, mb the
 * external loads (body axes, about O, the air's weight at its displaced centroid included).
 * With p_u = m_s s_dot e_x, p_w = m_s s_dot (r0 x e_x) the air's momenta beyond the rigid
 * body's, the Boltzmann-Hamel equations add to the rigid body's (a form, sim/rigid.h):
 *   force  - m_s s_dot w x e_x,   moment  - w x p_w - u x p_u,
 *   air    m_s e_x.(a + w_dot x r0) + m_s s_ddot = Q_s + m_s e_x.(w x u),
 * u = R^T v_O, Q_s = e_x.(m_s g_b) + spring - c s_dot. */
static void ballonet_accel(const sim_model *m, sim_data *d, const sim_rigid *r, int i,
                           const double *y, const double w[3], const double rot[9],
                           const double fb[3], const double mb[3], double b6[6], double ds[2]) {
  const double s = y[r->bal_y], sd = y[r->bal_y + 1], ms = r->bal_m, *r0 = r->bal_r0;
  const double *minv = ballonet_minv(d, r, i);
  /* the rigid body's velocity terms (the air rigid at r0, as the other bodies') */
  const double *s1 = NULL, *io = r->i_o;
  double s1b[3];
  if (r->n_attach) {
    double *cache = d->rigid_minv + SIM_RIGID_CACHE * i;
    attach_cache(d, r, cache);
    s1 = cache + 37 + SIM_RIGID_MAX_ATTACH;
    io = s1 + 3;
  } else {
    for (int j = 0; j < 3; j++)
      s1b[j] = r->mass * r->r_g[j];
    s1 = s1b;
  }
  double wr[3], fv[3], iw[3], mv[3], u[3], pw[3], wp[3], up[3], wu[3];
  sim_vec3_cross(w, s1, wr);
  sim_vec3_cross(w, wr, fv); /* w x (w x s1) */
  mul(io, w, iw);
  sim_vec3_cross(w, iw, mv); /* w x (I_O w) */
  mul_t(rot, d->vel + 3 * r->node, u);
  const double msd = ms * sd;
  const double wex[3] = {0.0, w[2], -w[1]}; /* w x e_x */
  pw[0] = 0.0;                              /* m_s s_dot (r0 x e_x) */
  pw[1] = msd * r0[2];
  pw[2] = -msd * r0[1];
  sim_vec3_cross(w, pw, wp);
  up[0] = 0.0; /* u x (m_s s_dot e_x) */
  up[1] = msd * u[2];
  up[2] = -msd * u[1];
  sim_vec3_cross(w, u, wu);
  double x[7];
  for (int j = 0; j < 3; j++) {
    x[j] = fb[j] - fv[j] - msd * wex[j];
    x[3 + j] = mb[j] - mv[j] - wp[j] - up[j];
  }
  x[6] = -ms * m->gravity * rot[6] + sim_ballonet_spring(r, s, NULL) - r->bal_c * sd + ms * wu[0];
  for (int j = 0; j < 6; j++) {
    const double *mr = minv + 7 * j;
    b6[j] = mr[0] * x[0] + mr[1] * x[1] + mr[2] * x[2] + mr[3] * x[3] + mr[4] * x[4] +
            mr[5] * x[5] + mr[6] * x[6];
  }
  const double *mr = minv + 42;
  ds[0] = sd;
  ds[1] = mr[0] * x[0] + mr[1] * x[1] + mr[2] * x[2] + mr[3] * x[3] + mr[4] * x[4] + mr[5] * x[5] +
          mr[6] * x[6];
}

/* The gross lift of body i at density rho (N). */
static inline double body_lift(const sim_model *m, const sim_data *d, const sim_rigid *r, int i,
                               double rho) {
  return r->gas_on          ? sim_gas_lift(m, r, d->gas_mass[i], rho,
                                           d->pos[3 * r->node + 2] + m->atmosphere.site_altitude_m, d->t,
                                           NULL, NULL, NULL)
         : r->rho_ref > 0.0 ? r->lift * rho / r->rho_ref
                            : r->lift;
}

/* The drag factor 1/2 rho C_d A |u - v_O| of body r's unmodelled harness at O (kg/s) and
 * u - v_O (m/s, inertial) into ro. */
static inline double harness_drag(const sim_data *d, const sim_rigid *r, double ro[3]) {
  const int k = r->node;
  const double *ua = d->air_vel + 3 * k, *vo = d->vel + 3 * k;
  ro[0] = ua[0] - vo[0];
  ro[1] = ua[1] - vo[1];
  ro[2] = ua[2] - vo[2];
  return 0.5 * d->rho[k] * r->harness_cda * sqrt(ro[0] * ro[0] + ro[1] * ro[1] + ro[2] * ro[2]);
}

/* Body i's cache (sim/rigid.h) with its inverse mass matrix (and, with attachment points, its
 * first moment and inertia) refreshed for the current lumped line masses. */
static inline double *fresh_cache(const sim_data *d, const sim_rigid *r, int i) {
  double *minv = d->rigid_minv + SIM_RIGID_CACHE * i;
  if (r->n_attach) {
    attach_cache(d, r, minv);
    return minv;
  }
  const double ml = d->node_mass[r->node];
  if (!(minv[36] == ml)) {
    double a6[36];
    memcpy(a6, r->m6, sizeof a6);
    a6[0] += ml;
    a6[7] += ml;
    a6[14] += ml;
    invert6(a6, minv);
    minv[36] = ml;
  }
  return minv;
}

/* sim_rigid_derivative of body i, the scalar code. */
__attribute__((noinline)) static void derivative_one(const sim_model *m, sim_data *d,
                                                     const sim_rigid *r, int i, const double *y,
                                                     double *dydt) {
  const int k = r->node;
  const double *q = y + r->y0, *w = q + 4, *vo = d->vel + 3 * k;
  double rot[9], rho, u[3];
  body_air(m, d, r, q, rot, &rho, u);
  double *fi = d->force + 3 * k; /* lines and lumped line weight at O (inertial) */
  double lift = body_lift(m, d, r, i, rho);
  double wt = r->mass * m->gravity;
  /* weight and lift in body axes: R^T e_Z is the third row of R */
  double wb[3] = {-wt * rot[6], -wt * rot[7], -wt * rot[8]};
  double lb[3] = {lift * rot[6], lift * rot[7], lift * rot[8]}, t[3];
  double fb[3], mb[3];
  mul_t(rot, fi, fb);
  sim_vec3_cross(r->r_g, wb, mb);
  sim_vec3_cross(r->r_b, lb, t);
  for (int j = 0; j < 3; j++) {
    fb[j] += wb[j] + lb[j];
    mb[j] += t[j];
  }
  /* the line forces gathered at the attachment nodes: a force at O and its moment */
  for (int a = 0; a < r->n_attach; a++) {
    double fk[3], mk[3];
    mul_t(rot, d->force + 3 * (r->attach_node0 + a), fk);
    sim_vec3_cross(r->attach_r[a], fk, mk);
    for (int j = 0; j < 3; j++) {
      fb[j] += fk[j];
      mb[j] += mk[j];
    }
  }
  if (r->aero_on && r->harness_cda > 0.0) { /* unmodelled harness: drag at O, air at O */
    double ro[3], hb[3], c = harness_drag(d, r, ro);
    mul_t(rot, ro, hb);
    for (int j = 0; j < 3; j++)
      fb[j] += c * hb[j];
  }
  if (r->aero_on) {
    double rel[3] = {vo[0] - u[0], vo[1] - u[1], vo[2] - u[2]}, vb[3], fa[3], ma[3];
    mul_t(rot, rel, vb);
    sim_rigid_air_loads(r, rho, vb, w, fa, ma);
    for (int j = 0; j < 3; j++) {
      fb[j] += fa[j];
      mb[j] += ma[j];
    }
  }
  if (r->bal_on) { /* the ballonet's weight at its displaced centroid (sim/ballonet.h) */
    const double s = y[r->bal_y], gm = r->bal_m * m->gravity;
    mb[1] += s * gm * rot[8]; /* (s e_x) x (m_s g_b), g_b = -g R^T e_Z */
    mb[2] -= s * gm * rot[7];
  }
  /* the total force at O, inertial, for the statics' residual */
  mul(rot, fb, fi);
  mul(rot, mb, d->rigid_moment + 3 * i);
  if (r->bal_on) {
    double b6[6];
    ballonet_accel(m, d, r, i, y, w, rot, fb, mb, b6, dydt + r->bal_y);
    body_rates_out(m, r, q, w, rot, b6, dydt);
    return;
  }
  /* velocity terms of the real mass (and of the masses at the attachment points):
     m w x (w x r_G), w x (I_O w); the inverse mass matrix, cached until a lumped line mass
     on the body changes (winches) */
  double wr[3], wwr[3], iw[3], wiw[3], b6[6], rhs[6];
  const double *minv = fresh_cache(d, r, i);
  if (r->n_attach) {
    const double *s1 = minv + 37 + SIM_RIGID_MAX_ATTACH, *io = s1 + 3;
    sim_vec3_cross(w, s1, wr);
    sim_vec3_cross(w, wr, wwr);
    mul(io, w, iw);
    sim_vec3_cross(w, iw, wiw);
    for (int j = 0; j < 3; j++) {
      rhs[j] = fb[j] - wwr[j];
      rhs[3 + j] = mb[j] - wiw[j];
    }
  } else {
    sim_vec3_cross(w, r->r_g, wr);
    sim_vec3_cross(w, wr, wwr);
    mul(r->i_o, w, iw);
    sim_vec3_cross(w, iw, wiw);
    for (int j = 0; j < 3; j++) {
      rhs[j] = fb[j] - r->mass * wwr[j];
      rhs[3 + j] = mb[j] - wiw[j];
    }
  }
  for (int j = 0; j < 6; j++) {
    const double *mr = minv + 6 * j;
    b6[j] = mr[0] * rhs[0] + mr[1] * rhs[1] + mr[2] * rhs[2] + mr[3] * rhs[3] + mr[4] * rhs[4] +
            mr[5] * rhs[5];
  }
  body_rates_out(m, r, q, w, rot, b6, dydt);
}

#if SIM_RIGID_AVX2
static void derivative_avx2(const sim_model *m, sim_data *d, const double *y, double *dydt);
#endif

/* sim_rigid_derivative with the scalar code. */
__attribute__((noinline)) static void derivative_scalar(const sim_model *m, sim_data *d,
                                                        const double *y, double *dydt) {
  for (int i = 0; i < m->n_rigid; i++)
    derivative_one(m, d, &m->rigids[i], i, y, dydt);
}

void sim_rigid_derivative(const sim_model *m, sim_data *d, const double *y, double *dydt) {
#if SIM_RIGID_AVX2
  if (m->simd) { /* the same operations, several at a time (bit-identical) */
    derivative_avx2(m, d, y, dydt);
    return;
  }
#endif
  derivative_scalar(m, d, y, dydt);
}

#if SIM_RIGID_AVX2
/* The AVX2 body kernel: sim_rigid_derivative's operations (bodies without a ballonet) on
 * 3-vectors held in the lanes 0..2 of a register (lane 3 unused) and on four fins at a time,
 * each lane doing the scalar code's operations in its order (no FMA contraction, no
 * reassociation): the results are bit-identical to the scalar path (tests/test_rigid.c). */
#define AVX2 __attribute__((target("avx2")))

AVX2 static inline __m256d ld3(const double *p) { /* p[0..2] (lane 3 = p[2]), never reading p[3] */
  return _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(p)), _mm_loaddup_pd(p + 2), 1);
}

AVX2 static inline void st3(double *p, __m256d v) { /* p[0..2] = lanes 0..2 */
  _mm_storeu_pd(p, _mm256_castpd256_pd128(v));
  _mm_store_sd(p + 2, _mm256_extractf128_pd(v, 1));
}

/* sum_k M_k v[k] with M_k = m[3k..3k+3]: R^T v from R's rows (m = rot), R v from its columns
 * (m = R^T): lane i is ((M_0i v0 + M_1i v1) + M_2i v2), as mul_t and mul. */
AVX2 static inline __m256d mat3(const double *m, __m256d v0, __m256d v1, __m256d v2) {
  __m256d o = _mm256_mul_pd(_mm256_loadu_pd(m), v0);
  o = _mm256_add_pd(o, _mm256_mul_pd(_mm256_loadu_pd(m + 3), v1));
  return _mm256_add_pd(o, _mm256_mul_pd(_mm256_loadu_pd(m + 6), v2));
}

AVX2 static inline __m256d mat3p(const double *m, const double *v) { /* mat3 of v[0..2] */
  return mat3(m, _mm256_broadcast_sd(v), _mm256_broadcast_sd(v + 1), _mm256_broadcast_sd(v + 2));
}

AVX2 static inline __m256d mat3v(const double *m, __m256d v) { /* mat3 of v's lanes 0..2 */
  return mat3(m, _mm256_permute4x64_pd(v, 0x00), _mm256_permute4x64_pd(v, 0x55),
              _mm256_permute4x64_pd(v, 0xaa));
}

/* a x b as sim_vec3_cross: (a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0). */
AVX2 static inline __m256d cross3(__m256d a, __m256d b) {
  const __m256d a1 = _mm256_permute4x64_pd(a, _MM_SHUFFLE(3, 0, 2, 1)),
                a2 = _mm256_permute4x64_pd(a, _MM_SHUFFLE(3, 1, 0, 2)),
                b1 = _mm256_permute4x64_pd(b, _MM_SHUFFLE(3, 0, 2, 1)),
                b2 = _mm256_permute4x64_pd(b, _MM_SHUFFLE(3, 1, 0, 2));
  return _mm256_sub_pd(_mm256_mul_pd(a1, b2), _mm256_mul_pd(a2, b1));
}

/* fin_loads of fins i0..i0+3 (those below n_fins) from the structure of arrays r->fin_soa:
 * each lane does sim_aero_fin_force's operations with its branches as selects; the sums go
 * into acc = (f0, f1, f2, mo0) and acc2 = (mo1, mo2) in fin order. */
AVX2 static inline void fin_group_avx2(const sim_rigid *r, int i0, double rho, const double v[3],
                                       const double w[3], __m256d *acc, __m128d *acc2) {
  const __m256d sgn = _mm256_set1_pd(-0.0), one = _mm256_set1_pd(1.0);
  const __m256d w1 = _mm256_broadcast_sd(w + 1), w2 = _mm256_broadcast_sd(w + 2);
#define FIN(row) _mm256_loadu_pd(&r->fin_soa[row][i0])
  const __m256d vx =
      _mm256_sub_pd(_mm256_add_pd(_mm256_broadcast_sd(v), _mm256_mul_pd(w1, FIN(SIM_RIGID_FIN_RZ))),
                    _mm256_mul_pd(w2, FIN(SIM_RIGID_FIN_RY)));
  __m256d vn = _mm256_add_pd(_mm256_mul_pd(_mm256_broadcast_sd(v + 1), FIN(SIM_RIGID_FIN_NY)),
                             _mm256_mul_pd(_mm256_broadcast_sd(v + 2), FIN(SIM_RIGID_FIN_NZ)));
  vn = _mm256_add_pd(vn, _mm256_mul_pd(_mm256_broadcast_sd(w), FIN(SIM_RIGID_FIN_AN)));
  vn = _mm256_add_pd(vn, _mm256_mul_pd(w1, FIN(SIM_RIGID_FIN_AN + 1)));
  vn = _mm256_add_pd(vn, _mm256_mul_pd(w2, FIN(SIM_RIGID_FIN_AN + 2)));
  /* sim_aero_fin_force (2 t = t + t exactly) */
  const __m256d cna = FIN(SIM_RIGID_FIN_CNA), s2 = _mm256_broadcast_sd(&r->fin_stall_s2);
  const __m256d vv2 = _mm256_add_pd(_mm256_mul_pd(vx, vx), _mm256_mul_pd(vn, vn)),
                n2 = _mm256_mul_pd(vn, vn), ax = _mm256_andnot_pd(sgn, vx);
  const __m256d fx0 =
      _mm256_mul_pd(_mm256_mul_pd(_mm256_xor_pd(FIN(SIM_RIGID_FIN_CD0), sgn), vx), ax);
  const __m256d fn0 = _mm256_mul_pd(_mm256_mul_pd(_mm256_xor_pd(FIN(SIM_RIGID_FIN_CDC), sgn), vn),
                                    _mm256_andnot_pd(sgn, vn));
  const __m256d lift = _mm256_cmp_pd(n2, _mm256_setzero_pd(), _CMP_GT_OQ);
  const __m256d st = _mm256_cmp_pd(n2, _mm256_mul_pd(s2, vv2), _CMP_GT_OQ);
  const __m256d t = _mm256_mul_pd(_mm256_sub_pd(_mm256_div_pd(n2, vv2), s2),
                                  _mm256_broadcast_sd(&r->fin_stall_ids2));
  const __m256d full = _mm256_and_pd(st, _mm256_cmp_pd(t, one, _CMP_GE_OQ));
  const __m256d fade =
      _mm256_sub_pd(one, _mm256_mul_pd(_mm256_mul_pd(t, t),
                                       _mm256_sub_pd(_mm256_set1_pd(3.0), _mm256_add_pd(t, t))));
  const __m256d g = _mm256_blendv_pd(cna, _mm256_mul_pd(cna, fade), st);
  const __m256d gn2 = _mm256_mul_pd(g, n2);
  const __m256d di =
      _mm256_div_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(FIN(SIM_RIGID_FIN_KDI), g), g), n2),
                    _mm256_sqrt_pd(vv2));
  const __m256d cs = _mm256_or_pd(_mm256_andnot_pd(sgn, gn2), _mm256_and_pd(sgn, vx));
  const __m256d fxl = _mm256_add_pd(fx0, _mm256_sub_pd(cs, _mm256_mul_pd(di, vx)));
  const __m256d fnl = _mm256_sub_pd(
      fn0, _mm256_add_pd(_mm256_mul_pd(_mm256_mul_pd(g, vn), ax), _mm256_mul_pd(di, vn)));
  const __m256d on = _mm256_andnot_pd(full, lift),
                hs = _mm256_mul_pd(_mm256_set1_pd(0.5 * rho), FIN(SIM_RIGID_FIN_AREA));
  const __m256d fx = _mm256_mul_pd(_mm256_blendv_pd(fx0, fxl, on), hs),
                fn = _mm256_mul_pd(_mm256_blendv_pd(fn0, fnl, on), hs);
  /* the terms of f and mo (lane = fin), transposed to one (f, mo) column per fin, then summed
     in fin order */
  const __m256d t1 = _mm256_mul_pd(fn, FIN(SIM_RIGID_FIN_NY)),
                t2 = _mm256_mul_pd(fn, FIN(SIM_RIGID_FIN_NZ));
  __m256d tm[3];
  for (int j = 0; j < 3; j++)
    tm[j] = _mm256_add_pd(_mm256_mul_pd(fx, FIN(SIM_RIGID_FIN_AX + j)),
                          _mm256_mul_pd(fn, FIN(SIM_RIGID_FIN_AN + j)));
#undef FIN
  const __m256d u0 = _mm256_unpacklo_pd(fx, t1), u1 = _mm256_unpackhi_pd(fx, t1),
                u2 = _mm256_unpacklo_pd(t2, tm[0]), u3 = _mm256_unpackhi_pd(t2, tm[0]);
  const __m256d p0 = _mm256_unpacklo_pd(tm[1], tm[2]), p1 = _mm256_unpackhi_pd(tm[1], tm[2]);
  const int nl = r->n_fins - i0;
  __m256d a = _mm256_add_pd(*acc, _mm256_permute2f128_pd(u0, u2, 0x20));
  __m128d a2 = _mm_add_pd(*acc2, _mm256_castpd256_pd128(p0));
  if (nl > 1) {
    a = _mm256_add_pd(a, _mm256_permute2f128_pd(u1, u3, 0x20));
    a2 = _mm_add_pd(a2, _mm256_castpd256_pd128(p1));
  }
  if (nl > 2) {
    a = _mm256_add_pd(a, _mm256_permute2f128_pd(u0, u2, 0x31));
    a2 = _mm_add_pd(a2, _mm256_extractf128_pd(p0, 1));
  }
  if (nl > 3) {
    a = _mm256_add_pd(a, _mm256_permute2f128_pd(u1, u3, 0x31));
    a2 = _mm_add_pd(a2, _mm256_extractf128_pd(p1, 1));
  }
  *acc = a;
  *acc2 = a2;
}

/* fin_group_avx2 of fins 4..7, out of line (few bodies have more than four fins). */
AVX2 __attribute__((noinline)) static void fin_group2_avx2(const sim_rigid *r, double rho,
                                                           const double v[3], const double w[3],
                                                           __m256d *acc, __m128d *acc2) {
  fin_group_avx2(r, 4, rho, v, w, acc, acc2);
}

/* fin_loads on 3-vectors in registers: the fins' loads added to fo, moo (lane 3 unused). */
AVX2 static inline void fin_loads_avx2(const sim_rigid *r, double rho, const double v[3],
                                       const double w[3], __m256d *fo, __m256d *moo) {
  if (r->n_fins <= 0) return;
  __m256d acc = _mm256_blend_pd(*fo, _mm256_permute4x64_pd(*moo, _MM_SHUFFLE(0, 2, 1, 0)), 0x8);
  __m128d acc2 = _mm256_castpd256_pd128(_mm256_permute4x64_pd(*moo, _MM_SHUFFLE(3, 3, 2, 1)));
  fin_group_avx2(r, 0, rho, v, w, &acc, &acc2);
  if (r->n_fins > 4) fin_group2_avx2(r, rho, v, w, &acc, &acc2);
  *fo = acc;
  *moo = _mm256_permute4x64_pd(_mm256_insertf128_pd(_mm256_permute4x64_pd(acc, 0xff), acc2, 1),
                               _MM_SHUFFLE(3, 3, 2, 0));
}

/* hull_loads of a Jones-DeLaurier hull (no table) on 3-vectors in registers: v the velocity of O
 * relative to the air, wv the rates (body axes); the force and the moment about O into fo, moo
 * (lane 3 unused). */
AVX2 static inline void hull_avx2(const sim_rigid *r, double rho, __m256d v, __m256d wv,
                                  __m256d *fo, __m256d *moo) {
  const __m256d zero = _mm256_setzero_pd(), sgn1 = _mm256_setr_pd(0.0, -0.0, 0.0, 0.0);
  const __m256d vb = _mm256_add_pd(cross3(wv, _mm256_loadu_pd(r->r_b)), v);
  const double x0 = _mm256_cvtsd_f64(vb), x1 = _mm256_cvtsd_f64(_mm256_permute4x64_pd(vb, 1)),
               x2 = _mm_cvtsd_f64(_mm256_extractf128_pd(vb, 1));
  const double c2 = x1 * x1 + x2 * x2, v2 = x0 * x0 + c2;
  *fo = *moo = zero;
  if (!(v2 > TINY_V2)) return;
  const double vv = sqrt(v2), cc = sqrt(c2), hq = 0.5 * rho;
  __m256d en = _mm256_setr_pd(0.0, 0.0, 1.0, 0.0);
  if (cc > 1e-9 * vv)
    en = _mm256_mul_pd(_mm256_xor_pd(vb, _mm256_set1_pd(-0.0)), _mm256_set1_pd(1.0 / cc));
  /* q sin 2a = rho v_x |v_yz|, q sin^2 a = 1/2 rho |v_yz|^2, q cos a |cos a| likewise */
  const double iv = 1.0 / vv, ca = x0 * iv, ch = sqrt(pos0(0.5 * (1.0 + ca)));
  const double sh = sqrt(pos0(0.5 * (1.0 - ca))), s2 = 2.0 * hq * x0 * cc, xq = hq * c2;
  const double fn = r->hull_kn[0] * s2 * ch + r->hull_kn[1] * xq;
  const double fa = r->hull_ka0 * hq * x0 * fabs(x0) - r->hull_kn[0] * s2 * sh;
  const double mn = -(r->hull_km[0] * s2 * ch + r->hull_km[1] * xq);
  /* rotary terms: the crossflow varies along the rotating hull (omega_t = (0, r, -q)) */
  const double cp = 2.0 * hq * x0 * ch, cf = hq * cc;
  const double kf = cp * r->hull_rf[0] + cf * r->hull_rf[1],
               km = cp * r->hull_rm[0] + cf * r->hull_rm[1];
  const __m256d rn = _mm256_loadu_pd(r->r_nose);
  const __m256d wsw = _mm256_xor_pd(_mm256_permute4x64_pd(wv, _MM_SHUFFLE(3, 1, 2, 0)), sgn1);
  const __m256d fr = _mm256_blend_pd(zero, _mm256_mul_pd(_mm256_set1_pd(kf), wsw), 0x6);
  const __m256d kmw = _mm256_blend_pd(zero, _mm256_mul_pd(_mm256_set1_pd(km), wv), 0x6);
  __m256d f = _mm256_add_pd(zero, fr);
  __m256d mo = _mm256_add_pd(zero, _mm256_add_pd(cross3(rn, fr), kmw));
  /* F_h = (-fa, fn e_n), M_nose = mn (e_x x e_n) */
  const __m256d fh =
      _mm256_blend_pd(_mm256_mul_pd(_mm256_set1_pd(fn), en), _mm256_set1_pd(-fa), 0x1);
  const __m256d esw = _mm256_xor_pd(_mm256_permute4x64_pd(en, _MM_SHUFFLE(3, 1, 2, 0)), sgn1);
  const __m256d mnv = _mm256_blend_pd(zero, _mm256_mul_pd(_mm256_set1_pd(mn), esw), 0x6);
  *fo = _mm256_add_pd(f, fh);
  *moo = _mm256_add_pd(mo, _mm256_add_pd(cross3(rn, fh), mnv));
}

/* The velocity terms and the inverse mass matrix of body i without a ballonet (derivative_one):
 * (a, omega_dot) from the loads fb, mb (body axes, about O) into lo (b6[0..3]), hi (b6[4..5]). */
AVX2 __attribute__((always_inline)) static inline void
body_solve(const sim_data *d, const sim_rigid *r, int i, const double *w, __m256d wv, __m256d fb,
           __m256d mb, __m256d *lo_out, __m128d *hi_out) {
  /* velocity terms, the inverse mass matrix (sim_rigid_derivative) */
  const double *cache = fresh_cache(d, r, i);
  __m256d rf, rm;
  if (r->n_attach) {
    const double *s1 = cache + 37 + SIM_RIGID_MAX_ATTACH;
    const __m256d wwr = cross3(wv, cross3(wv, ld3(s1)));
    rf = _mm256_sub_pd(fb, wwr);
    rm = _mm256_sub_pd(mb, cross3(wv, mat3p(cache + SIM_RIGID_IO_T, w)));
  } else {
    const __m256d wwr = cross3(wv, cross3(wv, _mm256_loadu_pd(r->r_g)));
    rf = _mm256_sub_pd(fb, _mm256_mul_pd(_mm256_set1_pd(r->mass), wwr));
    rm = _mm256_sub_pd(mb, cross3(wv, mat3p(r->i_o_t, w)));
  }
  /* b6 = M^-1 rhs, column by column: b6[0..3] in lo, b6[4..5] in hi */
  const double *mt = cache + SIM_RIGID_MINV_T;
  __m256d lo = _mm256_setzero_pd();
  __m128d hi = _mm_setzero_pd();
  for (int c = 0; c < 6; c++) {
    const __m256d b = _mm256_permute4x64_pd(c < 3 ? rf : rm, 0x55 * (c % 3));
    const __m256d pl = _mm256_mul_pd(_mm256_loadu_pd(mt + 6 * c), b);
    const __m128d ph = _mm_mul_pd(_mm_loadu_pd(mt + 6 * c + 4), _mm256_castpd256_pd128(b));
    lo = c ? _mm256_add_pd(lo, pl) : pl;
    hi = c ? _mm_add_pd(hi, ph) : ph;
  }
  *lo_out = lo;
  *hi_out = hi;
}

/* derivative_one of body i, its operations in the same order (a ballonet's coupled equations by
 * the scalar ballonet_accel). */
AVX2 __attribute__((always_inline)) static inline void body_avx2(const sim_model *m, sim_data *d,
                                                                 const sim_rigid *r, int i,
                                                                 const double *y, double *dydt) {
  const int k = r->node;
  const double *q = y + r->y0, *w = q + 4, *vo = d->vel + 3 * k;
  double rot[12], rt[12], rho, u[3];
  /* sim_quat_to_matrix, with the transpose and |q|^2 kept */
  const double qw = q[0], qx = q[1], qy = q[2], qz = q[3];
  const double qq = qw * qw + qx * qx + qy * qy + qz * qz, s = 2.0 / qq;
  rt[0] = rot[0] = 1 - s * (qy * qy + qz * qz);
  rt[3] = rot[1] = s * (qx * qy - qw * qz);
  rt[6] = rot[2] = s * (qx * qz + qw * qy);
  rt[1] = rot[3] = s * (qx * qy + qw * qz);
  rt[4] = rot[4] = 1 - s * (qx * qx + qz * qz);
  rt[7] = rot[5] = s * (qy * qz - qw * qx);
  rt[2] = rot[6] = s * (qx * qz - qw * qy);
  rt[5] = rot[7] = s * (qy * qz + qw * qx);
  rt[8] = rot[8] = 1 - s * (qx * qx + qy * qy);
  rot[9] = rot[10] = rot[11] = rt[9] = rt[10] = rt[11] = 0.0;
  air_at_b(m, d, r, rot, &rho, u);
  double *fi = d->force + 3 * k; /* lines and lumped line weight at O (inertial) */
  const double lift = body_lift(m, d, r, i, rho), wt = r->mass * m->gravity;
  /* weight and lift in body axes (the third row of R), fb = R^T fi + wb + lb, their moments */
  const __m256d row2 = _mm256_loadu_pd(rot + 6);
  const __m256d wb = _mm256_mul_pd(_mm256_set1_pd(-wt), row2),
                lb = _mm256_mul_pd(_mm256_set1_pd(lift), row2);
  __m256d fb = _mm256_add_pd(mat3p(rot, fi), _mm256_add_pd(wb, lb));
  __m256d mb =
      _mm256_add_pd(cross3(_mm256_loadu_pd(r->r_g), wb), cross3(_mm256_loadu_pd(r->r_b), lb));
  for (int a = 0; a < r->n_attach; a++) { /* line forces at the attachment points */
    const __m256d fk = mat3p(rot, d->force + 3 * (r->attach_node0 + a));
    fb = _mm256_add_pd(fb, fk);
    mb = _mm256_add_pd(mb, cross3(_mm256_loadu_pd(r->attach_r[a]), fk));
  }
  if (r->aero_on && r->harness_cda > 0.0) { /* unmodelled harness: drag at O, air at O */
    double ro[3], c = harness_drag(d, r, ro);
    fb = _mm256_add_pd(fb, _mm256_mul_pd(_mm256_set1_pd(c), mat3p(rot, ro)));
  }
  const __m256d wv = ld3(w);
  if (r->aero_on) {
    double rel[3] = {vo[0] - u[0], vo[1] - u[1], vo[2] - u[2]}, vb[4];
    const __m256d vbv = mat3p(rot, rel);
    __m256d fav, mav;
    _mm256_storeu_pd(vb, vbv);
    if (r->hull_jd && !r->use_table) {
      hull_avx2(r, rho, vbv, wv, &fav, &mav);
      fin_loads_avx2(r, rho, vb, w, &fav, &mav);
    } else { /* a coefficient table or the simple model (no fins) */
      double fa[4] = {0.0, 0.0, 0.0, 0.0}, ma[4] = {0.0, 0.0, 0.0, 0.0};
      hull_loads(r, rho, vb, w, fa, ma);
      fav = _mm256_loadu_pd(fa);
      mav = _mm256_loadu_pd(ma);
    }
    fb = _mm256_add_pd(fb, fav);
    mb = _mm256_add_pd(mb, mav);
  }
  if (r->bal_on) { /* the ballonet's weight at its displaced centroid: mb[1] +=, mb[2] -= */
    const double sg = y[r->bal_y] * (r->bal_m * m->gravity);
    const __m256d t = _mm256_mul_pd(_mm256_set1_pd(sg), _mm256_setr_pd(0.0, rot[8], rot[7], 0.0));
    mb = _mm256_blend_pd(_mm256_blend_pd(mb, _mm256_add_pd(mb, t), 0x2), _mm256_sub_pd(mb, t), 0x4);
  }
  /* the total force at O, inertial, for the statics' residual */
  st3(fi, mat3v(rt, fb));
  st3(d->rigid_moment + 3 * i, mat3v(rt, mb));
  __m256d lo;
  __m128d hi;
  if (r->bal_on) { /* the coupled 7x7 equations (ballonet_accel, scalar) */
    double fbs[4], mbs[4], b6[6];
    _mm256_storeu_pd(fbs, fb);
    _mm256_storeu_pd(mbs, mb);
    ballonet_accel(m, d, r, i, y, w, rot, fbs, mbs, b6, dydt + r->bal_y);
    lo = _mm256_loadu_pd(b6);
    hi = _mm_loadu_pd(b6 + 4);
  } else {
    body_solve(d, r, i, w, wv, fb, mb, &lo, &hi);
  }
  /* body_rates_out: the node's acceleration R a, q_dot, omega_dot */
  st3(dydt + 3 * m->n_free + 3 * k, mat3v(rt, lo));
  const __m256d qv = _mm256_loadu_pd(q);
  const __m256d pa = _mm256_mul_pd(_mm256_permute4x64_pd(qv, _MM_SHUFFLE(0, 0, 0, 1)),
                                   _mm256_permute4x64_pd(wv, _MM_SHUFFLE(2, 1, 0, 0)));
  const __m256d pb = _mm256_mul_pd(_mm256_permute4x64_pd(qv, _MM_SHUFFLE(1, 3, 2, 2)),
                                   _mm256_permute4x64_pd(wv, _MM_SHUFFLE(1, 0, 2, 1)));
  const __m256d pc = _mm256_mul_pd(_mm256_permute4x64_pd(qv, _MM_SHUFFLE(2, 1, 3, 3)),
                                   _mm256_permute4x64_pd(wv, _MM_SHUFFLE(0, 2, 1, 2)));
  const __m256d sum = _mm256_add_pd(_mm256_add_pd(pa, pb),
                                    _mm256_xor_pd(pc, _mm256_setr_pd(0.0, -0.0, -0.0, -0.0)));
  const double g = QUAT_GAIN * (1.0 - qq);
  double *dq = dydt + r->y0;
  _mm256_storeu_pd(dq, _mm256_add_pd(_mm256_mul_pd(_mm256_setr_pd(-0.5, 0.5, 0.5, 0.5), sum),
                                     _mm256_mul_pd(_mm256_set1_pd(g), qv)));
  _mm_storeh_pd(dq + 4, _mm256_extractf128_pd(lo, 1));
  _mm_storeu_pd(dq + 5, hi);
}

/* sim_rigid_derivative with the AVX2 kernel. */
AVX2 static void derivative_avx2(const sim_model *m, sim_data *d, const double *y, double *dydt) {
  for (int i = 0; i < m->n_rigid; i++) {
    const sim_rigid *r = &m->rigids[i];
    body_avx2(m, d, r, i, y, dydt);
  }
}
#undef AVX2
#endif

void sim_rigid_outputs(const sim_model *m, sim_data *d) {
  for (int i = 0; i < m->n_rigid; i++) {
    const sim_rigid *r = &m->rigids[i];
    const double *q = d->y + r->y0, *w = q + 4, *vo = d->vel + 3 * r->node;
    double *o = d->rigid_out + SIM_RIGID_NOUT * i;
    double rot[9], rho, u[3], vb[3], t[3];
    body_air(m, d, r, q, rot, &rho, u);
    double rel[3] = {vo[0] - u[0], vo[1] - u[1], vo[2] - u[2]};
    mul_t(rot, rel, vb);
    sim_vec3_cross(w, r->r_b, t);
    for (int j = 0; j < 3; j++)
      vb[j] += t[j];
    sim_quat_to_euler(q, &o[0], &o[1], &o[2]);
    double vv = sqrt(vb[0] * vb[0] + vb[1] * vb[1] + vb[2] * vb[2]);
    o[3] = vv > 0.0 ? atan2(-vb[2], vb[0]) : 0.0;
    o[4] = vv > 0.0 ? asin(fmax(-1.0, fmin(1.0, -vb[1] / vv))) : 0.0;
    o[5] = vv;
  }
}

double sim_rigid_energy(const sim_model *m, const sim_data *d) {
  double e = 0.0;
  const int nf = m->n_free;
  for (int i = 0; i < m->n_rigid; i++) {
    const sim_rigid *r = &m->rigids[i];
    const int k = r->node;
    const double *q = d->y + r->y0, *w = q + 4, *vo = d->y + 3 * nf + 3 * k;
    double rot[9], x[6], g[3], b[3];
    sim_quat_to_matrix(q, rot); /* of q / |q| */
    mul_t(rot, vo, x);
    x[3] = w[0];
    x[4] = w[1];
    x[5] = w[2];
    double ke = 0.0, ml = d->node_mass[k];
    for (int a = 0; a < 6; a++)
      for (int c = 0; c < 6; c++)
        ke += 0.5 * x[a] * r->m6[6 * a + c] * x[c];
    ke += 0.5 * ml * (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (int a = 0; a < r->n_attach; a++) { /* line masses at the attachment points */
      double wk[3];
      sim_vec3_cross(x + 3, r->attach_r[a], wk);
      for (int j = 0; j < 3; j++)
        wk[j] += x[j];
      ke +=
          0.5 * d->node_mass[r->attach_node0 + a] * (wk[0] * wk[0] + wk[1] * wk[1] + wk[2] * wk[2]);
    }
    if (r->bal_on) { /* the air's own motion (sim/ballonet.h) */
      const double sb = d->y[r->bal_y], sd = d->y[r->bal_y + 1], ms = r->bal_m, *r0 = r->bal_r0;
      double es;
      sim_ballonet_spring(r, sb, &es);
      ke += ms * sd * (x[0] + x[4] * r0[2] - x[5] * r0[1]) + 0.5 * ms * sd * sd;
      ke += es + ms * m->gravity * sb * rot[6]; /* spring and end stop, weight */
    }
    /* sim_energy counted 1/2 v^2 / inv_mass for this node: take it back */
    ke -= 0.5 / d->inv_mass[k] * (vo[0] * vo[0] + vo[1] * vo[1] + vo[2] * vo[2]);
    mul(rot, r->r_g, g);
    mul(rot, r->r_b, b);
    const double *po = d->y + 3 * k;
    e += ke + r->mass * m->gravity * (po[2] + g[2]) - r->lift * (po[2] + b[2]);
  }
  return e;
}
