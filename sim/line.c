/* sim/line.c - tether material relations and end forces (the element law is inline in
 * sim/line.h). */
#include "sim/line.h"

#include <math.h>

#if defined(__x86_64__) && !defined(SIM_NO_AVX2)
#include <immintrin.h>
#define SIM_HAVE_AVX2 1
#else
#define SIM_HAVE_AVX2 0
#endif

double sim_line_damping_coefficient(const sim_material_def *mat) {
  return 2.0 * mat->damping_ratio * sqrt(mat->axial_stiffness_N * mat->mass_per_length_kg_m);
}

double sim_line_weight_per_length(const sim_material_def *mat, double g) {
  return mat->mass_per_length_kg_m * g;
}

double sim_line_element_tension(const double pa[3], const double pb[3], const double va[3],
                                const double vb[3], double lu, const sim_material_def *mat) {
  double dx = pb[0] - pa[0], dy = pb[1] - pa[1], dz = pb[2] - pa[2];
  double l = sqrt(dx * dx + dy * dy + dz * dz);
  double il = l > 0.0 ? 1.0 / l : 0.0;
  double qx = dx * il, qy = dy * il, qz = dz * il;
  double strain = (l - lu) * (1.0 / lu);
  double dvx = vb[0] - va[0], dvy = vb[1] - va[1], dvz = vb[2] - va[2];
  return sim_line_axial_force(mat->axial_stiffness_N, sim_line_damping_coefficient(mat), strain,
                              dvx * qx + dvy * qy + dvz * qz);
}

void sim_line_end_force(const sim_model *m, const sim_data *d, int line, int end_b, double f[3]) {
  int e = m->line_elem0[line] + (end_b ? m->lines[line].n_elements - 1 : 0);
  const double *ef = d->elem_force + 6 * e + (end_b ? 3 : 0);
  f[0] = ef[0];
  f[1] = ef[1];
  f[2] = ef[2];
}

double sim_line_end_tension(const sim_model *m, const sim_data *d, int line, int end_b) {
  double f[3];
  sim_line_end_force(m, d, line, end_b, f);
  return sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
}

void sim_line_element_tensions(const sim_model *m, const double *line_length, const double *pos,
                               const double *vel, double *tension) {
  for (int l = 0; l < m->n_lines; l++) {
    const int e0 = m->line_elem0[l], ne = m->lines[l].n_elements;
    const double s = line_length ? line_length[l] / m->lines[l].length_m : 1.0, inv_s = 1.0 / s;
    for (int k = e0; k < e0 + ne; k++) {
      sim_element el = m->elements[k];
      el.lu *= s;
      el.inv_lu *= inv_s;
      const double *a = pos + 3 * el.a, *b = pos + 3 * el.b;
      double d[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
      double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      double rate = 0.0;
      if (vel && len > 0.0) {
        const double *va = vel + 3 * el.a, *vb = vel + 3 * el.b;
        double il = 1.0 / len;
        rate = (vb[0] - va[0]) * (d[0] * il) + (vb[1] - va[1]) * (d[1] * il) +
               (vb[2] - va[2]) * (d[2] * il);
      }
      tension[k] = sim_line_axial_force(el.ea, el.cv, (len - el.lu) * el.inv_lu, rate);
    }
  }
}
/* Elements [k0, k1), scalar: sim_line_element_eval (of d->elements, which d->el_* mirror). */
static void forces_scalar(int k0, int k1, sim_data *d, const double *pos, const double *vel,
                          const double *air, const double *rho) {
  for (int k = k0; k < k1; k++) {
    double *f = d->el_f + 8 * k;
    sim_line_element_eval(&d->elements[k], pos, vel, air, rho, f, f + 4, &d->elem_tension[k],
                          &d->elem_strain[k]);
    f[3] = -0.0;
    f[7] = -0.0;
  }
}

#if SIM_HAVE_AVX2
/* Elements [0, np), np = SIM_PAD4(n) (the padding is zero elements), four at a time: the same
 * operations, lane by lane (separate multiply and add, never fused), so every lane equals
 * forces_scalar's result. */
__attribute__((target("avx2"))) static void forces_avx2(int np, sim_data *d, const double *pos,
                                                        const double *vel, const double *air,
                                                        const double *rho) {
  const __m256d zero = _mm256_setzero_pd(), one = _mm256_set1_pd(1.0), half = _mm256_set1_pd(0.5),
                mhalf = _mm256_set1_pd(-0.5), sign = _mm256_set1_pd(-0.0);
  for (int k = 0; k < np; k += 4) {
    __m128i ia = _mm_loadu_si128((const __m128i *)(d->el_a + k));
    __m128i ib = _mm_loadu_si128((const __m128i *)(d->el_b + k));
    __m128i ja = _mm_add_epi32(_mm_add_epi32(ia, ia), ia),
            jb = _mm_add_epi32(_mm_add_epi32(ib, ib), ib);
#define G(base, idx, off) _mm256_i32gather_pd((base) + (off), (idx), 8)
    __m256d pax = G(pos, ja, 0), pay = G(pos, ja, 1), paz = G(pos, ja, 2);
    __m256d pbx = G(pos, jb, 0), pby = G(pos, jb, 1), pbz = G(pos, jb, 2);
    __m256d vax = G(vel, ja, 0), vay = G(vel, ja, 1), vaz = G(vel, ja, 2);
    __m256d vbx = G(vel, jb, 0), vby = G(vel, jb, 1), vbz = G(vel, jb, 2);
    __m256d uax = G(air, ja, 0), uay = G(air, ja, 1), uaz = G(air, ja, 2);
    __m256d ubx = G(air, jb, 0), uby = G(air, jb, 1), ubz = G(air, jb, 2);
    __m256d ra = G(rho, ia, 0), rb = G(rho, ib, 0);
#undef G
    __m256d dx = _mm256_sub_pd(pbx, pax), dy = _mm256_sub_pd(pby, pay),
            dz = _mm256_sub_pd(pbz, paz);
    __m256d l = _mm256_sqrt_pd(_mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz)));
    __m256d il = _mm256_and_pd(_mm256_cmp_pd(l, zero, _CMP_GT_OQ), _mm256_div_pd(one, l));
    __m256d qx = _mm256_mul_pd(dx, il), qy = _mm256_mul_pd(dy, il), qz = _mm256_mul_pd(dz, il);
    __m256d strain = _mm256_mul_pd(_mm256_sub_pd(l, _mm256_loadu_pd(d->el_lu + k)),
                                   _mm256_loadu_pd(d->el_inv_lu + k));
    __m256d dvx = _mm256_sub_pd(vbx, vax), dvy = _mm256_sub_pd(vby, vay),
            dvz = _mm256_sub_pd(vbz, vaz);
    __m256d ldot = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dvx, qx), _mm256_mul_pd(dvy, qy)),
                                 _mm256_mul_pd(dvz, qz));
    __m256d nn = _mm256_add_pd(_mm256_mul_pd(_mm256_loadu_pd(d->el_ea + k), strain),
                               _mm256_mul_pd(_mm256_loadu_pd(d->el_cv + k), ldot));
    nn = _mm256_blendv_pd(nn, zero, _mm256_cmp_pd(nn, zero, _CMP_LT_OQ)); /* NaN stays */
    nn = _mm256_and_pd(_mm256_cmp_pd(strain, zero, _CMP_GT_OQ), nn);      /* taut only */
    __m256d rx =
        _mm256_mul_pd(half, _mm256_sub_pd(_mm256_sub_pd(_mm256_add_pd(vax, vbx), uax), ubx));
    __m256d ry =
        _mm256_mul_pd(half, _mm256_sub_pd(_mm256_sub_pd(_mm256_add_pd(vay, vby), uay), uby));
    __m256d rz =
        _mm256_mul_pd(half, _mm256_sub_pd(_mm256_sub_pd(_mm256_add_pd(vaz, vbz), uaz), ubz));
    __m256d vq = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(rx, qx), _mm256_mul_pd(ry, qy)),
                               _mm256_mul_pd(rz, qz));
    __m256d px = _mm256_sub_pd(rx, _mm256_mul_pd(vq, qx)),
            py = _mm256_sub_pd(ry, _mm256_mul_pd(vq, qy)),
            pz = _mm256_sub_pd(rz, _mm256_mul_pd(vq, qz));
    __m256d vp = _mm256_sqrt_pd(_mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(px, px), _mm256_mul_pd(py, py)), _mm256_mul_pd(pz, pz)));
    __m256d c =
        _mm256_mul_pd(_mm256_mul_pd(mhalf, _mm256_add_pd(ra, rb)), _mm256_loadu_pd(d->el_kd + k));
    __m256d hc = _mm256_mul_pd(half, c);
    __m256d cp = _mm256_mul_pd(hc, vp);
    __m256d cq = _mm256_mul_pd(
        _mm256_mul_pd(_mm256_mul_pd(hc, _mm256_loadu_pd(d->el_mu + k)), _mm256_andnot_pd(sign, vq)),
        vq);
    __m256d hx = _mm256_add_pd(_mm256_mul_pd(cp, px), _mm256_mul_pd(cq, qx));
    __m256d hy = _mm256_add_pd(_mm256_mul_pd(cp, py), _mm256_mul_pd(cq, qy));
    __m256d hz = _mm256_add_pd(_mm256_mul_pd(cp, pz), _mm256_mul_pd(cq, qz));
    __m256d mn = _mm256_xor_pd(nn, sign);
    /* transposed to (x, y, z, -0) per element and end: the gather adds it with one vector add */
    double *f = d->el_f + 8 * k;
    for (int e = 0; e < 2; e++) {
      __m256d nv = e ? mn : nn;
      __m256d fx = _mm256_add_pd(_mm256_mul_pd(nv, qx), hx);
      __m256d fy = _mm256_add_pd(_mm256_mul_pd(nv, qy), hy);
      __m256d fz = _mm256_add_pd(_mm256_mul_pd(nv, qz), hz);
      __m256d t0 = _mm256_unpacklo_pd(fx, fy), t1 = _mm256_unpackhi_pd(fx, fy);
      __m256d t2 = _mm256_unpacklo_pd(fz, sign), t3 = _mm256_unpackhi_pd(fz, sign);
      _mm256_storeu_pd(f + 4 * e, _mm256_permute2f128_pd(t0, t2, 0x20));
      _mm256_storeu_pd(f + 4 * e + 8, _mm256_permute2f128_pd(t1, t3, 0x20));
      _mm256_storeu_pd(f + 4 * e + 16, _mm256_permute2f128_pd(t0, t2, 0x31));
      _mm256_storeu_pd(f + 4 * e + 24, _mm256_permute2f128_pd(t1, t3, 0x31));
    }
    _mm256_storeu_pd(d->elem_tension + k, nn);
    _mm256_storeu_pd(d->elem_strain + k, strain);
  }
}
#endif

int sim_line_simd_available(void) {
#if SIM_HAVE_AVX2
  return __builtin_cpu_supports("avx2") ? 1 : 0;
#else
  return 0;
#endif
}

void sim_line_forces(int simd, int n, sim_data *d, const double *pos, const double *vel,
                     const double *air, const double *rho) {
#if SIM_HAVE_AVX2
  if (simd) {
    forces_avx2(SIM_PAD4(n), d, pos, vel, air, rho);
    return;
  }
#else
  (void)simd;
#endif
  forces_scalar(0, n, d, pos, vel, air, rho);
}
