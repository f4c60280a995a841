/* tests/test_gust.c - turbulence, deterministic gusts and series (sim/gust.c).
 *
 * Named tolerances, from issue 3:
 *   TOL_STD    each component's standard deviation within 5% of the eq 14 target
 *   TOL_SLOPE  inertial-range slope of the one-sided PSD within 0.15 of -5/3 (001 Fig. 8)
 *   PSD_BAND   octave-averaged PSD within a factor [0.7, 1.4] of the target
 *   TOL_TABLE  tables against direct summation: rms error below 1.5% of the rms gust
 *   TOL_CACHE  the cached path (wind time step) against the table path, rms over RK4-like
 *              call sequences: below 1.5% of the rms gust
 *   TOL_NORM   issue 16: the recorded variance of each normalisation (seed-averaged) within
 *              3% of sigma^2 ("standard") and of sigma^2 / 2 ("seed000_as_printed")
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "sim/analysis.h"
#include "sim/consts.h"
#include "sim/gust.h"
#include "sim/integrate.h"
#include "sim/statics.h"
#include "sim/system.h"
#include "tests/models.h"
#include "tests/support.h"

#define TOL_STD   0.05
#define TOL_NORM  0.03
#define TOL_SLOPE 0.15
#define PSD_LO    0.7
#define PSD_HI    1.4
#define TOL_TABLE 0.015
#define TOL_CACHE 0.05 /* one node, one instant: cached path against the table path (/ sigma) */

static const sim_gust_grid grid = {-50.0, 0.5, 2200}; /* -50 .. 1050 m, like a LAR model */

static sim_gust *make(const sim_wind_def *w, unsigned long long seed) {
  sim_gust *g = NULL;
  sim_error err;
  int rc = sim_gust_create(w, seed, &grid, &g, &err);
  if (rc) print_error("sim_gust_create: %s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  assert_non_null(g);
  return g;
}

static sim_wind_def vk_wind(double ug) {
  sim_wind_def w = sim_default_wind_def();
  w.speed_m_s = ug; /* power law, gamma 0.19, h_g 500 m (seed 000) */
  w.turbulence.model = SIM_TURB_VON_KARMAN;
  return w;
}

/* Record of the three wind-frame components at a fixed point (table path). */
static void record(const sim_gust *g, double x, double z, double t0, double dt, int n, double *u,
                   double *v, double *wv) {
  for (int k = 0; k < n; k++) {
    double p[3] = {x, 0.0, z}, o[3];
    sim_gust_eval(g, t0 + k * dt, p, o);
    u[k] = o[0]; /* mean direction 0: u = X, v = Y */
    v[k] = o[1];
    wv[k] = o[2];
  }
}

static void mean_std(const double *x, int n, double *mean, double *std) {
  double s = 0.0, s2 = 0.0;
  for (int k = 0; k < n; k++)
    s += x[k];
  *mean = s / n;
  for (int k = 0; k < n; k++)
    s2 += (x[k] - *mean) * (x[k] - *mean);
  *std = sqrt(s2 / n);
}

/* Eq 14 targets: std of every component at 5 heights, 6 seeds, 100,000 s records. */
static void test_vk_std_matches_eq14(void **state) {
  (void)state;
  sim_wind_def w = vk_wind(10.0);
  const double heights[5] = {50.0, 100.0, 200.0, 300.0, 500.0};
  const int n = 20000;
  const double dt = 4.913; /* s; long record, aliasing keeps the variance */
  double *buf = malloc(sizeof(double) * 3 * n);
  double worst = 0.0;
  for (unsigned long long seed = 1; seed <= 6; seed++) {
    sim_gust *g = make(&w, seed);
    for (int h = 0; h < 5; h++) {
      record(g, 0.0, heights[h], 0.0, dt, n, buf, buf + n, buf + 2 * n);
      for (int j = 0; j < 3; j++) {
        double mean, std, target = sim_gust_target_sigma(g, j, heights[h]);
        mean_std(buf + j * n, n, &mean, &std);
        assert_rel(std, target, TOL_STD);
        assert_near(mean, 0.0, 0.03 * target); /* the mean is the profile's */
        double e = fabs(std / target - 1.0);
        if (e > worst) worst = e;
      }
    }
    sim_gust_free(g);
  }
  print_message("von Karman: worst |std/target - 1| = %.4f (5 heights x 3 components x 6 seeds)\n",
                worst);
  free(buf);
}

/* Issue 16: the two normalisations. The recorded variance at 500 m (sigma = 0.1 U there),
 * averaged over 8 seeds (one seed's 50 random lines scatter by ~5%), is sigma^2 for
 * "standard" and sigma^2 / 2 for "seed000_as_printed"; per seed the ratio is 1/2. */
static void test_vk_normalisation_variance(void **state) {
  (void)state;
  const int n = 20000, nseed = 8;
  const double dt = 4.913, z = 500.0;
  double *buf = malloc(sizeof(double) * 3 * n);
  for (int j = 0; j < 3; j++) {
    double sum[2] = {0.0, 0.0}, target = 0.0;
    for (unsigned long long seed = 11; seed < 11 + (unsigned)nseed; seed++) {
      double var[2];
      for (int norm = 0; norm < 2; norm++) {
        sim_wind_def w = vk_wind(10.0);
        w.turbulence.normalisation =
            norm ? SIM_TURB_NORM_SEED000_AS_PRINTED : SIM_TURB_NORM_STANDARD;
        w.turbulence.ramp_s = 0.0;
        sim_gust *g = make(&w, seed);
        target = sim_gust_target_sigma(g, j, z);
        record(g, 0.0, z, 0.0, dt, n, buf, buf + n, buf + 2 * n);
        double mean, std;
        mean_std(buf + j * n, n, &mean, &std);
        var[norm] = std * std;
        sum[norm] += var[norm];
        if (norm) /* the line variance says the same without a record */
          assert_rel(sim_gust_line_variance(g, j, z), var[1], 0.05);
        sim_gust_free(g);
      }
      assert_rel(var[1] / var[0], 0.5, 0.01);
    }
    double t2 = target * target, v0 = sum[0] / nseed, v1 = sum[1] / nseed;
    print_message("component %d: variance / sigma^2 = %.4f standard, %.4f seed000_as_printed "
                  "(8 seeds, 20,000 samples each)\n",
                  j, v0 / t2, v1 / t2);
    assert_rel(v0, t2, TOL_NORM);
    assert_rel(v1, 0.5 * t2, TOL_NORM);
  }
  free(buf);
}

/* The ramp-in: zero at t = 0, (1 - cos(pi t / T)) / 2 inside, full after; the same on the
 * table, exact and cached paths; ramp_s = 0 is full at once. */
static void test_turbulence_ramp(void **state) {
  (void)state;
  sim_wind_def w = vk_wind(10.0);
  w.turbulence.ramp_s = 4.0;
  sim_wind_def w0 = w;
  w0.turbulence.ramp_s = 0.0;
  sim_gust *g = make(&w, 5), *g0 = make(&w0, 5);
  const double p[3] = {30.0, -20.0, 400.0};
  const double ts[6] = {0.0, 0.5, 1.0, 2.0, 3.7, 4.0};
  for (int k = 0; k < 6; k++) {
    double a[3], b[3], ea[3], eb[3];
    /* same field (same lines) without the ramp, at the same time */
    sim_gust_eval(g, ts[k], p, a);
    sim_gust_eval(g0, ts[k], p, b);
    sim_gust_eval_exact(g, ts[k], p, ea);
    sim_gust_eval_exact(g0, ts[k], p, eb);
    double r = ts[k] >= 4.0 ? 1.0 : 0.5 * (1.0 - cos(SIM_PI * ts[k] / 4.0));
    assert_near(sim_turbulence_ramp(&w.turbulence, ts[k]), r, 1e-15);
    for (int j = 0; j < 3; j++) {
      assert_near(a[j], r * b[j], 1e-12 * (1.0 + fabs(b[j])));
      assert_near(ea[j], r * eb[j], 1e-12 * (1.0 + fabs(eb[j])));
    }
  }
  double a[3];
  sim_gust_eval(g, 0.0, p, a);
  assert_true(a[0] == 0.0 && a[1] == 0.0 && a[2] == 0.0);
  sim_gust_eval(g0, 0.0, p, a);
  assert_true(fabs(a[0]) + fabs(a[1]) + fabs(a[2]) > 0.0);
  assert_near(sim_wind_settle_s(&w), 4.0, 0.0);
  sim_wind_def calm = sim_default_wind_def();
  assert_near(sim_wind_settle_s(&calm), 0.0, 0.0); /* no turbulence: no transient */
  sim_gust_free(g);
  sim_gust_free(g0);
}

/* The lines' own variance against eq 14 for many seeds (no record: sum A^2/2). */
static void test_vk_line_variance_many_seeds(void **state) {
  (void)state;
  sim_wind_def w = vk_wind(15.0);
  double worst = 0.0;
  for (unsigned long long seed = 100; seed < 130; seed++) {
    sim_gust *g = make(&w, seed);
    for (double z = 50.0; z <= 800.0; z *= 1.6)
      for (int j = 0; j < 3; j++) {
        double s = sqrt(sim_gust_line_variance(g, j, z)), t = sim_gust_target_sigma(g, j, z);
        assert_rel(s, t, TOL_STD);
        if (fabs(s / t - 1.0) > worst) worst = fabs(s / t - 1.0);
      }
    sim_gust_free(g);
  }
  print_message("von Karman lines: worst |sigma_lines/target - 1| = %.4f (30 seeds)\n", worst);
}

/* One-sided PSD against the target and the -5/3 inertial slope, at 300 m. */
static void test_vk_psd_and_slope(void **state) {
  (void)state;
  sim_wind_def w = vk_wind(10.0);
  sim_gust *g = make(&w, 7);
  const double z = 300.0, fs = 20.0;
  const int n = 1 << 18, nseg = 1 << 12, nb = nseg / 2 + 1;
  double *buf = malloc(sizeof(double) * 3 * n), *p = malloc(sizeof(double) * nb),
         *f = malloc(sizeof(double) * nb), *tg = malloc(sizeof(double) * nb);
  record(g, 0.0, z, 0.0, 1.0 / fs, n, buf, buf + n, buf + 2 * n);
  double U = sim_wind_mean_speed(&w, z);
  for (int k = 0; k < nb; k++)
    f[k] = sim_analysis_freq(k, fs, nseg);
  const char *name[3] = {"u", "v", "w"};
  for (int j = 0; j < 3; j++) {
    sim_analysis_psd(buf + j * n, n, fs, nseg, p);
    /* frozen field: S(f) = Phi(Omega = 2 pi f / U) 2 pi / U */
    for (int k = 0; k < nb; k++)
      tg[k] = k ? sim_gust_target_psd(g, j, z, 2.0 * SIM_PI * f[k] / U) * 2.0 * SIM_PI / U : 0.0;
    double lo = 1e9, hi = 0.0;
    for (double f0 = 0.02; f0 < 4.0; f0 *= 2.0) {
      double r = sim_analysis_band_mean(p, nb, fs, nseg, f0, 2.0 * f0) /
                 sim_analysis_band_mean(tg, nb, fs, nseg, f0, 2.0 * f0);
      if (r < lo) lo = r;
      if (r > hi) hi = r;
      assert_true(r > PSD_LO && r < PSD_HI);
    }
    /* slope on octave means (one point per octave), 0.2..6 Hz: aL Omega > 20 */
    double fo[8], po[8];
    int m = 0;
    for (double f0 = 0.2; f0 < 6.0; f0 *= 2.0, m++) {
      fo[m] = f0 * sqrt(2.0);
      po[m] = sim_analysis_band_mean(p, nb, fs, nseg, f0, 2.0 * f0);
    }
    double slope = sim_analysis_loglog_slope(fo, po, m, 0.0, 100.0);
    print_message("von Karman %s at %.0f m: PSD/target per octave %.2f..%.2f, slope %.3f\n",
                  name[j], z, lo, hi, slope);
    assert_near(slope, -5.0 / 3.0, TOL_SLOPE);
  }
  free(buf);
  free(p);
  free(f);
  free(tg);
  sim_gust_free(g);
}

/* Dryden: rms, spectrum shape (octave means) and the -2 high-wavenumber slope. */
static void test_dryden_rms_and_shape(void **state) {
  (void)state;
  sim_wind_def w = sim_default_wind_def();
  w.speed_m_s = 10.0;
  w.profile = SIM_WIND_PROFILE_CONSTANT;
  w.turbulence.model = SIM_TURB_DRYDEN;
  w.turbulence.rms_m_s = 6.4008; /* 21 ft/s */
  const int n = 1 << 17, nseg = 1 << 12, nb = nseg / 2 + 1;
  const double fs = 1.0, z = 300.0, U = 10.0;
  double *buf = malloc(sizeof(double) * 3 * n), *p = malloc(sizeof(double) * nb),
         *tg = malloc(sizeof(double) * nb);
  for (unsigned long long seed = 1; seed <= 3; seed++) {
    sim_gust *g = make(&w, seed);
    sim_gust_info in;
    sim_gust_get_info(g, &in);
    assert_int_equal(in.n_lines[0], 46);
    assert_near(2.0 * SIM_PI / in.omega_max, 60.96, 0.5);                  /* 200 ft */
    assert_near(2.0 * SIM_PI / in.omega_min, 60.96 * pow(1.1, 45), 100.0); /* ~15,000 ft */
    record(g, 0.0, z, 0.0, 1.0 / fs, n, buf, buf + n, buf + 2 * n);
    for (int j = 0; j < 3; j++) {
      double mean, std;
      mean_std(buf + j * n, n, &mean, &std);
      assert_rel(std, 6.4008, TOL_STD);
      if (seed != 1) continue;
      sim_analysis_psd(buf + j * n, n, fs, nseg, p);
      /* target: the Dryden spectrum over the 46-line band, scaled to the given rms */
      double lo_om = in.omega_min / sqrt(1.1), hi_om = in.omega_max * sqrt(1.1), cap = 0.0;
      for (int k = 0; k < 20000; k++) {
        double om = lo_om * pow(hi_om / lo_om, (k + 0.5) / 20000.0);
        cap += sim_gust_target_psd(g, j, z, om) * om * log(hi_om / lo_om) / 20000.0;
      }
      for (int k = 0; k < nb; k++) {
        double om = 2.0 * SIM_PI * sim_analysis_freq(k, fs, nseg) / U;
        tg[k] = (om >= lo_om && om <= hi_om)
                    ? sim_gust_target_psd(g, j, z, om) * 2.0 * SIM_PI / U * 6.4008 * 6.4008 / cap
                    : 0.0;
      }
      double rlo = 1e9, rhi = 0.0;
      for (double f0 = 0.004; f0 < 0.14; f0 *= 2.0) {
        double r = sim_analysis_band_mean(p, nb, fs, nseg, f0, 2.0 * f0) /
                   sim_analysis_band_mean(tg, nb, fs, nseg, f0, 2.0 * f0);
        if (r < rlo) rlo = r;
        if (r > rhi) rhi = r;
        assert_true(r > PSD_LO && r < PSD_HI);
      }
      double fo[8], po[8];
      int m = 0;
      for (double f0 = 0.02; f0 < 0.15; f0 *= 2.0, m++) { /* L Omega > 6: the -2 range */
        fo[m] = f0 * sqrt(2.0);
        po[m] = sim_analysis_band_mean(p, nb, fs, nseg, f0, 2.0 * f0);
      }
      double slope = sim_analysis_loglog_slope(fo, po, m, 0.0, 1.0);
      print_message("Dryden comp %d: std %.3f m/s, PSD/target %.2f..%.2f, slope %.3f\n", j, std,
                    rlo, rhi, slope);
      assert_near(slope, -2.0, TOL_SLOPE);
    }
    sim_gust_free(g);
  }
  free(buf);
  free(p);
  free(tg);
}

/* Two seeds: different storms, same statistics; one seed twice: bit-identical. */
static void test_seeds(void **state) {
  (void)state;
  sim_wind_def w = vk_wind(10.0);
  sim_gust *a = make(&w, 1), *b = make(&w, 1), *c = make(&w, 2);
  const int n = 20000;
  double *ra = malloc(sizeof(double) * 9 * n), *rb = ra + 3 * n, *rc = rb + 3 * n;
  record(a, 10.0, 200.0, 0.0, 4.913, n, ra, ra + n, ra + 2 * n);
  record(b, 10.0, 200.0, 0.0, 4.913, n, rb, rb + n, rb + 2 * n);
  record(c, 10.0, 200.0, 0.0, 4.913, n, rc, rc + n, rc + 2 * n);
  assert_memory_equal(ra, rb, sizeof(double) * 3 * n);
  double maxd = 0.0;
  for (int k = 0; k < 3 * n; k++)
    maxd = fmax(maxd, fabs(ra[k] - rc[k]));
  double t = sim_gust_target_sigma(a, 0, 200.0);
  assert_true(maxd > t); /* a different storm */
  for (int j = 0; j < 3; j++) {
    double m1, s1, m2, s2, tj = sim_gust_target_sigma(a, j, 200.0);
    mean_std(ra + j * n, n, &m1, &s1);
    mean_std(rc + j * n, n, &m2, &s2);
    assert_rel(s1, tj, TOL_STD);
    assert_rel(s2, tj, TOL_STD);
  }
  free(ra);
  sim_gust_free(a);
  sim_gust_free(b);
  sim_gust_free(c);
}

/* The tables against direct summation of the lines (the controlled error). */
static void test_tables_match_direct_sum(void **state) {
  (void)state;
  const sim_turbulence_model models[2] = {SIM_TURB_VON_KARMAN, SIM_TURB_DRYDEN};
  for (int mi = 0; mi < 2; mi++) {
    sim_wind_def w = vk_wind(12.0);
    w.turbulence.model = models[mi];
    sim_gust *g = make(&w, 3);
    sim_gust_info in;
    sim_gust_get_info(g, &in);
    double se = 0.0, ss = 0.0;
    sim_rng r;
    sim_rng_seed(&r, 9);
    for (int k = 0; k < 20000; k++) {
      double p[3] = {-1500.0 + 3000.0 * sim_rng_uniform(&r), 200.0 * sim_rng_uniform(&r),
                     5.0 + 900.0 * sim_rng_uniform(&r)};
      double t = 2000.0 * sim_rng_uniform(&r), a[3], b[3];
      sim_gust_eval(g, t, p, a);
      sim_gust_eval_exact(g, t, p, b);
      for (int j = 0; j < 3; j++) {
        se += (a[j] - b[j]) * (a[j] - b[j]);
        ss += b[j] * b[j];
      }
    }
    double rel = sqrt(se / ss);
    print_message("%s tables: rms error / rms gust = %.4f; %d levels (level error %.4f), %d "
                  "groups, %.2f MB, lines %.2e..%.2e rad/m\n",
                  sim_turbulence_model_names[models[mi]], rel, in.n_levels, in.level_error,
                  in.n_groups, in.table_bytes / 1e6, in.omega_min, in.omega_max);
    assert_true(rel < TOL_TABLE);
    sim_gust_free(g);
  }
}

/* FNV-1a of the table path's values at 4000 fixed points (x, y, z, t) and of the cached
 * path over 2000 calls of 12 nodes: what pins the tables (and the cached path) bit for bit. */
static uint64_t field_hash(const sim_gust *g) {
  uint64_t h = 1469598103934665603u;
  sim_rng r;
  sim_rng_seed(&r, 11);
  double v[36];
  for (int k = 0; k < 4000; k++) {
    double p[3] = {-2000.0 + 4000.0 * sim_rng_uniform(&r), -500.0 + 1000.0 * sim_rng_uniform(&r),
                   -10.0 + 1070.0 * sim_rng_uniform(&r)};
    sim_gust_eval(g, 700.0 * sim_rng_uniform(&r), p, v);
    for (int j = 0; j < 3; j++) {
      uint64_t b;
      memcpy(&b, v + j, sizeof b);
      for (int q = 0; q < 8; q++)
        h = (h ^ ((b >> (8 * q)) & 0xffu)) * 1099511628211u;
    }
  }
  double *cache = calloc(sim_gust_cache_size(g, 12) + 1, sizeof(double)), pos[36];
  sim_gust_cache_reset(cache);
  for (int s = 0; s < 2000; s++) {
    double t = 0.004 * s;
    for (int n = 0; n < 12; n++) {
      pos[3 * n] = 40.0 * n + 2.0 * t;
      pos[3 * n + 1] = 5.0 * n;
      pos[3 * n + 2] = 30.0 * n + 3.0 * sin(t + n);
    }
    memset(v, 0, sizeof v);
    sim_gust_add_cached(g, cache, t, 12, pos, v);
    for (int j = 0; j < 36; j++) {
      uint64_t b;
      memcpy(&b, v + j, sizeof b);
      for (int q = 0; q < 8; q++)
        h = (h ^ ((b >> (8 * q)) & 0xffu)) * 1099511628211u;
    }
  }
  free(cache);
  return h;
}

/* The tables are pinned bit for bit, for von Karman with 11 levels (3 groups) and Dryden: a
 * change of the fill's order of operations, of the layout or of the cached path shows here. A
 * deliberate change of the field must re-pin these values (and say why); a different libm
 * (cos, sin, pow) would change them too. Re-pinned in session 7 (issue 15): the tables hold
 * 16-bit quanta instead of floats and a table short of its need by at most 10% is not doubled
 * (sim/gust.c, docs/model.md 13.7); the fill's sums are the same. */
static void test_tables_pinned(void **state) {
  (void)state;
  const uint64_t pinned[2] = {0x6ae52c20f7e5e802u, 0x463ccfb1f8ab9f07u};
  uint64_t h[2];
  for (int mi = 0; mi < 2; mi++) {
    sim_wind_def w = vk_wind(10.0);
    if (mi) w.turbulence.model = SIM_TURB_DRYDEN;
    sim_gust *g = make(&w, 1);
    h[mi] = field_hash(g);
    print_message("%s: field hash 0x%016llx (pinned 0x%016llx)\n",
                  sim_turbulence_model_names[w.turbulence.model], (unsigned long long)h[mi],
                  (unsigned long long)pinned[mi]);
    sim_gust_free(g);
  }
  assert_true(h[0] == pinned[0]);
  assert_true(h[1] == pinned[1]);
}

/* The window fill's four-node AVX2 path (fill4_avx2) gives the per-node code's numbers bit for
 * bit: two caches on the same calls, one with each path, 13, 14 and 15 nodes (three blocks of
 * four and one left over, or two or three padded to a fourth block) from below the ground to
 * 1000 m moving at up to ~3 m/s, steps inside the
 * window and longer than it; von Karman with 11 levels, with one level (constant scale
 * lengths) and Dryden. */
static void test_fill_simd_matches_scalar(void **state) {
  (void)state;
  for (int v = 0; v < 3; v++) {
    sim_wind_def w = vk_wind(10.0);
    if (v == 1)
      for (int j = 0; j < 3; j++)
        w.turbulence.scale_length_m[j] = 150.0;
    if (v == 2) w.turbulence.model = SIM_TURB_DRYDEN;
    sim_gust *g = make(&w, 5);
    if (!sim_gust_set_simd(g, 1)) {
      print_message("no AVX2 on this CPU: the per-node fill only\n");
      sim_gust_free(g);
      return;
    }
    enum { NMAX = 15 };
    const size_t cs = sim_gust_cache_size(g, NMAX);
    double *ca = calloc(cs, sizeof(double)), *cb = calloc(cs, sizeof(double));
    double pos[3 * NMAX], a[3 * NMAX], b[3 * NMAX], diff = 0.0;
    long differ = 0;
    for (int s = 0; s < 6000; s++) {
      /* 13, 14, 15 nodes: one, two (padded) or three (padded) after the blocks of four */
      const int NN = 13 + s / 2000;
      if (s % 2000 == 0) {
        sim_gust_cache_reset(ca);
        sim_gust_cache_reset(cb);
      }
      const double dt = s < 3000 ? 0.004 : 0.02, t = s < 3000 ? dt * s : 12.0 + dt * (s - 3000);
      if (s % 2000 == 0 || s == 3000) {
        sim_gust_cache_set_step(g, ca, dt);
        sim_gust_cache_set_step(g, cb, dt);
      }
      for (int n = 0; n < NN; n++) {
        pos[3 * n] = 90.0 * n - 400.0 + 2.5 * t + 3.0 * sin(0.7 * t + n);
        pos[3 * n + 1] = 20.0 * n + 2.0 * cos(0.5 * t + 2 * n);
        pos[3 * n + 2] = n == 0 ? 0.0 : (n == 1 ? -3.0 : 80.0 * n - 40.0 + 4.0 * sin(0.3 * t + n));
      }
      memset(a, 0, sizeof a);
      memset(b, 0, sizeof b);
      sim_gust_set_simd(g, 1);
      sim_gust_add_cached(g, ca, t, NN, pos, a);
      sim_gust_set_simd(g, 0);
      sim_gust_add_cached(g, cb, t, NN, pos, b);
      if (memcmp(a, b, sizeof a) != 0) differ++;
      for (int i = 0; i < 3 * NN; i++)
        diff = fmax(diff, fabs(a[i] - b[i]));
    }
    double rms = 0.0;
    for (int i = 6; i < 3 * 15; i++) /* something was computed (nodes 0, 1: the ground, 0) */
      rms += a[i] * a[i];
    print_message("variant %d: %ld of 6000 calls differ, largest difference %.3g m/s, |gust| %.3g "
                  "m/s\n",
                  v, differ, diff, sqrt(rms));
    assert_int_equal(differ, 0);
    assert_true(rms > 0.0);
    assert_true(a[0] == 0.0 && a[1] == 0.0 && a[2] == 0.0 && a[3] == 0.0);
    free(ca);
    free(cb);
    sim_gust_free(g);
  }
}

/* User overrides: constant intensities and scale lengths need one level, and the
 * std follows the given intensity; the number of bands changes the line count. */
static void test_overrides(void **state) {
  (void)state;
  sim_wind_def w = vk_wind(10.0);
  w.turbulence.intensity[0] = 0.15;
  w.turbulence.intensity[1] = 0.12;
  w.turbulence.intensity[2] = 0.08;
  w.turbulence.scale_length_m[0] = 200.0;
  w.turbulence.scale_length_m[1] = 100.0;
  w.turbulence.scale_length_m[2] = 50.0;
  w.turbulence.bands = 60;
  sim_gust *g = make(&w, 4);
  sim_gust_info in;
  sim_gust_get_info(g, &in);
  assert_int_equal(in.n_levels, 1);
  assert_int_equal(in.n_lines[2], 60);
  double U = sim_wind_mean_speed(&w, 150.0);
  assert_near(sim_gust_target_sigma(g, 0, 150.0), 0.15 * U, 1e-12);
  assert_near(sim_gust_target_sigma(g, 2, 150.0), 0.08 * U, 1e-12);
  for (int j = 0; j < 3; j++)
    assert_rel(sqrt(sim_gust_line_variance(g, j, 150.0)), sim_gust_target_sigma(g, j, 150.0),
               TOL_STD);
  sim_gust_free(g);
  /* eq 14 values at two heights */
  sim_wind_def d = vk_wind(10.0);
  sim_gust *h = make(&d, 1);
  double U100 = sim_wind_mean_speed(&d, 100.0);
  double iu = 0.1 + 4.328e-9 * 200.0 * 200.0 * 200.0;
  assert_near(sim_gust_target_sigma(h, 0, 100.0), iu * U100, 1e-12);
  assert_near(sim_gust_target_sigma(h, 1, 100.0), (0.7 + 0.1) * iu * U100, 1e-12);
  assert_near(sim_gust_target_sigma(h, 2, 100.0), (0.25 + 0.25) * iu * U100, 1e-12);
  assert_near(sim_gust_target_sigma(h, 2, 400.0), 0.1 * sim_wind_mean_speed(&d, 400.0), 1e-12);
  assert_near(sim_gust_target_sigma(h, 0, -1.0), 0.0, 0.0); /* below ground: calm */
  sim_gust_free(h);
}

/* Step, ramp and 1-cosine gusts, frozen-field delay and the profile shape. */
static void test_deterministic_gusts(void **state) {
  (void)state;
  sim_wind_def w = sim_default_wind_def(); /* calm mean wind, power-law shape */
  sim_gust_event_def ev[3];
  ev[0] = sim_default_gust_event_def();
  ev[0].kind = SIM_GUST_STEP;
  ev[0].t_start_s = 5.0;
  ev[0].speed_m_s = 10.0;
  ev[0].relative_direction_rad = SIM_PI / 2.0; /* toward +Y */
  ev[1] = sim_default_gust_event_def();
  ev[1].kind = SIM_GUST_RAMP;
  ev[1].t_start_s = 10.0;
  ev[1].duration_s = 4.0;
  ev[1].vertical_m_s = 2.0;
  ev[1].convection_m_s = 20.0; /* reaches x' = 100 m 5 s later */
  ev[2] = sim_default_gust_event_def();
  ev[2].kind = SIM_GUST_ONE_MINUS_COSINE;
  ev[2].t_start_s = 20.0;
  ev[2].length_m = 100.0;
  ev[2].convection_m_s = 10.0; /* T = 10 s */
  ev[2].speed_m_s = 4.0;
  ev[2].follow_profile = 1;
  w.n_gusts = 3;
  w.gusts = ev;
  sim_gust *g = make(&w, 0);
  double p0[3] = {0.0, 0.0, 500.0}, p1[3] = {100.0, 0.0, 500.0}, p2[3] = {0.0, 0.0, 100.0}, o[3];
  sim_gust_eval(g, 4.999, p0, o);
  assert_near(o[1], 0.0, 0.0);
  sim_gust_eval(g, 5.0, p0, o);
  assert_near(o[1], 10.0, 1e-12);
  assert_near(o[0], 0.0, 1e-12);
  sim_gust_eval(g, 12.0, p0, o); /* ramp half way at x' = 0 */
  assert_near(o[2], 1.0, 1e-12);
  sim_gust_eval(g, 17.0, p1, o); /* and at x' = 100 m, 5 s later */
  assert_near(o[2], 1.0, 1e-12);
  sim_gust_eval(g, 25.0, p0, o); /* 1-cosine peak at T/2, profile shape 1 at h_g */
  assert_near(o[0], 4.0, 1e-12);
  sim_gust_eval(g, 25.0, p2, o);
  assert_near(o[0], 4.0 * pow(100.0 / 500.0, 0.19), 1e-6);
  sim_gust_eval(g, 30.5, p0, o);
  assert_near(o[0], 0.0, 1e-12);
  double oe[3];
  sim_gust_eval_exact(g, 25.0, p2, oe);
  assert_near(oe[0], 4.0 * pow(100.0 / 500.0, 0.19), 1e-12);
  sim_gust_free(g);
}

/* A measured series: interpolation, held ends, non-uniform times, frozen-field delay. */
static void test_series(void **state) {
  (void)state;
  const double t[4] = {0.0, 1.0, 2.0, 3.0}, u[4] = {1.0, 3.0, 2.0, 2.0},
               wv[4] = {0.0, 0.5, -0.5, 0.0};
  sim_wind_def w = sim_default_wind_def();
  w.speed_m_s = 5.0;
  w.profile = SIM_WIND_PROFILE_CONSTANT;
  w.direction_rad = SIM_PI / 2.0; /* mean toward +Y: u along +Y, v along -X */
  w.series.n = 4;
  w.series.t_s = t;
  w.series.u_m_s = u;
  w.series.w_m_s = wv;
  w.series.convection_m_s = -1.0; /* = U_ref = 5 m/s */
  sim_gust *g = make(&w, 0);
  double p[3] = {0.0, 0.0, 50.0}, o[3];
  sim_gust_eval(g, 0.5, p, o);
  assert_near(o[1], 2.0, 1e-12);
  assert_near(o[0], 0.0, 1e-12);
  assert_near(o[2], 0.25, 1e-12);
  sim_gust_eval(g, -3.0, p, o); /* held ends */
  assert_near(o[1], 1.0, 1e-12);
  sim_gust_eval(g, 99.0, p, o);
  assert_near(o[1], 2.0, 1e-12);
  double q[3] = {0.0, 10.0, 50.0}; /* 10 m downwind: 2 s later */
  sim_gust_eval(g, 2.5, q, o);
  assert_near(o[1], 2.0, 1e-12);
  sim_gust_free(g);
  const double tn[3] = {0.0, 0.1, 10.0}, un[3] = {0.0, 1.0, 2.0};
  sim_wind_def w2 = sim_default_wind_def();
  w2.series.n = 3;
  w2.series.t_s = tn;
  w2.series.u_m_s = un;
  w2.series.convection_m_s = 0.0;
  g = make(&w2, 0);
  sim_gust_eval(g, 5.05, p, o);
  assert_near(o[0], 1.5, 1e-12);
  sim_gust_free(g);
}

/* Bad definitions are rejected with where and why. */
static void test_validation(void **state) {
  (void)state;
  sim_gust *g = NULL;
  sim_error err;
  sim_wind_def w = vk_wind(10.0);
  w.turbulence.bands = 0;
  assert_int_equal(sim_gust_create(&w, 0, &grid, &g, &err), SIM_EINVAL);
  assert_null(g);
  assert_string_equal(err.where, "wind.turbulence");
  sim_wind_def r = sim_default_wind_def();
  sim_gust_event_def e = sim_default_gust_event_def();
  e.kind = SIM_GUST_RAMP;
  r.n_gusts = 1;
  r.gusts = &e;
  assert_int_equal(sim_gust_create(&r, 0, &grid, &g, &err), SIM_EINVAL);
  assert_string_equal(err.where, "wind.gusts[0]");
  e.kind = SIM_GUST_ONE_MINUS_COSINE;
  e.length_m = 50.0; /* mean speed 0, no convection speed: no duration */
  assert_int_equal(sim_gust_create(&r, 0, &grid, &g, &err), SIM_EINVAL);
  const double t[3] = {0.0, 1.0, 1.0}, u[3] = {0.0, 0.0, 0.0};
  sim_wind_def s = sim_default_wind_def();
  s.series.n = 3;
  s.series.t_s = t;
  s.series.u_m_s = u;
  assert_int_equal(sim_gust_create(&s, 0, &grid, &g, &err), SIM_EINVAL);
  assert_string_equal(err.where, "wind.series");
  /* nothing to compile: NULL and 0 */
  sim_wind_def calm = sim_default_wind_def();
  assert_int_equal(sim_gust_create(&calm, 0, &grid, &g, &err), 0);
  assert_null(g);
  sim_gust_free(NULL);
  assert_ptr_equal(sim_turbulence_type_by_name("dryden"), &sim_turbulence_dryden);
  assert_ptr_equal(sim_turbulence_type_of(SIM_TURB_VON_KARMAN), &sim_turbulence_von_karman);
  assert_null(sim_turbulence_type_by_name("none"));
}

/* Every variant through the same battery: its spectrum integrates to 1 and its lines
 * cover the spectrum's variance. */
static void test_variant_battery(void **state) {
  (void)state;
  const sim_turbulence_type *types[2] = {&sim_turbulence_von_karman, &sim_turbulence_dryden};
  sim_wind_def w = vk_wind(10.0);
  for (int v = 0; v < 2; v++)
    for (int j = 0; j < 3; j++)
      for (double z = 30.0; z < 1000.0; z *= 3.0) {
        double s = 0.0, lo = 1e-7, hi = 1e4;
        const int n = 200000;
        for (int k = 0; k < n; k++) { /* integral in log omega */
          double om = lo * pow(hi / lo, (k + 0.5) / n);
          s += types[v]->spectrum(&w.turbulence, &w, j, z, om) * om * log(hi / lo) / n;
        }
        assert_near(s, 1.0, 0.003);
      }
}

/* The cached path (wind time step, per-run cache) against the table path, on an RK4
 * call pattern with moving nodes, from t_start (s) at step dt (s) (the window set to dt
 * as the run loop does); one call sequence twice is bit-identical. Returns the rms error
 * over the rms gust. */
static double cached_error(double dt, double t_start, int steps) {
  sim_wind_def w = vk_wind(12.0);
  sim_gust *g = make(&w, 5);
  enum { NN = 20 };
  size_t nc = sim_gust_cache_size(g, NN);
  assert_true(nc > 0);
  double *c1 = malloc(sizeof(double) * nc), *c2 = malloc(sizeof(double) * nc);
  sim_gust_cache_reset(c1);
  sim_gust_cache_reset(c2);
  sim_gust_cache_set_step(g, c1, dt);
  sim_gust_cache_set_step(g, c2, dt);
  double pos[3 * NN], a[3 * NN], b[3 * NN], e[3 * NN], se = 0.0, ss = 0.0;
  const double h[4] = {0.0, 0.5, 0.5, 1.0};
  for (int step = 0; step < steps; step++) {
    for (int s = 0; s < 4; s++) {
      double t = t_start + (step + h[s]) * dt;
      for (int k = 0; k < NN; k++) { /* nodes swinging at up to ~3 m/s */
        pos[3 * k] = -500.0 + 50.0 * k + 2.0 * sin(1.3 * t + k);
        pos[3 * k + 1] = 1.0 * cos(0.7 * t + k);
        pos[3 * k + 2] = 20.0 + 30.0 * k + 0.5 * sin(3.0 * t);
        a[3 * k] = a[3 * k + 1] = a[3 * k + 2] = 0.0;
        b[3 * k] = b[3 * k + 1] = b[3 * k + 2] = 0.0;
        e[3 * k] = e[3 * k + 1] = e[3 * k + 2] = 0.0;
      }
      sim_gust_add_cached(g, c1, t, NN, pos, a);
      sim_gust_add_cached(g, c2, t, NN, pos, b);
      sim_gust_add(g, t, NN, pos, e);
      assert_memory_equal(a, b, sizeof a);
      for (int k = 0; k < 3 * NN; k++) {
        se += (a[k] - e[k]) * (a[k] - e[k]);
        ss += e[k] * e[k];
      }
    }
  }
  double rel = sqrt(se / ss);
  print_message("cached path: wind step %.2f ms, dt %.1f ms from t = %.0f s: rms error / rms "
                "gust = %.4f\n",
                1e3 * sim_gust_wind_dt(g), 1e3 * dt, t_start, rel);
  free(c1);
  free(c2);
  sim_gust_free(g);
  return rel;
}

/* Early (the ramp and small phase shear) and late (t ~ 600 s: the height-dependent
 * convection has sheared the field, so vertical motion matters most), at 1 ms and at
 * steps longer than the wind step (the window then covers the step). */
static void test_cached_path(void **state) {
  (void)state;
  assert_true(cached_error(1e-3, 0.0, 20000) < 0.015);
  assert_true(cached_error(1e-3, 600.0, 5000) < 0.015);
  assert_true(cached_error(4e-3, 600.0, 2000) < 0.015);
  /* steps over dt_w / 2: the window is two steps (sim_gust_cache_set_step), its error grows
   * with its length squared; late in the run the sheared field makes the nodes' vertical
   * swing (1.5 m/s here) count most */
  assert_true(cached_error(10e-3, 0.0, 2000) < 0.01);
  assert_true(cached_error(10e-3, 600.0, 2000) < 0.03);
  assert_true(cached_error(20e-3, 0.0, 1000) < 0.02);
  assert_true(cached_error(20e-3, 600.0, 1000) < 0.06);
}

/* Seed 003 §V on the LAR spherical system: equilibrium in calm air, then the wind
 * steps to a 10 m/s power-law profile. The system moves downwind, overshoots, and
 * settles to the static equilibrium of that steady wind (TOL_SETTLE of the move). */
#define TOL_SETTLE 0.03
static void test_step_gust_settles_to_statics(void **state) {
  (void)state;
  sim_system_def def, ref;
  tm_lar_spherical(&def, 0.0);
  tm_lar_spherical(&ref, 10.0);
  sim_gust_event_def step = sim_default_gust_event_def();
  step.kind = SIM_GUST_STEP;
  step.t_start_s = 1.0;
  step.speed_m_s = 10.0;
  step.follow_profile = 1; /* 10 (z / 500 m)^0.19, the reference's mean wind */
  def.wind.n_gusts = 1;
  def.wind.gusts = &step;
  sim_model *m = NULL, *mr = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  assert_int_equal(sim_model_create(&ref, &mr, &err), 0);
  sim_data *d = sim_data_create(m), *dr = sim_data_create(mr);
  sim_relax_config rc = sim_default_relax_config();
  assert_int_equal(sim_statics_relax(m, d, &rc, NULL, &err), 0);
  assert_int_equal(sim_statics_relax(mr, dr, &rc, NULL, &err), 0);
  sim_update_outputs(mr, dr);
  const int rx = 3; /* the receiver */
  double x0 = sim_point_pos(m, d, rx)[0], xeq = sim_point_pos(mr, dr, rx)[0];
  double zeq = sim_point_pos(mr, dr, rx)[2];
  double xmax = x0;
  const double dt = 1e-3;
  for (long k = 0; k < 150000; k++) {
    sim_integrator_rk4.step(m, d, dt);
    if (k % 100 == 0) {
      sim_update_outputs(m, d);
      xmax = fmax(xmax, sim_point_pos(m, d, rx)[0]);
    }
  }
  sim_update_outputs(m, d);
  double x = sim_point_pos(m, d, rx)[0], z = sim_point_pos(m, d, rx)[2];
  double move = xeq - x0;
  print_message("step 0 -> 10 m/s: receiver x %.3f -> %.3f m (max %.3f), statics %.3f m; z %.3f, "
                "statics %.3f m\n",
                x0, x, xmax, xeq, z, zeq);
  assert_true(move > 0.1);             /* downwind */
  assert_true(xmax > x0 + 0.5 * move); /* it moved */
  assert_near(x, xeq, TOL_SETTLE * move);
  assert_near(z, zeq, TOL_SETTLE * move + 0.01);
  sim_data_free(d);
  sim_data_free(dr);
  sim_model_free(m);
  sim_model_free(mr);
  tm_free(&def);
  tm_free(&ref);
}

/* Through the model: air_vel = mean + gust at each node, and two runs of one seed are
 * bit-identical while another seed differs. */
static void run_model(unsigned long long seed, double *out, int *n_out) {
  sim_system_def def;
  tm_bench_line(&def, 10, 8.0);
  def.wind.turbulence.model = SIM_TURB_VON_KARMAN;
  def.seed = seed;
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  assert_non_null(m->gust);
  sim_data *d = sim_data_create(m);
  for (int k = 0; k < 3000; k++)
    sim_integrator_rk4.step(m, d, 1e-3);
  sim_update_outputs(m, d);
  for (int n = 0; n < m->n_nodes; n++) { /* air = mean + gust (cached path: TOL_CACHE) */
    double rho, u, g[3], z = d->pos[3 * n + 2];
    sim_model_air(m, z, &rho, &u, NULL);
    sim_gust_eval(m->gust, d->t, d->pos + 3 * n, g);
    double tol = TOL_CACHE * sim_gust_target_sigma(m->gust, 0, z) + 1e-12;
    assert_near(d->air_vel[3 * n], u * m->wind_dir[0] + g[0], tol);
    assert_near(d->air_vel[3 * n + 2], g[2], tol);
  }
  memcpy(out, d->y, sizeof(double) * (size_t)m->n_state);
  *n_out = m->n_state;
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

static void test_model_bit_identical(void **state) {
  (void)state;
  double a[200], b[200], c[200];
  int na, nb, nc;
  run_model(42, a, &na);
  run_model(42, b, &nb);
  run_model(43, c, &nc);
  assert_int_equal(na, nb);
  assert_memory_equal(a, b, sizeof(double) * (size_t)na);
  assert_memory_not_equal(a, c, sizeof(double) * (size_t)na);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_vk_std_matches_eq14),
      cmocka_unit_test(test_vk_line_variance_many_seeds),
      cmocka_unit_test(test_vk_normalisation_variance),
      cmocka_unit_test(test_turbulence_ramp),
      cmocka_unit_test(test_vk_psd_and_slope),
      cmocka_unit_test(test_dryden_rms_and_shape),
      cmocka_unit_test(test_seeds),
      cmocka_unit_test(test_tables_match_direct_sum),
      cmocka_unit_test(test_tables_pinned),
      cmocka_unit_test(test_fill_simd_matches_scalar),
      cmocka_unit_test(test_overrides),
      cmocka_unit_test(test_deterministic_gusts),
      cmocka_unit_test(test_series),
      cmocka_unit_test(test_validation),
      cmocka_unit_test(test_variant_battery),
      cmocka_unit_test(test_cached_path),
      cmocka_unit_test(test_step_gust_settles_to_statics),
      cmocka_unit_test(test_model_bit_identical),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
