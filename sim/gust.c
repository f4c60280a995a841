/* sim/gust.c - turbulence variants, their tabulation, deterministic gusts and series.
 * See sim/gust.h for the design and docs/model.md §13 for the equations and numbers.
 */
#include "sim/gust.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/consts.h"

#if defined(__x86_64__) && !defined(SIM_NO_AVX2)
#include <immintrin.h>
#define SIM_GUST_AVX2 1
#else
#define SIM_GUST_AVX2 0
#endif

/* ---- von Karman (seed 000 eq 14-16, one-sided forms of PHYSICS.md 4) ---- */

#define VK_A       1.339  /* a of eq 16: makes the spectra integrate to sigma^2 */
#define VK_OMEGA0  1.0e-4 /* Omega_0 (rad/m), seed 000 step 1 */
#define VK_DOMEGA0 1.0e-4 /* dOmega_0 (rad/m) */
#define VK_GROWTH  1.2    /* dOmega_i = 1.2 dOmega_(i-1) */

static double vk_height(const sim_turbulence_def *d, double z) {
  return z > d->min_height_m ? z : d->min_height_m;
}

static double vk_scale(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z) {
  if (d->scale_length_m[comp] > 0.0) return d->scale_length_m[comp];
  double h = vk_height(d, z), hg = w->reference_height_m;
  switch (comp) {
  case 0:
    return 280.0 * pow(h / hg, 0.35);
  case 1:
    return 140.0 * pow(h / hg, 0.48);
  default:
    return h <= 400.0 ? 0.35 * h : 140.0;
  }
}

static int vk_n_lines(const sim_turbulence_def *d) {
  return d->bands;
}

static void vk_lines(const sim_turbulence_def *d, int comp, sim_rng *rng, double *omega, double *lo,
                     double *hi) {
  (void)comp;
  double edge = VK_OMEGA0, width = VK_DOMEGA0;
  for (int i = 0; i < d->bands; i++) {
    lo[i] = edge;
    hi[i] = edge + width;
    omega[i] = edge + width * sim_rng_uniform(rng); /* step 2 */
    edge += width;
    width *= VK_GROWTH;
  }
}

static double vk_sigma(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z,
                       double u) {
  (void)w;
  if (!(z > 0.0) || !(u > 0.0)) return 0.0;
  double h = vk_height(d, z);
  double iu = d->intensity[0] >= 0.0
                  ? d->intensity[0]
                  : (h >= 300.0 ? 0.1 : 0.1 + 4.328e-9 * (300.0 - h) * (300.0 - h) * (300.0 - h));
  if (comp == 0) return iu * u;
  if (d->intensity[comp] >= 0.0) return d->intensity[comp] * u;
  double ratio = h >= 300.0 ? 1.0 : (comp == 1 ? 0.7 + h / 1000.0 : 0.25 + h / 400.0);
  return ratio * iu * u;
}

static double vk_spectrum(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z,
                          double omega) {
  double L = vk_scale(d, w, comp, z), s = VK_A * L * omega, s2 = s * s;
  /* seed 000 eq 16 as printed: L/pi (u), L/(2 pi) (v, w), half the one-sided forms */
  double f = d->normalisation == SIM_TURB_NORM_SEED000_AS_PRINTED ? 0.5 : 1.0;
  if (comp == 0) return f * 2.0 * L / SIM_PI * pow(1.0 + s2, -5.0 / 6.0);
  return f * L / SIM_PI * (1.0 + 8.0 / 3.0 * s2) * pow(1.0 + s2, -11.0 / 6.0);
}

static double vk_line_amp2(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z,
                           double omega, double lo, double hi) {
  return 2.0 * vk_spectrum(d, w, comp, z, omega) * (hi - lo); /* step 5 */
}

const sim_turbulence_type sim_turbulence_von_karman = {
    .name = "von_karman",
    .n_lines = vk_n_lines,
    .lines = vk_lines,
    .sigma = vk_sigma,
    .spectrum = vk_spectrum,
    .line_amp2 = vk_line_amp2,
};

/* ---- Dryden (seed 002; MIL-F-8785B/C forms, isotropic above 2000 ft) ---- */

#define DR_N       46    /* wavelengths */
#define DR_LAMBDA0 60.96 /* 200 ft (m): the shortest wavelength */
#define DR_RATIO   1.1   /* 10% spacing: 200 ft x 1.1^45 = 14,578 ft */
#define DR_L       533.4 /* 1750 ft (m) */

static double dr_scale(const sim_turbulence_def *d, int comp) {
  return d->scale_length_m[comp] > 0.0 ? d->scale_length_m[comp] : DR_L;
}

/* Integral of the normalised spectrum from 0 to s / L (s = L Omega). */
static double dr_cdf(int comp, double s) {
  if (comp == 0) return 2.0 / SIM_PI * atan(s);
  return (2.0 * atan(s) - s / (1.0 + s * s)) / SIM_PI;
}

static int dr_n_lines(const sim_turbulence_def *d) {
  (void)d;
  return DR_N;
}

static void dr_lines(const sim_turbulence_def *d, int comp, sim_rng *rng, double *omega, double *lo,
                     double *hi) {
  (void)d;
  (void)comp;
  (void)rng; /* fixed wavelengths; only the phases are random */
  double half = sqrt(DR_RATIO);
  for (int k = 0; k < DR_N; k++) {
    double om = 2.0 * SIM_PI / (DR_LAMBDA0 * pow(DR_RATIO, DR_N - 1 - k)); /* ascending */
    omega[k] = om;
    lo[k] = om / half;
    hi[k] = om * half;
  }
}

static double dr_sigma(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z,
                       double u) {
  (void)w;
  (void)comp;
  (void)u;
  return z > 0.0 ? d->rms_m_s : 0.0;
}

static double dr_spectrum(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z,
                          double omega) {
  (void)w;
  (void)z;
  double L = dr_scale(d, comp), s = L * omega, s2 = s * s;
  if (comp == 0) return 2.0 * L / SIM_PI / (1.0 + s2);
  return L / SIM_PI * (1.0 + 3.0 * s2) / ((1.0 + s2) * (1.0 + s2));
}

static double dr_line_amp2(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z,
                           double omega, double lo, double hi) {
  (void)w;
  (void)z;
  (void)omega;
  double L = dr_scale(d, comp), half = sqrt(DR_RATIO);
  double om_lo = 2.0 * SIM_PI / (DR_LAMBDA0 * pow(DR_RATIO, DR_N - 1)) / half;
  double om_hi = 2.0 * SIM_PI / DR_LAMBDA0 * half;
  double total = dr_cdf(comp, L * om_hi) - dr_cdf(comp, L * om_lo);
  /* spectrum integrated over the interval, scaled so the 46 lines carry sigma^2 */
  return 2.0 * (dr_cdf(comp, L * hi) - dr_cdf(comp, L * lo)) / total;
}

const sim_turbulence_type sim_turbulence_dryden = {
    .name = "dryden",
    .n_lines = dr_n_lines,
    .lines = dr_lines,
    .sigma = dr_sigma,
    .spectrum = dr_spectrum,
    .line_amp2 = dr_line_amp2,
};

static const sim_turbulence_type *const turbulence_types[SIM_TURB_MODEL_COUNT] = {
    NULL, &sim_turbulence_von_karman, &sim_turbulence_dryden};

const sim_turbulence_type *sim_turbulence_type_of(sim_turbulence_model model) {
  if ((int)model < 0 || model >= SIM_TURB_MODEL_COUNT) return NULL;
  return turbulence_types[model];
}

const sim_turbulence_type *sim_turbulence_type_by_name(const char *name) {
  for (int i = 0; i < SIM_TURB_MODEL_COUNT; i++)
    if (turbulence_types[i] && strcmp(turbulence_types[i]->name, name) == 0)
      return turbulence_types[i];
  return NULL;
}

/* ---- the compiled object ---- */

#define N_GROUPS 3
static const double group_edge[N_GROUPS - 1] = {0.01, 0.2}; /* rad/m */
#define TABLE_RES       0.3       /* Omega_max dxi of a group's table (rad) */
#define TABLE_QUANT     2.0       /* narrowest band of a group / wavenumber quantum */
#define TABLE_MAX       (1 << 18) /* entries per level and group, at most */
#define TABLE_SLACK     1.1       /* entries short of the need a table may have (see below) */
#define LEVEL_TOL       0.01      /* rms relative amplitude error of the level interpolation */
#define LEVEL_MAX       32
#define LEVEL_SAMPLES   96
#define ROW             16 /* doubles per height row: 6 values, 2 pad, their 6 differences, 2 pad */
#define WIND_DT_MIN     1e-4 /* bounds of the cached path's wind time step (s) */
#define WIND_DT_MAX     0.05
#define WINDOW_TOL      0.002 /* rms error of the cached path's time interpolation / rms gust */
#define WINDOW_TURN_MAX 1.5   /* the fastest line turns by at most this in one wind step (rad) */
#define WINDOW_HEIGHTS  9 /* heights (geometric over the levels' range) the bound is checked at */
/* doubles per node: the window's line (value, slope: 3 + 3, read at every call), the value at
 * the window's end (3), the position at the last window change (3), the predicted point (3) */
#define CACHE_NODE 15
#define CACHE_HEAD 3 /* window index, window length (s), time of the last window change */
enum { R_SU, R_SV, R_SW, R_C, R_LAM, R_SHAPE, R_D = 8 }; /* R_D + x: row r + 1's x - row r's */

typedef struct gust_group {
  int n;          /* entries per level (power of two); 0 = no lines */
  int64_t mask;   /* n - 1 */
  double dxi;     /* spacing (m) */
  double inv_dxi; /* 1 / spacing (1/m) */
  double q;       /* wavenumber quantum 2 pi / (n dxi) (rad/m) */
  int16_t *val;   /* levels x (n + 1) x 4 (u, v, w, 0) in quanta of scale, level by level, the
                     entry n a copy of entry 0: entries k and k + 1 of a level are 16
                     adjacent bytes, and a node's next windows read the same cache lines */
  int32_t stride; /* int16 values per level: 4 (n + 1) */
  float scale[4]; /* the quantum of u, v, w (normalised by sigma) and 0: the largest value
                     the group's lines can sum to over 32767 */
} gust_group;

typedef struct gust_line {
  double omega, lo, hi, phase; /* rad/m, rad/m, rad/m, rad */
  int group;
} gust_line;

typedef struct gust_event {
  sim_gust_kind kind;
  double t0, T, inv_T; /* start (s), duration (s), 1/duration (1/s) */
  double amp[3];       /* inertial amplitude (m/s) */
  double inv_c;        /* 1 / convection speed (s/m); 0 = everywhere at once */
  double x_ref;        /* m */
  int follow;
} gust_event;

struct sim_gust {
  sim_wind_def wind;               /* copy, pointer members cleared */
  const sim_turbulence_type *type; /* NULL = no turbulence */
  double dir[2];                   /* mean-wind unit vector (cos, sin) */
  double conv_fixed;               /* turbulence convection speed if >= 0 (m/s); < 0 = local mean */
  int n_lines[3];
  gust_line *lines[3]; /* per component */
  int n_groups;
  gust_group grp[N_GROUPS];
  int n_lev;
  double lev_h0, lev_h1; /* level height range (m) */
  double level_error;
  /* height rows */
  int nz;
  double z0, inv_dz, smax;
  double *rows; /* nz x ROW */
  /* deterministic inputs */
  int n_events;
  gust_event *events;
  int ns; /* series samples */
  double *st, *su, *sv, *sw;
  double s_dt, s_inv_dt; /* uniform spacing (s), 0 = not uniform */
  double s_inv_c, s_xref;
  int s_follow;
  size_t table_bytes;
  double dtw, inv_dtw; /* wind time step of the cached path (s), its inverse */
  double ramp_s;       /* the turbulence's ramp-in (s); 0 = none */
  int simd;            /* 1: window fills take four nodes at once with AVX2 (fill4_avx2) */
};

static int is_pow2_ok(int64_t n) {
  return n > 0 && (n & (n - 1)) == 0;
}

static int validate(const sim_wind_def *w, const sim_gust_grid *grid, sim_error *err) {
  const sim_turbulence_def *d = &w->turbulence;
  if ((int)d->model < 0 || d->model >= SIM_TURB_MODEL_COUNT)
    return sim_error_set(err, SIM_EINVAL, 0, "wind.turbulence", "unknown turbulence model");
  if (!grid || grid->n < 2 || !(grid->dz_m > 0.0) || !isfinite(grid->z0_m))
    return sim_error_set(err, SIM_EINVAL, 0, "wind", "bad height grid for the gust tables");
  if (d->model != SIM_TURB_NONE) {
    for (int j = 0; j < 3; j++)
      if (!isfinite(d->intensity[j]) || !isfinite(d->scale_length_m[j]) || d->intensity[j] > 10.0)
        return sim_error_set(err, SIM_EINVAL, 0, "wind.turbulence",
                             "intensity and scale_length_m must be finite (intensity <= 10)");
    if (!isfinite(d->convection_m_s) || !(d->min_height_m > 0.0) || !isfinite(d->min_height_m))
      return sim_error_set(err, SIM_EINVAL, 0, "wind.turbulence",
                           "convection_m_s must be finite and min_height_m > 0 m");
    if ((int)d->normalisation < 0 || d->normalisation >= SIM_TURB_NORM_COUNT)
      return sim_error_set(err, SIM_EINVAL, 0, "wind.turbulence", "unknown normalisation");
    if (!(d->ramp_s >= 0.0) || !(d->ramp_s <= 1e6))
      return sim_error_set(err, SIM_EINVAL, 0, "wind.turbulence", "ramp_s must be in 0..1e6 s");
    if (d->model == SIM_TURB_VON_KARMAN && (d->bands < 1 || d->bands > 200))
      return sim_error_set(err, SIM_EINVAL, 0, "wind.turbulence", "bands must be in 1..200");
    if (d->model == SIM_TURB_VON_KARMAN && d->scale_length_m[0] <= 0.0 &&
        !(w->reference_height_m > 0.0))
      return sim_error_set(err, SIM_EINVAL, 0, "wind.turbulence",
                           "the eq 15 scale lengths need reference_height_m > 0 m");
    if (d->model == SIM_TURB_DRYDEN && (!(d->rms_m_s >= 0.0) || !isfinite(d->rms_m_s)))
      return sim_error_set(err, SIM_EINVAL, 0, "wind.turbulence", "rms_m_s must be >= 0 m/s");
  }
  if (w->n_gusts < 0 || w->n_gusts > SIM_WIND_MAX_GUSTS || (w->n_gusts > 0 && !w->gusts))
    return sim_error_set(err, SIM_EINVAL, 0, "wind.gusts", "0..%d gusts, array required",
                         SIM_WIND_MAX_GUSTS);
  for (int k = 0; k < w->n_gusts; k++) {
    const sim_gust_event_def *e = &w->gusts[k];
    char where[40];
    snprintf(where, sizeof where, "wind.gusts[%d]", k);
    if ((int)e->kind < 0 || e->kind >= SIM_GUST_KIND_COUNT)
      return sim_error_set(err, SIM_EINVAL, 0, where, "unknown gust type");
    if (!isfinite(e->t_start_s) || !isfinite(e->duration_s) || !isfinite(e->length_m) ||
        !isfinite(e->speed_m_s) || !isfinite(e->relative_direction_rad) ||
        !isfinite(e->vertical_m_s) || !isfinite(e->convection_m_s) || !isfinite(e->x_ref_m))
      return sim_error_set(err, SIM_EINVAL, 0, where, "every value must be finite");
    double c = e->convection_m_s < 0.0 ? w->speed_m_s : e->convection_m_s;
    if (e->kind == SIM_GUST_RAMP && !(e->duration_s > 0.0))
      return sim_error_set(err, SIM_EINVAL, 0, where, "a ramp needs duration_s > 0 s");
    if (e->kind == SIM_GUST_ONE_MINUS_COSINE && !(e->length_m > 0.0 && c > 0.0) &&
        !(e->duration_s > 0.0))
      return sim_error_set(err, SIM_EINVAL, 0, where,
                           "a 1-cosine gust needs length_m > 0 m with a convection speed > 0 "
                           "m/s, or duration_s > 0 s");
  }
  const sim_wind_series_def *s = &w->series;
  if (s->n != 0) {
    if (s->n < 2 || !s->t_s || !s->u_m_s)
      return sim_error_set(err, SIM_EINVAL, 0, "wind.series",
                           "a series needs at least 2 samples of t_s and u_m_s");
    if (!isfinite(s->convection_m_s) || !isfinite(s->x_ref_m))
      return sim_error_set(err, SIM_EINVAL, 0, "wind.series",
                           "convection_m_s and x_ref_m must be finite");
    for (int k = 0; k < s->n; k++) {
      if (!isfinite(s->t_s[k]) || !isfinite(s->u_m_s[k]) || (s->v_m_s && !isfinite(s->v_m_s[k])) ||
          (s->w_m_s && !isfinite(s->w_m_s[k])))
        return sim_error_set(err, SIM_EINVAL, 0, "wind.series", "sample %d is not finite", k);
      if (k > 0 && !(s->t_s[k] > s->t_s[k - 1]))
        return sim_error_set(err, SIM_EINVAL, 0, "wind.series",
                             "t_s must increase strictly (sample %d)", k);
    }
  }
  return 0;
}

/* carve aligned pieces out of one block (two passes: size, then place) */
typedef struct carve {
  char *base;
  size_t off;
} carve;

static void *take(carve *c, size_t bytes) {
  size_t off = (c->off + 63u) & ~(size_t)63u;
  c->off = off + bytes;
  return c->base ? c->base + off : NULL;
}

/* Level coordinate of height z: 0 .. K-1, geometric between lev_h0 and lev_h1. */
static double level_coord(int K, double h0, double h1, double z) {
  if (K <= 1) return 0.0;
  double h = z < h0 ? h0 : (z > h1 ? h1 : z);
  return (K - 1) * log(h / h0) / log(h1 / h0);
}

static double level_height(int K, double h0, double h1, int l) {
  if (K <= 1) return h0;
  return h0 * pow(h1 / h0, (double)l / (K - 1));
}

/* Normalised amplitudes a_i(z) of component comp. */
static void amplitudes(const sim_gust *g, int comp, double z, double *a) {
  const sim_turbulence_def *d = &g->wind.turbulence;
  for (int i = 0; i < g->n_lines[comp]; i++) {
    const gust_line *L = &g->lines[comp][i];
    a[i] = sqrt(g->type->line_amp2(d, &g->wind, comp, z, L->omega, L->lo, L->hi));
  }
}

/* Smallest K whose level interpolation keeps the rms relative amplitude error <= tol; lv
 * (3 (LEVEL_MAX + 1) nmax doubles, nmax the most lines of a component) then holds the
 * amplitudes of the chosen K levels, lv[(l 3 + j) nmax + i] (what the tables are filled from).
 * -1 if out of memory. */
static int choose_levels(const sim_gust *g, double h0, double h1, int nmax, double *lv,
                         double *err_out) {
  double *ex = malloc(sizeof(double) * (size_t)nmax * LEVEL_SAMPLES * 3);
  if (!ex) return -1;
  int span = h1 > h0 * 1.0001;
  for (int s = 0; s < LEVEL_SAMPLES; s++) {
    double z = span ? h0 * pow(h1 / h0, (s + 0.5) / LEVEL_SAMPLES) : h0;
    for (int j = 0; j < 3; j++)
      amplitudes(g, j, z, ex + ((size_t)s * 3 + j) * nmax);
  }
  int best = LEVEL_MAX;
  double best_err = INFINITY;
  for (int K = 1; K <= LEVEL_MAX; K++) {
    for (int l = 0; l < K; l++)
      for (int j = 0; j < 3; j++)
        amplitudes(g, j, level_height(K, h0, h1, l), lv + ((size_t)l * 3 + j) * nmax);
    double worst = 0.0;
    for (int s = 0; s < LEVEL_SAMPLES; s++) {
      double z = span ? h0 * pow(h1 / h0, (s + 0.5) / LEVEL_SAMPLES) : h0;
      double lam = level_coord(K, h0, h1, z);
      int l = (int)lam;
      if (l > K - 2) l = K - 2;
      if (l < 0) l = 0;
      double w = K > 1 ? lam - l : 0.0;
      for (int j = 0; j < 3; j++) {
        const double *e = ex + ((size_t)s * 3 + j) * nmax;
        const double *a0 = lv + ((size_t)l * 3 + j) * nmax;
        const double *a1 = K > 1 ? lv + ((size_t)(l + 1) * 3 + j) * nmax : a0;
        double num = 0.0, den = 0.0;
        for (int i = 0; i < g->n_lines[j]; i++) {
          double a = a0[i] + w * (a1[i] - a0[i]);
          num += (a - e[i]) * (a - e[i]);
          den += e[i] * e[i];
        }
        double r = den > 0.0 ? sqrt(num / den) : 0.0;
        if (r > worst) worst = r;
      }
    }
    best = K;
    best_err = worst;
    if (worst <= LEVEL_TOL || !span) break;
  }
  free(ex);
  *err_out = best_err;
  return best;
}

/* Four doubles as one value (GCC/Clang vector extension, as v4f below). */
typedef double v4d __attribute__((vector_size(32)));

/* cc[i] = cos(x_i) cp_i - sin(x_i) sp_i, x_i = x[i] a place on the unit circle cs (cos, sin of
 * 2 pi x / nc interleaved), for i < n; then x[i] advances by m[i] (mod nc, ncm = nc - 1): the
 * lines' cos(Omega xi_k + phi) at successive entries k. */
#if SIM_GUST_AVX2
/* Four lines at once (gathers from the circle), the same operations as circle(). */
__attribute__((target("avx2"))) static int circle_avx2(int n, int32_t *x, const int32_t *m,
                                                       const double *cp, const double *sp,
                                                       const double *cs, int32_t ncm, double *cc) {
  const __m128i mask = _mm_set1_epi32(ncm);
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    const __m128i xi = _mm_loadu_si128((const __m128i *)(x + i)), x2 = _mm_slli_epi32(xi, 1);
    const __m256d c = _mm256_i32gather_pd(cs, x2, 8), s = _mm256_i32gather_pd(cs + 1, x2, 8);
    _mm256_storeu_pd(cc + i, _mm256_sub_pd(_mm256_mul_pd(c, _mm256_loadu_pd(cp + i)),
                                           _mm256_mul_pd(s, _mm256_loadu_pd(sp + i))));
    _mm_storeu_si128(
        (__m128i *)(x + i),
        _mm_and_si128(_mm_add_epi32(xi, _mm_loadu_si128((const __m128i *)(m + i))), mask));
  }
  return i;
}
#endif

static inline void circle(int simd, int n, int32_t *restrict x, const int32_t *restrict m,
                          const double *restrict cp, const double *restrict sp,
                          const double *restrict cs, int32_t ncm, double *restrict cc) {
  int i = 0;
#if SIM_GUST_AVX2
  if (simd) i = circle_avx2(n, x, m, cp, sp, cs, ncm, cc);
#else
  (void)simd;
#endif
  for (; i < n; i++) {
    const double *u = cs + 2 * (size_t)x[i];
    cc[i] = u[0] * cp[i] - u[1] * sp[i];
    x[i] = (x[i] + m[i]) & ncm;
  }
}

/* Fills group gi's tables from the levels' amplitudes lv (as choose_levels leaves them) and
 * the unit circle cs (cos, sin of 2 pi k / nc, interleaved; nc a multiple of the group's n).
 * Entry by entry: per component, the group's lines' cos(Omega xi_k + phi) (their index m k
 * on the circle, rotated by the phase), then per level the sum of a c over the lines in line
 * order, accumulated in double from 0 and stored as 16-bit quanta (the group's scale), four
 * levels at once (twelve per pass over the lines): the same operations per value as line by
 * line over the whole table (what this replaced: 51 passes over a 2.9 MB accumulator for the
 * finest group), in one pass over the table. AVX2 where the CPU has it (element-wise IEEE
 * operations, no contraction: the same numbers). */
typedef int32_t v4i __attribute__((vector_size(16)));
/* Four table values t (normalised by sigma) in quanta of 1 / inv, rounded to the nearest
 * (ties to even: adding and taking away 1.5 2^52 rounds any |x| < 2^51 in IEEE double, no
 * branch); |t| <= the quantum's bound, so |x| <= 32767 (inv has a 1e-9 margin). */
static inline v4i quanta(v4d t, double inv) {
  const double big = 6755399441055744.0; /* 1.5 2^52 */
  return __builtin_convertvector(((t * inv) + big) - big, v4i);
}

/* Component j of block b's four levels (those below K) of an entry e (levels st apart). */
static inline void put_block(int16_t *e, size_t st, int b, int K, int j, v4i q) {
  for (int i = 0; i < 4 && 4 * b + i < K; i++)
    e[st * (size_t)(4 * b + i) + j] = (int16_t)q[i];
}

__attribute__((target_clones("avx2", "default"))) static int
fill_group(sim_gust *g, int gi, int nmax, const double *lv, const double *cs, int64_t nc) {
  gust_group *G = &g->grp[gi];
  const int K = g->n_lev, Kp = (K + 3) & ~3;
  const int64_t n = G->n, stride = nc / n;
  int nmx = g->n_lines[0] > g->n_lines[1] ? g->n_lines[0] : g->n_lines[1];
  if (g->n_lines[2] > nmx) nmx = g->n_lines[2];
  /* per component: the group's lines (step m on the circle, phase cos/sin), amplitudes
   * line-major */
  int32_t *m = malloc(sizeof(int32_t) * 6 * (size_t)(nmx + 1)), *x = m + 3 * (size_t)(nmx + 1);
  double *ph = malloc(sizeof(double) * 6 * (size_t)(nmx + 1)), *sp = ph + 3 * (size_t)(nmx + 1);
  double *restrict cc = malloc(sizeof(double) * (size_t)(nmx + 1));
  v4d *at = aligned_alloc(sizeof(v4d), sizeof(v4d) * 3 * (size_t)(nmx + 1) * (size_t)(Kp / 4));
  if (!m || !ph || !cc || !at) {
    free(m);
    free(ph);
    free(cc);
    free(at);
    return -1;
  }
  int ng[3];
  for (int j = 0; j < 3; j++) {
    ng[j] = 0;
    for (int i = 0; i < g->n_lines[j]; i++) {
      const gust_line *L = &g->lines[j][i];
      if (L->group != gi) continue;
      const size_t r = (size_t)j * (nmx + 1) + ng[j];
      m[r] = (int32_t)(llround(L->omega / G->q) * stride); /* omega: a multiple of q */
      x[r] = 0;
      ph[r] = cos(L->phase);
      sp[r] = sin(L->phase);
      for (int b = 0; b < Kp / 4; b++)
        for (int q = 0; q < 4; q++) {
          int l = 4 * b + q;
          at[r * (Kp / 4) + b][q] = l < K ? lv[((size_t)l * 3 + j) * nmax + i] : 0.0;
        }
      ng[j]++;
    }
  }
  const int nb = Kp / 4;
  /* the quantum of each component: the largest sum of the group's amplitudes over the
   * levels (no entry can exceed it, |cos| <= 1) over 32767 */
  double inv[3];
  for (int j = 0; j < 3; j++) {
    double bound = 0.0;
    for (int l = 0; l < K; l++) {
      double b = 0.0;
      for (int i = 0; i < ng[j]; i++)
        b += fabs(at[((size_t)j * (nmx + 1) + i) * nb + l / 4][l % 4]);
      if (b > bound) bound = b;
    }
    G->scale[j] = (float)(bound / 32767.0);
    inv[j] = G->scale[j] > 0.0f ? (1.0 - 1e-9) / (double)G->scale[j] : 0.0;
  }
  G->scale[3] = 0.0f;
  const size_t st = (size_t)G->stride;
  for (int64_t k = 0; k < n; k++) {
    int16_t *e = G->val + (size_t)k * 4; /* level l's at e + l st */
    for (int j = 0; j < 3; j++) {
      const size_t r0 = (size_t)j * (nmx + 1);
      circle(g->simd, ng[j], x + r0, m + r0, ph + r0, sp + r0, cs, (int32_t)(nc - 1), cc);
      const v4d *a = at + r0 * (size_t)nb;
      int b = 0;
      for (; b + 3 <= nb; b += 3) { /* three blocks of four levels per pass over the lines */
        v4d t0 = {0.0, 0.0, 0.0, 0.0}, t1 = t0, t2 = t0;
        for (int i = 0; i < ng[j]; i++) {
          const v4d *ai = a + (size_t)i * nb + b;
          t0 += ai[0] * cc[i];
          t1 += ai[1] * cc[i];
          t2 += ai[2] * cc[i];
        }
        put_block(e, st, b, K, j, quanta(t0, inv[j]));
        put_block(e, st, b + 1, K, j, quanta(t1, inv[j]));
        put_block(e, st, b + 2, K, j, quanta(t2, inv[j]));
      }
      for (; b < nb; b++) { /* the last one or two blocks */
        v4d t0 = {0.0, 0.0, 0.0, 0.0};
        for (int i = 0; i < ng[j]; i++)
          t0 += a[(size_t)i * nb + b] * cc[i];
        put_block(e, st, b, K, j, quanta(t0, inv[j]));
      }
    }
    for (int l = 0; l < K; l++)
      e[st * (size_t)l + 3] = 0;
  }
  for (int l = 0; l < K; l++) /* entry n: entry 0 again (the period) */
    memcpy(G->val + st * (size_t)l + 4 * (size_t)n, G->val + st * (size_t)l, 4 * sizeof(int16_t));
  free(m);
  free(ph);
  free(cc);
  free(at);
  return 0;
}

int sim_gust_create(const sim_wind_def *w, unsigned long long seed, const sim_gust_grid *grid,
                    sim_gust **out, sim_error *err) {
  *out = NULL;
  if (!sim_wind_has_perturbations(w)) return 0;
  int rc = validate(w, grid, err);
  if (rc) return rc;
  const sim_turbulence_def *td = &w->turbulence;
  const sim_turbulence_type *type = sim_turbulence_type_of(td->model);

  /* lines first (their number and wavenumbers size the tables) */
  int nl[3] = {0, 0, 0};
  gust_line *lines_tmp[3] = {NULL, NULL, NULL};
  double *om = NULL, *lo = NULL, *hi = NULL;
  gust_group grp[N_GROUPS];
  memset(grp, 0, sizeof grp);
  int n_lev = 1;
  if (type) {
    int n = type->n_lines(td);
    om = malloc(sizeof(double) * (size_t)n * 3);
    for (int j = 0; j < 3; j++)
      lines_tmp[j] = malloc(sizeof(gust_line) * (size_t)n);
    if (!om || !lines_tmp[0] || !lines_tmp[1] || !lines_tmp[2]) {
      free(om);
      for (int j = 0; j < 3; j++)
        free(lines_tmp[j]);
      return sim_error_set(err, SIM_ENOMEM, 0, "wind.turbulence", "out of memory");
    }
    lo = om + n;
    hi = om + 2 * n;
    for (int j = 0; j < 3; j++) {
      sim_rng rng;
      sim_rng_seed_stream(&rng, (uint64_t)seed, (uint64_t)j);
      type->lines(td, j, &rng, om, lo, hi);
      nl[j] = n;
      for (int i = 0; i < n; i++) {
        gust_line *L = &lines_tmp[j][i];
        L->omega = om[i];
        L->lo = lo[i];
        L->hi = hi[i];
        L->phase = 2.0 * SIM_PI * sim_rng_uniform(&rng); /* step 3 */
        L->group = 0;
        while (L->group < N_GROUPS - 1 && om[i] >= group_edge[L->group])
          L->group++;
      }
    }
    free(om);
    /* group geometry: spacing from the shortest line, period from the narrowest band */
    for (int gi = 0; gi < N_GROUPS; gi++) {
      double om_max = 0.0, width_min = INFINITY;
      for (int j = 0; j < 3; j++)
        for (int i = 0; i < nl[j]; i++) {
          const gust_line *L = &lines_tmp[j][i];
          if (L->group != gi) continue;
          if (L->omega > om_max) om_max = L->omega;
          if (L->hi - L->lo < width_min) width_min = L->hi - L->lo;
        }
      if (!(om_max > 0.0)) continue;
      double dxi = TABLE_RES / om_max, period = 2.0 * SIM_PI * TABLE_QUANT / width_min;
      int64_t n_e = 1;
      while ((double)n_e * dxi < period && n_e < TABLE_MAX)
        n_e <<= 1;
      /* a power of two just above the need would double the table for a few per cent: the
       * one below, the spacing and the period sharing the shortfall (each by at most
       * sqrt(TABLE_SLACK)) */
      if (n_e > 1 && period <= TABLE_SLACK * (double)(n_e / 2) * dxi) {
        n_e /= 2;
        double r = sqrt(period / ((double)n_e * dxi));
        dxi *= r;
        period /= r;
      }
      grp[gi].n = (int)n_e;
      grp[gi].mask = n_e - 1;
      if ((double)n_e * dxi >= period) dxi = period / (double)n_e; /* finer, exact period */
      grp[gi].dxi = dxi;
      grp[gi].inv_dxi = 1.0 / dxi;
      grp[gi].q = 2.0 * SIM_PI / ((double)n_e * dxi);
    }
    /* quantise the wavenumbers to their group's quantum, inside their band if possible */
    for (int j = 0; j < 3; j++)
      for (int i = 0; i < nl[j]; i++) {
        gust_line *L = &lines_tmp[j][i];
        double q = grp[L->group].q;
        double m = nearbyint(L->omega / q);
        if (m * q < L->lo) m = ceil(L->lo / q);
        if (m * q > L->hi) m = floor(L->hi / q);
        if (m * q < L->lo || m * q > L->hi) m = nearbyint(L->omega / q);
        if (m < 1.0) m = 1.0;
        L->omega = m * q;
      }
  }

  /* size and place the block */
  int n_events = w->n_gusts, ns = w->series.n;
  carve c = {NULL, 0};
  sim_gust *g = NULL;
  for (int pass = 0; pass < 2; pass++) {
    c.off = 0;
    g = take(&c, sizeof(sim_gust));
    gust_line *lp[3];
    for (int j = 0; j < 3; j++)
      lp[j] = take(&c, sizeof(gust_line) * (size_t)(nl[j] ? nl[j] : 1));
    double *rows = take(&c, sizeof(double) * ROW * (size_t)grid->n);
    gust_event *ev = take(&c, sizeof(gust_event) * (size_t)(n_events ? n_events : 1));
    double *ser = take(&c, sizeof(double) * 4 * (size_t)(ns ? ns : 1));
    if (pass == 0) {
      c.base = calloc(1, c.off + 64);
      if (!c.base) {
        for (int j = 0; j < 3; j++)
          free(lines_tmp[j]);
        return sim_error_set(err, SIM_ENOMEM, 0, "wind", "out of memory");
      }
      continue;
    }
    for (int j = 0; j < 3; j++)
      g->lines[j] = lp[j];
    g->rows = rows;
    g->events = ev;
    g->st = ser;
    g->su = ser + ns;
    g->sv = ser + 2 * ns;
    g->sw = ser + 3 * ns;
  }
  g->wind = *w;
  g->wind.gusts = NULL;
  g->wind.n_gusts = 0;
  memset(&g->wind.series, 0, sizeof g->wind.series);
  g->type = type;
  g->dir[0] = cos(w->direction_rad);
  g->dir[1] = sin(w->direction_rad);
  g->conv_fixed = td->convection_m_s;
  g->ramp_s = type ? td->ramp_s : 0.0;
#if SIM_GUST_AVX2
  g->simd = __builtin_cpu_supports("avx2") ? 1 : 0;
#endif
  for (int j = 0; j < 3; j++) {
    g->n_lines[j] = nl[j];
    if (nl[j]) memcpy(g->lines[j], lines_tmp[j], sizeof(gust_line) * (size_t)nl[j]);
    free(lines_tmp[j]);
  }

  /* levels and tables (each group's tables are their own allocations, owned here) */
  g->lev_h0 = td->min_height_m;
  g->lev_h1 = grid->z0_m + (grid->n - 1) * grid->dz_m;
  if (g->lev_h1 < g->lev_h0) g->lev_h1 = g->lev_h0;
  g->n_lev = 1;
  if (type) {
    int nmax = nl[0] > nl[1] ? nl[0] : nl[1];
    if (nl[2] > nmax) nmax = nl[2];
    double *lv = malloc(sizeof(double) * (size_t)nmax * (LEVEL_MAX + 1) * 3);
    n_lev = lv ? choose_levels(g, g->lev_h0, g->lev_h1, nmax, lv, &g->level_error) : -1;
    if (n_lev < 1) {
      free(lv);
      sim_gust_free(g);
      return sim_error_set(err, SIM_ENOMEM, 0, "wind.turbulence", "out of memory");
    }
    g->n_lev = n_lev;
    for (int gi = 0; gi < N_GROUPS; gi++) {
      if (!grp[gi].n) continue;
      g->grp[g->n_groups] = grp[gi];
      /* lines keep the index of their compacted group */
      for (int j = 0; j < 3; j++)
        for (int i = 0; i < nl[j]; i++)
          if (g->lines[j][i].group == gi) g->lines[j][i].group = g->n_groups;
      g->n_groups++;
    }
    /* one unit circle for every group: cos, sin of 2 pi k / nc at the largest group's size
     * (the smaller groups' entries are every (nc / n)th, the same numbers: powers of two) */
    int64_t nc = 1;
    for (int gi = 0; gi < g->n_groups; gi++)
      if (g->grp[gi].n > nc) nc = g->grp[gi].n;
    double *cs = malloc(sizeof(double) * 2 * (size_t)nc);
    for (int64_t k = 0; cs && k < nc; k++) {
      double th = 2.0 * SIM_PI * (double)k / (double)nc;
      cs[2 * k] = cos(th);
      cs[2 * k + 1] = sin(th);
    }
    int bad = !cs;
    for (int gi = 0; !bad && gi < g->n_groups; gi++) {
      gust_group *G = &g->grp[gi];
      G->stride = (int32_t)(4 * ((int64_t)G->n + 1));
      size_t bytes = sizeof(int16_t) * (size_t)G->stride * (size_t)n_lev;
      G->val = malloc(bytes);
      bad = !G->val || !is_pow2_ok(G->n) || fill_group(g, gi, nmax, lv, cs, nc);
      g->table_bytes += bytes;
    }
    free(cs);
    free(lv);
    if (bad) {
      sim_gust_free(g);
      return sim_error_set(err, SIM_ENOMEM, 0, "wind.turbulence", "out of memory");
    }
  }

  /* height rows: sigma_j, convection speed, level coordinate, profile shape */
  g->nz = grid->n;
  g->z0 = grid->z0_m;
  g->inv_dz = 1.0 / grid->dz_m;
  g->smax = grid->n - 1.000001;
  for (int r = 0; r < grid->n; r++) {
    double z = grid->z0_m + r * grid->dz_m, u = sim_wind_mean_speed(w, z);
    double *row = g->rows + ROW * (size_t)r;
    for (int j = 0; j < 3; j++)
      row[R_SU + j] = type ? type->sigma(td, w, j, z, u) : 0.0;
    row[R_C] = td->convection_m_s >= 0.0 ? td->convection_m_s : u;
    row[R_LAM] = level_coord(g->n_lev, g->lev_h0, g->lev_h1, z);
    row[R_SHAPE] = sim_wind_profile_shape(w, z);
  }
  for (int r = 0; r < grid->n; r++) { /* the differences to the next row (0 for the last) */
    double *row = g->rows + ROW * (size_t)r;
    for (int x = R_SU; x <= R_SHAPE; x++)
      row[R_D + x] = r + 1 < grid->n ? row[ROW + x] - row[x] : 0.0;
  }

  /* wind time step of the cached path (docs/model.md 13.7): the rms error of linear
   * interpolation in time, over the gust's rms, is at most WINDOW_TOL at every height and
   * for every component, and no line turns by more than WINDOW_TURN_MAX in one step */
  if (g->n_groups) {
    double om_max = 0.0, c_max = 0.0, worst = 0.0;
    for (int j = 0; j < 3; j++)
      for (int i = 0; i < g->n_lines[j]; i++)
        om_max = fmax(om_max, g->lines[j][i].omega);
    for (int r = 0; r < g->nz; r++)
      c_max = fmax(c_max, g->rows[ROW * (size_t)r + R_C]);
    for (int h = 0; h < WINDOW_HEIGHTS; h++) {
      double z = g->lev_h1 > g->lev_h0 * 1.0001
                     ? g->lev_h0 * pow(g->lev_h1 / g->lev_h0, (double)h / (WINDOW_HEIGHTS - 1))
                     : g->lev_h0;
      double u = sim_wind_mean_speed(w, z), cz = td->convection_m_s >= 0.0 ? td->convection_m_s : u;
      for (int j = 0; j < 3; j++) {
        double s2 = 0.0, s4 = 0.0;
        for (int i = 0; i < g->n_lines[j]; i++) {
          const gust_line *L = &g->lines[j][i];
          double a2 = type->line_amp2(td, w, j, z, L->omega, L->lo, L->hi);
          double om2 = L->omega * L->omega;
          s2 += a2;
          s4 += a2 * om2 * om2;
        }
        /* a line A cos(phi + theta s) on s in [0, 1], theta = Omega c dt_w, linearly
         * interpolated: rms error A theta^2 / sqrt(240) against its rms A / sqrt(2) */
        if (s2 > 0.0) worst = fmax(worst, cz * cz * sqrt(s4 / (120.0 * s2)));
      }
    }
    double dtw = worst > 0.0 ? sqrt(WINDOW_TOL / worst) : WIND_DT_MAX;
    if (c_max > 0.0 && dtw * om_max * c_max > WINDOW_TURN_MAX)
      dtw = WINDOW_TURN_MAX / (om_max * c_max);
    g->dtw = dtw < WIND_DT_MIN ? WIND_DT_MIN : (dtw > WIND_DT_MAX ? WIND_DT_MAX : dtw);
    g->inv_dtw = 1.0 / g->dtw;
  }

  /* deterministic gusts */
  g->n_events = n_events;
  for (int k = 0; k < n_events; k++) {
    const sim_gust_event_def *e = &w->gusts[k];
    gust_event *ge = &g->events[k];
    double cspeed = e->convection_m_s < 0.0 ? w->speed_m_s : e->convection_m_s;
    ge->kind = e->kind;
    ge->t0 = e->t_start_s;
    ge->T = e->duration_s;
    if (e->kind == SIM_GUST_ONE_MINUS_COSINE && e->length_m > 0.0 && cspeed > 0.0)
      ge->T = e->length_m / cspeed;
    ge->inv_T = ge->T > 0.0 ? 1.0 / ge->T : 0.0;
    double a = w->direction_rad + e->relative_direction_rad;
    ge->amp[0] = e->speed_m_s * cos(a);
    ge->amp[1] = e->speed_m_s * sin(a);
    ge->amp[2] = e->vertical_m_s;
    ge->inv_c = cspeed > 0.0 ? 1.0 / cspeed : 0.0;
    ge->x_ref = e->x_ref_m;
    ge->follow = e->follow_profile != 0;
  }

  /* series */
  g->ns = ns;
  if (ns) {
    const sim_wind_series_def *s = &w->series;
    for (int k = 0; k < ns; k++) {
      g->st[k] = s->t_s[k];
      g->su[k] = s->u_m_s[k];
      g->sv[k] = s->v_m_s ? s->v_m_s[k] : 0.0;
      g->sw[k] = s->w_m_s ? s->w_m_s[k] : 0.0;
    }
    double dt = (g->st[ns - 1] - g->st[0]) / (ns - 1);
    int uniform = 1;
    for (int k = 0; k < ns && uniform; k++)
      if (fabs(g->st[k] - (g->st[0] + k * dt)) > 1e-9 * (fabs(g->st[k]) + dt)) uniform = 0;
    g->s_dt = uniform ? dt : 0.0;
    g->s_inv_dt = uniform ? 1.0 / dt : 0.0;
    double cspeed = s->convection_m_s < 0.0 ? w->speed_m_s : s->convection_m_s;
    g->s_inv_c = cspeed > 0.0 ? 1.0 / cspeed : 0.0;
    g->s_xref = s->x_ref_m;
    g->s_follow = s->follow_profile != 0;
  }
  *out = g;
  return 0;
}

void sim_gust_free(sim_gust *g) {
  if (!g) return;
  for (int i = 0; i < N_GROUPS; i++)
    free(g->grp[i].val);
  free(g);
}

/* ---- evaluation ---- */

static inline double event_shape(const gust_event *e, double tau) {
  if (tau < 0.0) return 0.0;
  switch (e->kind) {
  case SIM_GUST_STEP:
    return 1.0;
  case SIM_GUST_RAMP:
    return tau >= e->T ? 1.0 : tau * e->inv_T;
  case SIM_GUST_ONE_MINUS_COSINE:
    return tau > e->T ? 0.0 : 0.5 * (1.0 - cos(2.0 * SIM_PI * tau * e->inv_T));
  case SIM_GUST_KIND_COUNT:
    break;
  }
  return 0.0;
}

/* Series value (wind frame) at time ts. */
static void series_at(const sim_gust *g, double ts, double v[3]) {
  int n = g->ns, k;
  double w;
  if (ts <= g->st[0]) {
    k = 0;
    w = 0.0;
  } else if (ts >= g->st[n - 1]) {
    k = n - 2;
    w = 1.0;
  } else {
    if (g->s_dt > 0.0) {
      k = (int)((ts - g->st[0]) * g->s_inv_dt);
      if (k > n - 2) k = n - 2;
    } else {
      int a = 0, b = n - 1; /* st[a] <= ts < st[b] */
      while (b - a > 1) {
        int mid = (a + b) / 2;
        if (g->st[mid] <= ts)
          a = mid;
        else
          b = mid;
      }
      k = a;
    }
    w = (ts - g->st[k]) / (g->st[k + 1] - g->st[k]);
  }
  v[0] = g->su[k] + w * (g->su[k + 1] - g->su[k]);
  v[1] = g->sv[k] + w * (g->sv[k + 1] - g->sv[k]);
  v[2] = g->sw[k] + w * (g->sw[k + 1] - g->sw[k]);
}

/* Deterministic part at a point (inertial, added to out). */
static void deterministic(const sim_gust *g, double t, double xp, double shape, double out[3]) {
  for (int k = 0; k < g->n_events; k++) {
    const gust_event *e = &g->events[k];
    double tau = t - e->t0 - (xp - e->x_ref) * e->inv_c;
    double s = event_shape(e, tau);
    if (s == 0.0) continue;
    if (e->follow) s *= shape;
    out[0] += s * e->amp[0];
    out[1] += s * e->amp[1];
    out[2] += s * e->amp[2];
  }
  if (g->ns) {
    double v[3];
    series_at(g, t - (xp - g->s_xref) * g->s_inv_c, v);
    double f = g->s_follow ? shape : 1.0;
    out[0] += f * (v[0] * g->dir[0] - v[1] * g->dir[1]);
    out[1] += f * (v[0] * g->dir[1] + v[1] * g->dir[0]);
    out[2] += f * v[2];
  }
}

/* What the table path needs of a point besides the time: its along-wind coordinate, the
 * height row's convection speed and sigmas, and its amplitude level (index and weight). */
typedef struct gust_point {
  double xp;         /* along-wind coordinate x' (m) */
  double c;          /* convection speed at the point's height (m/s) */
  double su, sv, sw; /* sigma of u, v, w at the point's height (m/s) */
  double shape;      /* mean-wind profile shape at the height (-) */
  int l;             /* amplitude level (lower of the pair) */
  float wl;          /* weight of the upper level */
} gust_point;

/* The height row below z (its values and the differences to the next row: the same numbers
 * as r1 - r0) and the weight of the next, z clamped to the table. */
__attribute__((always_inline)) static inline const double *height_row(const sim_gust *g, double z,
                                                                      double *w) {
  double s = (z - g->z0) * g->inv_dz;
  if (!(s > 0.0)) s = 0.0; /* also catches NaN */
  if (s > g->smax) s = g->smax;
  int i = (int)s;
  *w = s - i;
  return g->rows + ROW * (size_t)i;
}

/* No turbulence at the point: sigma 0 for u, v and w (the ground). */
static inline int no_turbulence(const gust_point *q) {
  return q->su == 0.0 && q->sv == 0.0 && q->sw == 0.0;
}

__attribute__((always_inline)) static inline void point_at(const sim_gust *g, const double *p,
                                                           gust_point *q) {
  double w;
  const double *r = height_row(g, p[2], &w);
  q->xp = p[0] * g->dir[0] + p[1] * g->dir[1];
  q->c = r[R_C] + w * r[R_D + R_C];
  q->su = r[R_SU] + w * r[R_D + R_SU];
  q->sv = r[R_SV] + w * r[R_D + R_SV];
  q->sw = r[R_SW] + w * r[R_D + R_SW];
  q->shape = r[R_SHAPE] + w * r[R_D + R_SHAPE];
  const int K = g->n_lev;
  q->l = 0;
  q->wl = 0.0f;
  if (K > 1) {
    double lam = r[R_LAM] + w * r[R_D + R_LAM];
    int l = (int)lam;
    if (l > K - 2) l = K - 2;
    q->l = l;
    q->wl = (float)(lam - l);
  }
}

/* Four floats as one value (GCC/Clang vector extension: SSE on x86-64, NEON on arm64,
 * scalar code elsewhere); the tables' entries are (u, v, w, 0). Element-wise arithmetic
 * in the same order as the scalar loops it replaces, so the results are the same. */
typedef float v4f __attribute__((vector_size(16)));
static inline v4f v4f_load(const float *p) {
  v4f v;
  memcpy(&v, p, sizeof v);
  return v;
}
/* A table entry's four quanta as floats (exact). */
static inline v4f v4f_q(const int16_t *p) {
  v4f v = {(float)p[0], (float)p[1], (float)p[2], (float)p[3]};
  return v;
}

/* Turbulence at a set-up point at time t, inertial (m/s), the table path. 4 floats per
 * entry (u, v, w, 0) so the interpolation runs on whole vectors. */
__attribute__((always_inline)) static inline void field_at_r(const sim_gust *g, const gust_point *q,
                                                             double t, double ramp, double out[3]) {
  double gu = 0.0, gv = 0.0, gw = 0.0;
  const int ng = g->n_groups;
  if (ng) {
    double xi = q->xp - q->c * t;
    const int K = g->n_lev;
    const int l = q->l;
    const float wl = q->wl;
    v4f acc = {0.0f, 0.0f, 0.0f, 0.0f};
    for (int k = 0; k < ng; k++) {
      const gust_group *G = &g->grp[k];
      double sx = xi * G->inv_dxi, fl = floor(sx); /* one instruction in the AVX2 clones */
      int64_t kk = (int64_t)fl;
      float f = (float)(sx - fl);
      const int16_t *a0 = G->val + (size_t)G->stride * (size_t)l + 4 * (size_t)(kk & G->mask);
      v4f x0 = v4f_q(a0), x1 = v4f_q(a0 + 4); /* entries kk and kk + 1 */
      v4f v = x0 + f * (x1 - x0);
      if (K > 1) {
        v4f y0 = v4f_q(a0 + G->stride), y1 = v4f_q(a0 + G->stride + 4); /* level l + 1 */
        v += wl * (y0 + f * (y1 - y0) - v);
      }
      acc += v * v4f_load(G->scale);
    }
    gu = ramp * acc[0] * q->su;
    gv = ramp * acc[1] * q->sv;
    gw = ramp * acc[2] * q->sw;
  }
  const double dx = g->dir[0], dy = g->dir[1];
  out[0] = gu * dx - gv * dy;
  out[1] = gu * dy + gv * dx;
  out[2] = gw;
}

/* The same with the ramp-in factor at t computed here. */
__attribute__((always_inline)) static inline void field_at(const sim_gust *g, const gust_point *q,
                                                           double t, double out[3]) {
  field_at_r(g, q, t, t < g->ramp_s ? sim_turbulence_ramp(&g->wind.turbulence, t) : 1.0, out);
}

__attribute__((always_inline)) static inline void perturbation(const sim_gust *g, double t,
                                                               const double *p, double out[3]) {
  gust_point q;
  point_at(g, p, &q);
  field_at(g, &q, t, out);
  if (g->n_events || g->ns) deterministic(g, t, q.xp, q.shape, out);
}

void sim_gust_add(const sim_gust *g, double t, int n, const double *pos, double *air) {
  for (int k = 0; k < n; k++) {
    double v[3];
    perturbation(g, t, pos + 3 * k, v);
    air[3 * k] += v[0];
    air[3 * k + 1] += v[1];
    air[3 * k + 2] += v[2];
  }
}

int sim_gust_calm_at(const sim_gust *g, const double pos[3]) {
  if (g->n_events || g->ns) return 0;
  gust_point q;
  point_at(g, pos, &q);
  return no_turbulence(&q);
}

void sim_gust_eval(const sim_gust *g, double t, const double pos[3], double out[3]) {
  perturbation(g, t, pos, out);
}

/* ---- the cached path: turbulence on a wind time step, per run ---- */

size_t sim_gust_cache_size(const sim_gust *g, int n_nodes) {
  if (!g || !g->n_groups || n_nodes < 1) return 0;
  return CACHE_HEAD + CACHE_NODE * (size_t)n_nodes; /* head, then 5 arrays of 3n */
}

void sim_gust_cache_reset(double *cache) {
  if (cache) cache[0] = NAN; /* no wind step cached */
}

void sim_gust_cache_set_step(const sim_gust *g, double *cache, double dt) {
  if (!cache || !g || !g->n_groups) return;
  /* dt_w, or two steps when they are longer (see sim/gust.h) */
  double win = dt > 0.5 * g->dtw ? 2.0 * dt : g->dtw;
  if (win != (cache[1] > 0.0 ? cache[1] : g->dtw)) cache[0] = NAN; /* a new window: refill */
  cache[1] = win;
}

int sim_gust_set_simd(sim_gust *g, int on) {
#if SIM_GUST_AVX2
  g->simd = on && __builtin_cpu_supports("avx2") ? 1 : 0;
#else
  (void)on;
  g->simd = 0;
#endif
  return g->simd;
}

double sim_gust_wind_dt(const sim_gust *g) {
  return g && g->n_groups ? g->dtw : 0.0;
}

/* val[i] += a[i] + w b[i]: the per-call part, over contiguous arrays (vectorised; AVX2
 * where the CPU has it, as sim/system.c's kernels). */
__attribute__((target_clones("avx2", "default"))) static void add_line(double *restrict air,
                                                                       const double *restrict a,
                                                                       const double *restrict b,
                                                                       double w, size_t n) {
  for (size_t i = 0; i < n; i++)
    air[i] += a[i] + w * b[i];
}

#if SIM_GUST_AVX2
/* Eight table quanta (two entries of four) as floats (exact). */
__attribute__((target("avx2"))) static inline __m256 q8(__m128i x) {
  return _mm256_cvtepi32_ps(_mm256_cvtepi16_epi32(x));
}

/* point_at + field_at_r (+ the ground's zero) for the four points p[0..11] at time t (ramp r)
 * into e[0..11], with AVX2: the height, the rows, the level, xi and each group's entry and
 * weight four nodes at once (the same IEEE operations in the same order: the same numbers as
 * the per-node code), the table reads and their blend per node. Returns 0 (and writes nothing)
 * if an entry index is out of the 32-bit range or NaN (the per-node code then takes them). */
__attribute__((target("avx2"))) static int fill4_avx2(const sim_gust *g, const double *p, double t,
                                                      double r, double *e) {
  const __m256d zero = _mm256_setzero_pd();
  /* x, y, z of the four nodes from their 12 interleaved doubles: three loads, blends and
   * lane permutations (cheaper than gathers) */
  const __m256d pa = _mm256_loadu_pd(p), pb = _mm256_loadu_pd(p + 4), pc = _mm256_loadu_pd(p + 8);
  const __m256d x = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(pa, pb, 4), pc, 2), 0x6c),
                y = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(pa, pb, 9), pc, 4), 0xb1),
                z = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(pa, pb, 2), pc, 9), 0xc6);
  __m256d s = _mm256_mul_pd(_mm256_sub_pd(z, _mm256_set1_pd(g->z0)), _mm256_set1_pd(g->inv_dz));
  s = _mm256_and_pd(_mm256_cmp_pd(s, zero, _CMP_GT_OQ), s); /* !(s > 0): 0, NaN too */
  const __m256d smax = _mm256_set1_pd(g->smax);
  s = _mm256_blendv_pd(s, smax, _mm256_cmp_pd(s, smax, _CMP_GT_OQ));
  const __m128i ri = _mm256_cvttpd_epi32(s);
  const __m256d w = _mm256_sub_pd(s, _mm256_cvtepi32_pd(ri));
  /* the rows: (su, sv, sw, c) and their differences per node, transposed to one vector per
   * value (loads and shuffles, cheaper than gathers), and lam */
  _Static_assert(R_SU == 0 && R_SV == 1 && R_SW == 2 && R_C == 3 && R_LAM == 4 && R_D == 8,
                 "the row layout the loads assume");
  int rix[4];
  _mm_storeu_si128((__m128i *)rix, ri);
  const double *r0 = g->rows + ROW * (size_t)rix[0], *r1 = g->rows + ROW * (size_t)rix[1],
               *r2 = g->rows + ROW * (size_t)rix[2], *r3 = g->rows + ROW * (size_t)rix[3];
  __m256d su, sv, sw, c;
  {
    const __m256d a0 = _mm256_loadu_pd(r0), a1 = _mm256_loadu_pd(r1), a2 = _mm256_loadu_pd(r2),
                  a3 = _mm256_loadu_pd(r3);
    const __m256d d0 = _mm256_loadu_pd(r0 + R_D), d1 = _mm256_loadu_pd(r1 + R_D),
                  d2 = _mm256_loadu_pd(r2 + R_D), d3 = _mm256_loadu_pd(r3 + R_D);
    const __m256d t0 = _mm256_unpacklo_pd(a0, a1), t1 = _mm256_unpackhi_pd(a0, a1),
                  t2 = _mm256_unpacklo_pd(a2, a3), t3 = _mm256_unpackhi_pd(a2, a3);
    const __m256d u0 = _mm256_unpacklo_pd(d0, d1), u1 = _mm256_unpackhi_pd(d0, d1),
                  u2 = _mm256_unpacklo_pd(d2, d3), u3 = _mm256_unpackhi_pd(d2, d3);
    su = _mm256_add_pd(_mm256_permute2f128_pd(t0, t2, 0x20),
                       _mm256_mul_pd(w, _mm256_permute2f128_pd(u0, u2, 0x20)));
    sv = _mm256_add_pd(_mm256_permute2f128_pd(t1, t3, 0x20),
                       _mm256_mul_pd(w, _mm256_permute2f128_pd(u1, u3, 0x20)));
    sw = _mm256_add_pd(_mm256_permute2f128_pd(t0, t2, 0x31),
                       _mm256_mul_pd(w, _mm256_permute2f128_pd(u0, u2, 0x31)));
    c = _mm256_add_pd(_mm256_permute2f128_pd(t1, t3, 0x31),
                      _mm256_mul_pd(w, _mm256_permute2f128_pd(u1, u3, 0x31)));
  }
  const __m256d xp = _mm256_add_pd(_mm256_mul_pd(x, _mm256_set1_pd(g->dir[0])),
                                   _mm256_mul_pd(y, _mm256_set1_pd(g->dir[1])));
  const int K = g->n_lev;
  __m128i lv = _mm_setzero_si128();
  __m128 wl = _mm_setzero_ps();
  if (K > 1) {
    const __m256d lam0 = _mm256_set_pd(r3[R_LAM], r2[R_LAM], r1[R_LAM], r0[R_LAM]);
    const __m256d dlam =
        _mm256_set_pd(r3[R_D + R_LAM], r2[R_D + R_LAM], r1[R_D + R_LAM], r0[R_D + R_LAM]);
    const __m256d lam = _mm256_add_pd(lam0, _mm256_mul_pd(w, dlam));
    lv = _mm_min_epi32(_mm256_cvttpd_epi32(lam), _mm_set1_epi32(K - 2));
    wl = _mm256_cvtpd_ps(_mm256_sub_pd(lam, _mm256_cvtepi32_pd(lv)));
  }
  const __m256d xi = _mm256_sub_pd(xp, _mm256_mul_pd(c, _mm256_set1_pd(t)));
  const int ng = g->n_groups;
  int o0[N_GROUPS][4];
  float f[N_GROUPS][4];
  for (int k = 0; k < ng; k++) {
    const gust_group *G = &g->grp[k];
    const __m256d sx = _mm256_mul_pd(xi, _mm256_set1_pd(G->inv_dxi));
    const __m256d fl = _mm256_round_pd(sx, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
    const __m256d big = _mm256_cmp_pd(_mm256_andnot_pd(_mm256_set1_pd(-0.0), fl),
                                      _mm256_set1_pd(2147483000.0), _CMP_NLT_UQ);
    if (_mm256_movemask_pd(big)) return 0;
    const __m128i kk = _mm256_cvttpd_epi32(fl), mask = _mm_set1_epi32((int)G->mask);
    _mm_storeu_ps(f[k], _mm256_cvtpd_ps(_mm256_sub_pd(sx, fl)));
    const __m128i i0 = _mm_and_si128(kk, mask);
    _mm_storeu_si128((__m128i *)o0[k], _mm_add_epi32(_mm_mullo_epi32(lv, _mm_set1_epi32(G->stride)),
                                                     _mm_slli_epi32(i0, 2)));
  }
  float wls[4];
  _mm_storeu_ps(wls, wl);
  __m128 acc[4];
  for (int j = 0; j < 4; j += 2) { /* the reads and blends (field_at_r), two nodes per vector */
    __m256 a = _mm256_setzero_ps();
    const __m256 wlj = _mm256_set_m128(_mm_set1_ps(wls[j + 1]), _mm_set1_ps(wls[j]));
    for (int k = 0; k < ng; k++) {
      const int16_t *val = g->grp[k].val;
      const int16_t *v0 = val + o0[k][j], *u0 = val + o0[k][j + 1];
      const __m256 fk = _mm256_set_m128(_mm_set1_ps(f[k][j + 1]), _mm_set1_ps(f[k][j]));
      /* 16 bytes per node and level: entries kk and kk + 1 */
      const __m128i a0 = _mm_loadu_si128((const __m128i *)v0),
                    b0 = _mm_loadu_si128((const __m128i *)u0);
      const __m256 x0 = q8(_mm_unpacklo_epi64(a0, b0)), x1 = q8(_mm_unpackhi_epi64(a0, b0));
      __m256 v = _mm256_add_ps(x0, _mm256_mul_ps(fk, _mm256_sub_ps(x1, x0)));
      if (K > 1) { /* level l + 1 */
        const int32_t st = g->grp[k].stride;
        const __m128i a1 = _mm_loadu_si128((const __m128i *)(v0 + st)),
                      b1 = _mm_loadu_si128((const __m128i *)(u0 + st));
        const __m256 y0 = q8(_mm_unpacklo_epi64(a1, b1)), y1 = q8(_mm_unpackhi_epi64(a1, b1));
        const __m256 yv = _mm256_add_ps(y0, _mm256_mul_ps(fk, _mm256_sub_ps(y1, y0)));
        v = _mm256_add_ps(v, _mm256_mul_ps(wlj, _mm256_sub_ps(yv, v)));
      }
      const __m128 sc = _mm_loadu_ps(g->grp[k].scale);
      a = _mm256_add_ps(a, _mm256_mul_ps(v, _mm256_set_m128(sc, sc)));
    }
    acc[j] = _mm256_castps256_ps128(a);
    acc[j + 1] = _mm256_extractf128_ps(a, 1);
  }
  _MM_TRANSPOSE4_PS(acc[0], acc[1], acc[2], acc[3]); /* u, v, w (and 0) of the four nodes */
  const __m256d rr = _mm256_set1_pd(r);
  const __m256d gu = _mm256_mul_pd(_mm256_mul_pd(rr, _mm256_cvtps_pd(acc[0])), su);
  const __m256d gv = _mm256_mul_pd(_mm256_mul_pd(rr, _mm256_cvtps_pd(acc[1])), sv);
  const __m256d gw = _mm256_mul_pd(_mm256_mul_pd(rr, _mm256_cvtps_pd(acc[2])), sw);
  const __m256d dx = _mm256_set1_pd(g->dir[0]), dy = _mm256_set1_pd(g->dir[1]);
  /* the ground (sigma 0 for u, v and w): 0 */
  const __m256d air = _mm256_or_pd(
      _mm256_or_pd(_mm256_cmp_pd(su, zero, _CMP_NEQ_UQ), _mm256_cmp_pd(sv, zero, _CMP_NEQ_UQ)),
      _mm256_cmp_pd(sw, zero, _CMP_NEQ_UQ));
  double o[3][4];
  _mm256_storeu_pd(o[0],
                   _mm256_and_pd(air, _mm256_sub_pd(_mm256_mul_pd(gu, dx), _mm256_mul_pd(gv, dy))));
  _mm256_storeu_pd(o[1],
                   _mm256_and_pd(air, _mm256_add_pd(_mm256_mul_pd(gu, dy), _mm256_mul_pd(gv, dx))));
  _mm256_storeu_pd(o[2], _mm256_and_pd(air, gw));
  for (int j = 0; j < 4; j++) {
    e[3 * j] = o[0][j];
    e[3 * j + 1] = o[1][j];
    e[3 * j + 2] = o[2][j];
  }
  return 1;
}
#endif

/* A window change: per coordinate over contiguous arrays (vectorised), the velocity since the
 * last change ((pos - last) inv_el, 0 when !next), the predicted point pa = pos + v (t1 - t),
 * last = pos and the line's start (the previous end value, or the field at the node at t0
 * when !next); then per node the line's end, the field at t1 at pa: one height look-up and
 * one table evaluation per node (none where sigma is 0: the ground); then the slopes. AVX2
 * where the CPU has it (VEX encoding, one-instruction floor): the same IEEE operations in
 * the same order, no contraction (-std=c11), so the same numbers as the default clone. */
__attribute__((target_clones("avx2", "default"))) static void
window_fill(const sim_gust *g, int n, const double *restrict pos, double *restrict last,
            double inv_el, int next, double t, double t0, double t1, double *restrict val,
            double *restrict slope, double *restrict g1, double *restrict pa) {
  const double tau = t1 - t;
  const double r0 = t0 < g->ramp_s ? sim_turbulence_ramp(&g->wind.turbulence, t0) : 1.0;
  const double r1 = t1 < g->ramp_s ? sim_turbulence_ramp(&g->wind.turbulence, t1) : 1.0;
  const size_t n3 = 3 * (size_t)n;
  gust_point q;
  if (!next) /* a first window: its start value is the field at the node at t0 */
    for (int k = 0; k < n; k++) {
      point_at(g, pos + 3 * k, &q);
      field_at_r(g, &q, t0, r0, g1 + 3 * k);
    }
  /* per coordinate, over contiguous arrays (vectorised): the velocity since the last change,
   * the predicted point, the line's start (the previous end value) */
  if (next)
    for (size_t i = 0; i < n3; i++) {
      const double v = (pos[i] - last[i]) * inv_el;
      pa[i] = pos[i] + v * tau;
    }
  else /* pos + 0 tau: the numbers of pos + v tau at v = 0 (-0 becomes +0) */
    for (size_t i = 0; i < n3; i++)
      pa[i] = pos[i] + 0.0 * tau;
  for (size_t i = 0; i < n3; i++) {
    last[i] = pos[i];
    val[i] = g1[i];
  }
  int k = 0;
#if SIM_GUST_AVX2
  if (g->simd) { /* four nodes at once where the CPU has AVX2 (the same numbers) */
    for (; k + 4 <= n; k += 4)
      if (!fill4_avx2(g, pa + 3 * k, t1, r1, g1 + 3 * k)) break;
    if (k + 2 <= n && k + 4 > n) { /* the last two or three, padded with copies of the last
                                     (cheaper than one at a time; one alone is not) */
      double p4[12], e4[12];
      for (int j = 0; j < 4; j++)
        memcpy(p4 + 3 * j, pa + 3 * (k + j < n ? k + j : n - 1), 3 * sizeof(double));
      if (fill4_avx2(g, p4, t1, r1, e4)) {
        memcpy(g1 + 3 * k, e4, 3 * sizeof(double) * (size_t)(n - k));
        k = n;
      }
    }
  }
#endif
  for (; k < n; k++) { /* per node: the field at t1 at its predicted point */
    double *e = g1 + 3 * k;
    point_at(g, pa + 3 * k, &q);
    if (no_turbulence(&q))
      e[0] = e[1] = e[2] = 0.0;
    else
      field_at_r(g, &q, t1, r1, e);
  }
  for (size_t i = 0; i < n3; i++)
    slope[i] = g1[i] - val[i];
}

/* The cached path. The gust a node sees is a straight line in time over each window
 * [t_k, t_k+1] (value + w slope, w the position in the window), so every call (RK4 stage)
 * is one multiply-add per component over contiguous arrays. When the window changes, each
 * node's line is set from its end value of the previous window (continuous in time) to
 * the field at the point the node will reach at t_k+1, predicted from its position now and
 * its mean velocity over the last window: one table evaluation per window and node, at any
 * integration step, and no assumption about how the node moves (along or across the wind,
 * up or down, in a sheared or a fixed field). A first window (or one that does not follow
 * the last) is filled at the node at both ends (two evaluations). An AVX2 clone, as
 * window_fill (its floor is one instruction), the same numbers. */
__attribute__((target_clones("avx2", "default"))) void sim_gust_add_cached(const sim_gust *g,
                                                                           double *cache, double t,
                                                                           int n, const double *pos,
                                                                           double *air) {
  if (!cache || !g->n_groups) {
    sim_gust_add(g, t, n, pos, air);
    return;
  }
  /* the window: dt_w, or two integration steps (cache[1], sim_gust_cache_set_step) */
  const int own = cache[1] > 0.0 && cache[1] != g->dtw;
  const double dtw = own ? cache[1] : g->dtw, inv_dtw = own ? 1.0 / dtw : g->inv_dtw;
  double s = t * inv_dtw, kf = floor(s), w = s - kf;
  const double k_old = cache[0];
  const size_t n3 = 3 * (size_t)n;
  double *val = cache + CACHE_HEAD, *slope = val + n3, *g1 = slope + n3, *last = g1 + n3,
         *pa = last + n3;
  if (k_old != kf) { /* a new window (NaN: the first call) */
    const double t0 = kf * dtw, t1 = (kf + 1.0) * dtw;
    const int next = k_old == kf - 1.0;
    const double el = t - cache[2]; /* since the last window change (s) */
    cache[0] = kf;
    cache[2] = t;
    /* the mean velocity over the last window: (pos - last) / el (none for a first window) */
    const int moving = next && el > 0.0;
    window_fill(g, n, pos, last, moving ? 1.0 / el : 0.0, moving, t, t0, t1, val, slope, g1, pa);
  }
  add_line(air, val, slope, w, 3 * (size_t)n);
  if (g->n_events || g->ns)
    for (int k = 0; k < n; k++) {
      double v[3] = {0.0, 0.0, 0.0};
      gust_point q;
      point_at(g, pos + 3 * k, &q);
      deterministic(g, t, q.xp, q.shape, v);
      air[3 * k] += v[0];
      air[3 * k + 1] += v[1];
      air[3 * k + 2] += v[2];
    }
}

void sim_gust_eval_exact(const sim_gust *g, double t, const double pos[3], double out[3]) {
  double z = pos[2], xp = pos[0] * g->dir[0] + pos[1] * g->dir[1];
  double gj[3] = {0.0, 0.0, 0.0};
  if (g->type) {
    const sim_turbulence_def *td = &g->wind.turbulence;
    double u = sim_wind_mean_speed(&g->wind, z);
    double c = td->convection_m_s >= 0.0 ? td->convection_m_s : u;
    double xi = xp - c * t;
    for (int j = 0; j < 3; j++) {
      double sig = g->type->sigma(td, &g->wind, j, z, u), sum = 0.0;
      if (sig == 0.0) continue;
      for (int i = 0; i < g->n_lines[j]; i++) {
        const gust_line *L = &g->lines[j][i];
        double a = sqrt(g->type->line_amp2(td, &g->wind, j, z, L->omega, L->lo, L->hi));
        sum += a * cos(L->omega * xi + L->phase);
      }
      gj[j] = sim_turbulence_ramp(td, t) * sig * sum;
    }
  }
  out[0] = gj[0] * g->dir[0] - gj[1] * g->dir[1];
  out[1] = gj[0] * g->dir[1] + gj[1] * g->dir[0];
  out[2] = gj[2];
  if (g->n_events || g->ns) deterministic(g, t, xp, sim_wind_profile_shape(&g->wind, z), out);
}

double sim_gust_target_sigma(const sim_gust *g, int comp, double z) {
  if (!g->type || comp < 0 || comp > 2) return 0.0;
  return g->type->sigma(&g->wind.turbulence, &g->wind, comp, z, sim_wind_mean_speed(&g->wind, z));
}

double sim_gust_target_psd(const sim_gust *g, int comp, double z, double omega) {
  double s = sim_gust_target_sigma(g, comp, z);
  if (s == 0.0) return 0.0;
  return s * s * g->type->spectrum(&g->wind.turbulence, &g->wind, comp, z, omega);
}

double sim_gust_line_variance(const sim_gust *g, int comp, double z) {
  double s = sim_gust_target_sigma(g, comp, z), sum = 0.0;
  if (s == 0.0) return 0.0;
  for (int i = 0; i < g->n_lines[comp]; i++) {
    const gust_line *L = &g->lines[comp][i];
    sum += 0.5 * g->type->line_amp2(&g->wind.turbulence, &g->wind, comp, z, L->omega, L->lo, L->hi);
  }
  return s * s * sum;
}

void sim_gust_get_info(const sim_gust *g, sim_gust_info *info) {
  memset(info, 0, sizeof *info);
  info->has_turbulence = g->type != NULL;
  info->n_levels = g->n_lev;
  info->n_groups = g->n_groups;
  info->omega_min = INFINITY;
  info->omega_max = 0.0;
  for (int j = 0; j < 3; j++) {
    info->n_lines[j] = g->n_lines[j];
    for (int i = 0; i < g->n_lines[j]; i++) {
      double om = g->lines[j][i].omega;
      if (om < info->omega_min) info->omega_min = om;
      if (om > info->omega_max) info->omega_max = om;
    }
  }
  if (!g->type) info->omega_min = 0.0;
  for (int k = 0; k < g->n_groups; k++) {
    info->group_entries[k] = g->grp[k].n;
    info->group_dxi_m[k] = g->grp[k].dxi;
    info->group_period_m[k] = g->grp[k].n * g->grp[k].dxi;
  }
  info->level_error = g->level_error;
  info->table_bytes = (double)g->table_bytes;
  info->n_gusts = g->n_events;
  info->series_n = g->ns;
}
