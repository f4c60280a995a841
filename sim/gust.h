/* sim/gust.h - the wind's perturbations: turbulence, deterministic gusts, measured series.
 *
 * DESIGN
 * sim_gust_create() compiles the perturbation part of a sim_wind_def once per model
 * (seed 000: "steps 1-5 are all implemented offline") into one immutable object that
 * the model owns; sim_gust_add() is the step-loop part (step 6): it adds the
 * perturbation velocity at every node to the mean wind. Read-only after creation, so
 * any number of runs of the model may call it from parallel threads. No I/O, no globals
 * but const tables, no allocation after creation.
 *
 * Turbulence, per component j (u along the mean wind, v to its left, w up), seed 000
 * eq 17 with the one-sided spectra of PHYSICS.md 4:
 *   g_j(x', z, t) = sigma_j(z) sum_i a_ij(z) cos(Omega_ij xi + phi_ij),  xi = x' - c t
 *   a_ij(z)^2 = 2 Phi_j(Omega_ij; z) dOmega_i / sigma_j(z)^2      (A_i = sqrt(2 Phi dOmega))
 * x' the along-wind coordinate of the point, c the convection speed (the local mean
 * U(z) by default). The lines (Omega_ij, bands, phases phi_ij) come from a variant, a
 * const sim_turbulence_type chosen by name (GSL style): von Karman (seed 000 eq 14-16,
 * N geometric bands, random wavenumber in each band, random phase) or Dryden (seed 002,
 * MIL-F-8785: 46 fixed wavelengths 10% apart from 200 to 15,000 ft, amplitudes from the
 * spectrum integrated over each interval and scaled so the rms is the given one).
 * Phases and wavenumbers are drawn from sim_rng stream j of the scenario's seed.
 *
 * Cost design (docs/model.md §13 has the measurements). Summing 3 x 50 cosines per
 * node per derivative call would cost ~1 us per node, 50 x the rest of a call. Instead
 * the sum is tabulated once:
 *   - the lines are split by wavenumber into 3 groups (< 0.01, < 0.2, >= 0.2 rad/m);
 *     group g is tabulated over xi with a spacing dxi_g <= 0.3 / Omega_max,g and
 *     read by linear interpolation: error <= (0.3)^2/8 = 1.1% of the amplitude of the
 *     shortest line of the group (which, on a -5/3 spectrum, is a small one);
 *   - each table is periodic: its wavenumbers are rounded to multiples of
 *     q_g = 2 pi / P_g, q_g <= (narrowest band of the group) / 2, so every line stays
 *     inside its band and the table covers every xi (period P_g, largest ~ 125 km);
 *     entries are a power of two: when the need exceeds one by at most 10%, that one is
 *     taken and the spacing and the quantum each grow by at most sqrt(1.1) (0.315 rad,
 *     band / 1.9) instead of doubling the table;
 *   - the values are 16-bit quanta (the unit: the largest sum of one group's amplitudes,
 *     over 32767; rounding error <= 1.5e-5 of it), stored level by level so that entries
 *     k and k + 1 are adjacent: a node's reads in successive windows stay in the same
 *     cache lines (1.1 MB for the LAR instead of 3.6 MB of floats);
 *   - sigma_j(z) is factored out and read from a height table (0.5 m rows, like the
 *     air table); the normalised amplitudes a_ij(z) change with height through L(z)
 *     and are tabulated at K levels geometric in z, interpolated linearly between
 *     levels; K is the smallest that keeps the rms relative amplitude error below 1%
 *     over the height range (K = 1 when the scale lengths do not depend on height).
 * A node then costs one height-row read and, per group, two reads of 16 bytes (entries k,
 * k + 1 at levels l and l + 1).
 *
 * Deterministic gusts and the series are cheap closed forms (a few flops per node and
 * gust; a series lookup is O(1) on uniform sampling, a binary search otherwise).
 */
#ifndef SIM_GUST_H
#define SIM_GUST_H

#include <stddef.h>

#include "sim/error.h"
#include "sim/rng.h"
#include "sim/wind.h"

/* A turbulence variant: its spectra and how it lays out its spectral lines. */
typedef struct sim_turbulence_type {
  const char *name; /* as in sim_turbulence_model_names */
  /* Number of lines per component (-). */
  int (*n_lines)(const sim_turbulence_def *d);
  /* Fills the n_lines wavenumbers omega (rad/m) and their band edges lo, hi (rad/m) of
   * component comp (0 u, 1 v, 2 w), drawing from rng if the variant is random. */
  void (*lines)(const sim_turbulence_def *d, int comp, sim_rng *rng, double *omega, double *lo,
                double *hi);
  /* Target standard deviation of comp at height z (m) where the mean speed is u (m/s). */
  double (*sigma)(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z, double u);
  /* One-sided spectrum over sigma^2 at height z (m/rad): integrates to 1 over 0..inf. */
  double (*spectrum)(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z,
                     double omega);
  /* a^2 = A^2 / sigma^2 of a line at omega with band [lo, hi] at height z (-). */
  double (*line_amp2)(const sim_turbulence_def *d, const sim_wind_def *w, int comp, double z,
                      double omega, double lo, double hi);
} sim_turbulence_type;

extern const sim_turbulence_type sim_turbulence_von_karman;
extern const sim_turbulence_type sim_turbulence_dryden;
/* The variant of a model; NULL for SIM_TURB_NONE or an unknown value. */
const sim_turbulence_type *sim_turbulence_type_of(sim_turbulence_model model);
/* The variant named name ("von_karman", "dryden"); NULL if none. */
const sim_turbulence_type *sim_turbulence_type_by_name(const char *name);

/* Heights at which the gust's height table is built: rows z0 + k dz, k = 0..n-1. The
 * system passes its air table's grid so both share a row index. */
typedef struct sim_gust_grid {
  double z0_m; /* height of the first row (m) */
  double dz_m; /* row spacing (m), > 0 */
  int n;       /* rows, >= 2 */
} sim_gust_grid;

typedef struct sim_gust sim_gust;

/* Validates and compiles the perturbations of w with the scenario seed. Returns 0 and
 * sets *out (NULL when w has no turbulence, gusts or series), or < 0 with err filled. */
int sim_gust_create(const sim_wind_def *w, unsigned long long seed, const sim_gust_grid *grid,
                    sim_gust **out, sim_error *err);
void sim_gust_free(sim_gust *g);

/* Adds the perturbation velocity at time t (s) to air (m/s) (n x 3) at the positions
 * pos (inertial, Z up, m) (n x 3). The hot path; no allocation. */
void sim_gust_add(const sim_gust *g, double t, int n, const double *pos, double *air);

/* The same, with the turbulence updated on a wind time step dt_w (the cached path).
 * cache is per-run state of sim_gust_cache_size(g, n) doubles, set empty by
 * sim_gust_cache_reset. Within a window [t_k, t_k+1] (t_k = k dt_w, or k 2 dt at long steps:
 * sim_gust_cache_set_step) each node's turbulence
 * is a straight line in time; when the window changes, the line runs from its previous end
 * value to the field (table path) at t_k+1 at the point the node will then reach, predicted
 * from its position at that call and its mean velocity over the last window (one table
 * evaluation per window and node at any integration step; a first window is evaluated at
 * the node at both ends). Nodes whose perturbation is zero at all times (sim_gust_calm_at)
 * may be left out of n: the model leaves out its trailing fixed nodes on the ground.
 * dt_w is the largest step that keeps the rms time-interpolation
 * error <= 0.2% of the rms gust at every height, no line turning by more than 1.5 rad
 * (docs/model.md 13.7). The result depends on the calls' history only through that cache,
 * so one sequence of calls gives bit-identical results. Deterministic gusts and the series
 * are evaluated exactly at every call. cache may be NULL (= the table path). */
void sim_gust_add_cached(const sim_gust *g, double *cache, double t, int n, const double *pos,
                         double *air);
/* Sets the cache's window for the integration step dt (s): dt_w while dt <= dt_w / 2 (and
 * bit-identical results), else two steps (2 dt): the integrator samples the forcing at its
 * stage times only, so detail much finer than a step is not resolved by it anyway, and the
 * field is evaluated once per two steps whatever the number of stages (docs/model.md,
 * "Turbulence at large steps"). NULL cache or no turbulence: no-op. */
void sim_gust_cache_set_step(const sim_gust *g, double *cache, double dt);
size_t sim_gust_cache_size(const sim_gust *g, int n_nodes); /* doubles; 0 = no cache needed */
void sim_gust_cache_reset(double *cache);                   /* NULL is fine */
double sim_gust_wind_dt(const sim_gust *g);                 /* dt_w (s); 0 = no turbulence */
/* Whether window fills take four nodes at once with AVX2 (the default where the CPU has it;
 * the same numbers either way): on = 0 forces the per-node code (tests, benchmarks). Returns
 * the setting in force. Set it before runs use g. */
int sim_gust_set_simd(sim_gust *g, int on);

/* 1 if the perturbation at pos (m) is zero at all times: no deterministic gusts or series, and
 * no turbulence at its height (sigma 0 there: the ground). */
int sim_gust_calm_at(const sim_gust *g, const double pos[3]);

/* The perturbation at one point, inertial (m/s) (3): the same numbers as sim_gust_add. */
void sim_gust_eval(const sim_gust *g, double t, const double pos[3], double out[3]);
/* The same with the turbulence summed line by line (no tables): the reference that the
 * tables approximate (tests, accuracy measurements). */
void sim_gust_eval_exact(const sim_gust *g, double t, const double pos[3], double out[3]);

/* Target standard deviation of turbulence component comp at height z (m/s). */
double sim_gust_target_sigma(const sim_gust *g, int comp, double z);
/* Target one-sided PSD of comp at height z per unit wavenumber ((m/s)^2 / (rad/m)). */
double sim_gust_target_psd(const sim_gust *g, int comp, double z, double omega);
/* Variance the synthesised lines give at height z: sigma^2 sum a^2/2 ((m/s)^2). */
double sim_gust_line_variance(const sim_gust *g, int comp, double z);

/* What the compiled turbulence looks like (for tests, docs and logs). */
typedef struct sim_gust_info {
  int has_turbulence;          /* 0 or 1 */
  int n_lines[3];              /* spectral lines per component */
  int n_levels;                /* height levels K of the amplitude tables */
  int n_groups;                /* wavenumber groups with lines */
  int group_entries[3];        /* table entries per level of each group */
  double group_dxi_m[3];       /* table spacing of each group (m) */
  double group_period_m[3];    /* table period of each group (m) */
  double omega_min, omega_max; /* smallest and largest line wavenumber (rad/m) */
  double level_error;          /* rms relative amplitude error of the level interpolation (-) */
  double table_bytes;          /* memory of the tables (bytes) */
  int n_gusts;                 /* deterministic gusts */
  int series_n;                /* series samples */
} sim_gust_info;
void sim_gust_get_info(const sim_gust *g, sim_gust_info *info);

#endif
