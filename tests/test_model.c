/* tests/test_model.c - sim/model: the data array list agrees with the struct, allocation and
 * copying follow it; sim/line's shared element tension matches the derivative's. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sim/rigid.h"
#include "sim/integrate.h"
#include "sim/system.h"
#include "tests/models.h"
#include "tests/support.h"

typedef struct member {
  size_t off, size, align;
  const char *name;
} member;

static int by_offset(const void *a, const void *b) {
  const member *x = a, *y = b;
  return x->off < y->off ? -1 : x->off > y->off;
}

/* Every member of sim_data is in SIM_DATA_ARRAYS or SIM_DATA_SCALARS, once: sorted by offset,
 * the listed members tile the struct with no gap larger than alignment padding, none twice. */
static void test_data_list_matches_struct(void **state) {
  (void)state;
  member ms[64];
  int n = 0;
#define ARR(type, mem, count)                                                                      \
  ms[n++] = (member){offsetof(sim_data, mem), sizeof(type *), _Alignof(type *), #mem};
#define SCA(type, mem)                                                                             \
  ms[n++] = (member){offsetof(sim_data, mem), sizeof(type), _Alignof(type), #mem};
  SIM_DATA_ARRAYS(ARR)
  SIM_DATA_SCALARS(SCA)
#undef ARR
#undef SCA
  qsort(ms, (size_t)n, sizeof ms[0], by_offset);
  size_t end = 0;
  for (int i = 0; i < n; i++) {
    size_t expect = (end + ms[i].align - 1) / ms[i].align * ms[i].align;
    if (ms[i].off != expect)
      fail_msg("sim_data: a member before '%s' (offset %zu, expected %zu) is not in the lists",
               ms[i].name, ms[i].off, expect);
    end = ms[i].off + ms[i].size;
  }
  size_t total = (end + _Alignof(sim_data) - 1) / _Alignof(sim_data) * _Alignof(sim_data);
  assert_int_equal(total, sizeof(sim_data));
}

/* Every listed array is allocated, 64-byte aligned, inside one block, and none overlaps. */
static void test_alloc_follows_the_list(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 5.0);
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  typedef struct span {
    const char *lo, *hi;
  } span;
  span sp[64];
  int n = 0;
#define CHECK(type, mem, count)                                                                    \
  if (d->mem) {                                                                                    \
    assert_int_equal(((const char *)d->mem - (const char *)d) % 64, 0);                            \
    sp[n++] = (span){(const char *)d->mem, (const char *)(d->mem + ((count) > 0 ? (count) : 1))};  \
  }
  SIM_DATA_ARRAYS(CHECK)
#undef CHECK
  assert_true(n >= 26);
  for (int i = 0; i < n; i++) {
    assert_true(sp[i].lo >= (const char *)(d + 1));
    for (int j = 0; j < i; j++)
      assert_true(sp[i].hi <= sp[j].lo || sp[j].hi <= sp[i].lo);
  }
  support_release(m, d);
  tm_free(&def);
}

/* A copy continues exactly as the original: the same state after the same steps. */
static void test_copy_is_a_full_copy(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 5.0);
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  const sim_integrator_type *rk4 = sim_integrator_find("rk4");
  for (int i = 0; i < 50; i++)
    rk4->step(m, d, 1e-3);
  sim_data_set_line_length(m, d, 0, m->lines[0].length_m * 0.97);
  sim_data *c = sim_data_create(m);
  assert_non_null(c);
  sim_data_copy(m, c, d);
  for (int i = 0; i < 50; i++) {
    rk4->step(m, d, 1e-3);
    rk4->step(m, c, 1e-3);
  }
  assert_memory_equal(c->y, d->y, sizeof(double) * (size_t)m->n_state);
  assert_memory_equal(c->elem_tension, d->elem_tension, sizeof(double) * (size_t)m->n_elements);
  assert_true(c->t == d->t);
  sim_data_free(c);
  support_release(m, d);
  tm_free(&def);
}

/* sim_line_element_tension from end states, l_u and the material = the derivative's N. */
static void test_element_tension_matches_derivative(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 8.0);
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  const sim_integrator_type *rk4 = sim_integrator_find("rk4");
  for (int i = 0; i < 300; i++)
    rk4->step(m, d, 1e-3);
  sim_update_outputs(m, d);
  int checked = 0;
  for (int l = 0; l < m->n_lines; l++)
    for (int k = m->line_elem0[l]; k < m->line_elem0[l] + m->lines[l].n_elements; k++) {
      const sim_element *el = &d->elements[k];
      double t =
          sim_line_element_tension(d->pos + 3 * el->a, d->pos + 3 * el->b, d->vel + 3 * el->a,
                                   d->vel + 3 * el->b, el->lu, &m->lines[l].material);
      assert_near(t, d->elem_tension[k], 1e-9 * fmax(1.0, d->elem_tension[k]));
      checked += d->elem_tension[k] > 0.0;
    }
  assert_true(checked > 0);
  support_release(m, d);
  tm_free(&def);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_data_list_matches_struct),
      cmocka_unit_test(test_alloc_follows_the_list),
      cmocka_unit_test(test_copy_is_a_full_copy),
      cmocka_unit_test(test_element_tension_matches_derivative),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
