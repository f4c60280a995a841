/* api/fields.c - the field engine (api/fields.h): errors, JSON pointers, the strict JSON
 * front end, one value, one object, one array. */
#include "api/fields.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sim/integrate.h"

void api_errors_add(api_errors *e, const char *pointer, const char *fmt, ...) {
  if (!e) return;
  if (e->n >= API_MAX_ERRORS) {
    e->truncated = 1;
    return;
  }
  api_error *it = &e->items[e->n++];
  snprintf(it->pointer, sizeof it->pointer, "%s", pointer ? pointer : "");
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(it->message, sizeof it->message, fmt, ap);
  va_end(ap);
}

/* ---- pointers and texts ---- */

void api_pointer_key(char *out, const char *base, const char *key) {
  size_t n = (size_t)snprintf(out, API_POINTER_MAX, "%s/", base);
  if (n >= API_POINTER_MAX) return;
  for (const char *k = key ? key : ""; *k && n + 3 < API_POINTER_MAX; k++) {
    if (*k == '~' || *k == '/') {
      out[n++] = '~';
      out[n++] = *k == '~' ? '0' : '1';
    } else {
      out[n++] = *k;
    }
  }
  out[n] = '\0';
}

void api_pointer_index(char *out, const char *base, int i) {
  char num[16];
  snprintf(num, sizeof num, "%d", i);
  api_pointer_key(out, base, num);
}

void api_fmt_num(char *buf, size_t len, double v) {
  char tmp[48];
  if (fabs(v) >= 1e5 && fabs(v) < 1e300 && v == floor(v))
    snprintf(tmp, sizeof tmp, "%.15e", v);
  else
    snprintf(tmp, sizeof tmp, "%.10g", v);
  char *e = strchr(tmp, 'e');
  if (!e) {
    snprintf(buf, len, "%s", tmp);
    return;
  }
  char mant[32], ex[16];
  size_t m = (size_t)(e - tmp);
  if (m >= sizeof mant) m = sizeof mant - 1;
  memcpy(mant, tmp, m);
  mant[m] = '\0';
  if (strchr(mant, '.')) {
    while (m > 0 && mant[m - 1] == '0')
      mant[--m] = '\0';
    if (m > 0 && mant[m - 1] == '.') mant[--m] = '\0';
  }
  const char *x = e + 1;
  int neg = *x == '-';
  if (*x == '+' || *x == '-') x++;
  while (*x == '0' && x[1])
    x++;
  snprintf(ex, sizeof ex, "%s%s", neg ? "-" : "", x);
  snprintf(buf, len, "%se%s", mant, ex);
}

const char *api_type_name(const cJSON *it) {
  if (cJSON_IsString(it)) return "a string";
  if (cJSON_IsNumber(it)) return "a number";
  if (cJSON_IsBool(it)) return "a boolean";
  if (cJSON_IsNull(it)) return "null";
  if (cJSON_IsArray(it)) return "an array";
  if (cJSON_IsObject(it)) return "an object";
  return "an invalid value";
}

void api_append(char *buf, size_t len, const char *sep, const char *s) {
  size_t n = strlen(buf);
  if (n + 1 >= len) return;
  snprintf(buf + n, len - n, "%s%s", n ? sep : "", s);
}

int api_is_name(const char *s, size_t max) {
  size_t n = 0;
  for (; s[n]; n++) {
    char ch = s[n];
    if (!((ch >= 'A' && ch <= 'Z') || (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') ||
          ch == '_' || ch == '-'))
      return 0;
    if (n >= max) return 0;
  }
  return n >= 1;
}

/* ---- the strict JSON front end ---- */

/* JSON allows only space, tab, LF, CR between tokens and no control characters or
 * escaped NULs inside strings (cJSON skips any byte <= 32 and truncates at \u0000).
 * Returns the offset of the first offence or (size_t)-1; *what says which. */
static size_t scan_bytes(const char *t, size_t n, const char **what) {
  int in_str = 0;
  for (size_t i = 0; i < n; i++) {
    unsigned char ch = (unsigned char)t[i];
    if (in_str) {
      if (ch < 0x20) {
        *what = "control character inside a string (escape it)";
        return i;
      }
      if (ch == '\\' && i + 1 < n) {
        if (t[i + 1] == 'u' && i + 5 < n && strncmp(t + i + 2, "0000", 4) == 0) {
          *what = "\\u0000 (NUL) is not allowed in strings";
          return i;
        }
        i++;
      } else if (ch == '"') {
        in_str = 0;
      }
    } else if (ch == '"') {
      in_str = 1;
    } else if (ch < 0x20 && ch != ' ' && ch != '\t' && ch != '\n' && ch != '\r') {
      *what = "control character outside a string";
      return i;
    }
  }
  return (size_t)-1;
}

static void syntax_error(api_errors *errs, const char *text, size_t off, const char *what) {
  long line = 1, col = 1;
  for (size_t i = 0; i < off; i++) {
    if (text[i] == '\n') {
      line++;
      col = 1;
    } else {
      col++;
    }
  }
  api_errors_add(errs, "", "invalid JSON at byte %zu (line %ld, column %ld): %s", off, line, col,
                 what);
}

cJSON *api_fields_parse_json(const char *text, size_t len, api_errors *errs) {
  if (!text) len = 0;
  if (len == 0) {
    api_errors_add(errs, "", "invalid JSON at byte 0 (line 1, column 1): empty input");
    return NULL;
  }
  const char *end = text;
  cJSON *root = cJSON_ParseWithLengthOpts(text, len, &end, 0);
  size_t off = (end >= text && end <= text + len) ? (size_t)(end - text) : 0;
  if (!root) {
    syntax_error(errs, text, off,
                 off >= len ? "unexpected end of input"
                            : "unexpected character or nesting too deep");
    return NULL;
  }
  while (off < len &&
         (text[off] == ' ' || text[off] == '\t' || text[off] == '\n' || text[off] == '\r'))
    off++;
  const char *what = NULL;
  size_t bad = scan_bytes(text, off, &what);
  if (bad == (size_t)-1 && off < len) {
    bad = off;
    what = "unexpected data after the JSON value";
  }
  if (bad != (size_t)-1) {
    syntax_error(errs, text, bad, what);
    cJSON_Delete(root);
    return NULL;
  }
  return root;
}

/* ---- tables ---- */

int api_table_size(const api_table *t) {
  return (t->base ? api_table_size(t->base) : 0) + t->n;
}

const api_row *api_table_row(const api_table *t, int i, size_t *off) {
  *off = 0;
  if (i < 0) return NULL;
  if (t->base) {
    const int nb = api_table_size(t->base);
    if (i < nb) {
      if (t->base_mask && !t->base_mask[i]) return NULL;
      const api_row *r = api_table_row(t->base, i, off);
      *off += t->base_off;
      return r;
    }
    i -= nb;
  }
  return i < t->n ? &t->rows[i] : NULL;
}

int api_table_required(const api_table *t, int i) {
  size_t off;
  const api_row *r = api_table_row(t, i, &off);
  if (!r) return 0;
  if (r->flags & API_REQ) return 1;
  for (; t; t = t->base) {
    const int nb = t->base ? api_table_size(t->base) : 0;
    if (i >= nb) return 0;
    if (t->base_mask && t->base_mask[i] == API_IN_REQ) return 1;
  }
  return 0;
}

/* ---- one value ---- */

static void describe(const api_row *f, char *buf, size_t len) {
  char lo[48], hi[48];
  buf[0] = '\0';
  switch (f->type) {
  case API_T_NUM:
  case API_T_INT:
  case API_T_LONG:
  case API_T_U64: {
    const char *what = f->type == API_T_NUM ? "a number" : "an integer";
    const char *gt = (f->flags & API_LO_OPEN) ? ">" : ">=",
               *lt = (f->flags & API_HI_OPEN) ? "<" : "<=";
    api_fmt_num(lo, sizeof lo, f->lo);
    api_fmt_num(hi, sizeof hi, f->hi);
    if (isinf(f->lo) && isinf(f->hi)) /* unbounded: only finite */
      snprintf(buf, len, "%s (%s)", what, f->unit);
    else if (isinf(f->lo))
      snprintf(buf, len, "%s %s %s (%s)", what, lt, hi, f->unit);
    else if (isinf(f->hi))
      snprintf(buf, len, "%s %s %s (%s)", what, gt, lo, f->unit);
    else
      snprintf(buf, len, "%s %s %s and %s %s (%s)", what, gt, lo, lt, hi, f->unit);
    break;
  }
  case API_T_BOOL:
    snprintf(buf, len, "true or false");
    break;
  case API_T_STR:
    snprintf(buf, len, "a %sstring of at most %zu characters",
             (f->flags & API_NONEMPTY) ? "non-empty " : "", f->size - 1);
    break;
  case API_T_NAME:
    snprintf(buf, len, "a name of 1 to %zu characters from A-Z a-z 0-9 _ -", f->size - 1);
    break;
  case API_T_ENUM:
  case API_T_INTEGRATOR: {
    char list[160] = "";
    int n = f->type == API_T_ENUM ? f->n_names : 0;
    if (f->type == API_T_INTEGRATOR)
      while (sim_integrators[n])
        n++;
    for (int i = 0; i < n; i++) {
      const char *nm = f->type == API_T_ENUM ? f->names[i] : sim_integrators[i]->name;
      if (!nm[0]) continue;
      char q[64];
      snprintf(q, sizeof q, "\"%s\"", nm);
      api_append(list, sizeof list, ", ", q);
    }
    snprintf(buf, len, "one of %s", list);
    break;
  }
  case API_T_OBJECT:
    snprintf(buf, len, "an object");
    break;
  }
}

static int in_range(const api_row *f, double v) {
  if ((f->flags & API_LO_OPEN) ? !(v > f->lo) : !(v >= f->lo)) return 0;
  if ((f->flags & API_HI_OPEN) ? !(v < f->hi) : !(v <= f->hi)) return 0;
  return 1;
}

/* The error "must be <what f accepts><tail>" at ptr; 0. The description is built here, on
 * an error only (valid values are the common case). */
static int fail(api_errors *e, const api_row *f, const char *ptr, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static int fail(api_errors *e, const api_row *f, const char *ptr, const char *fmt, ...) {
  char d[200], tail[240];
  describe(f, d, sizeof d);
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(tail, sizeof tail, fmt, ap);
  va_end(ap);
  api_errors_add(e, ptr, "must be %s%s", d, tail);
  return 0;
}

/* api_fields_value; 1 when the value is valid */
static int value(api_errors *e, const api_row *f, const cJSON *it, const char *ptr, void *dst) {
  char got[48];
  char *p = f->off == API_NO_OFF ? NULL : (char *)dst + f->off;
  switch (f->type) {
  case API_T_NUM:
  case API_T_INT:
  case API_T_LONG:
  case API_T_U64: {
    if (!cJSON_IsNumber(it)) {
      return fail(e, f, ptr, ", not %s", api_type_name(it));
    }
    double v = it->valuedouble;
    if (!isfinite(v)) {
      return fail(e, f, ptr, "; got a non-finite number");
    }
    if (f->type != API_T_NUM && v != floor(v)) {
      api_fmt_num(got, sizeof got, v);
      return fail(e, f, ptr, "; got %s, not an integer", got);
    }
    if (!in_range(f, v)) {
      api_fmt_num(got, sizeof got, v);
      return fail(e, f, ptr, "; got %s", got);
    }
    if (!p) return 1;
    if (f->type == API_T_NUM) {
      double x = v * (f->scale != 0.0 ? f->scale : 1.0);
      memcpy(p, &x, sizeof x);
    } else if (f->type == API_T_INT) {
      int x = (int)v;
      memcpy(p, &x, sizeof x);
    } else if (f->type == API_T_LONG) {
      long x = (long)v;
      memcpy(p, &x, sizeof x);
    } else {
      unsigned long long x = (unsigned long long)v;
      memcpy(p, &x, sizeof x);
    }
    return 1;
  }
  case API_T_BOOL: {
    if (!cJSON_IsBool(it)) {
      return fail(e, f, ptr, ", not %s", api_type_name(it));
    }
    int x = cJSON_IsTrue(it) ? 1 : 0;
    if (p) memcpy(p, &x, sizeof x);
    return 1;
  }
  case API_T_STR:
  case API_T_NAME: {
    if (!cJSON_IsString(it) || !it->valuestring) {
      return fail(e, f, ptr, ", not %s", api_type_name(it));
    }
    size_t n = strlen(it->valuestring);
    if (f->type == API_T_NAME ? !api_is_name(it->valuestring, f->size - 1)
                              : n > f->size - 1 || (n == 0 && (f->flags & API_NONEMPTY))) {
      return fail(e, f, ptr, "; got %zu characters \"%.48s%s\"", n, it->valuestring,
                  n > 48 ? "..." : "");
    }
    if (p) memcpy(p, it->valuestring, n + 1);
    return 1;
  }
  case API_T_ENUM:
  case API_T_INTEGRATOR: {
    if (!cJSON_IsString(it) || !it->valuestring) {
      return fail(e, f, ptr, ", not %s", api_type_name(it));
    }
    if (f->type == API_T_INTEGRATOR) {
      const sim_integrator_type *t = sim_integrator_find(it->valuestring);
      if (t) {
        if (p) memcpy(p, &t, sizeof t);
        return 1;
      }
    } else {
      for (int i = 0; i < f->n_names; i++) {
        if (f->names[i][0] && strcmp(f->names[i], it->valuestring) == 0) {
          if (p) memcpy(p, &i, sizeof i);
          return 1;
        }
      }
    }
    return fail(e, f, ptr, "; got \"%.48s\"", it->valuestring);
  }
  case API_T_OBJECT:
    return 1;
  }
  return 0;
}

void api_fields_value(api_errors *e, const api_row *f, const cJSON *it, const char *ptr,
                      void *dst) {
  value(e, f, it, ptr, dst);
}

int api_fields_value_in(api_errors *e, const api_row *f, double lo, double hi, const cJSON *it,
                        const char *ptr, void *dst) {
  api_row r = *f;
  r.lo = lo;
  r.hi = hi;
  return value(e, &r, it, ptr, dst);
}

/* ---- one object ---- */

int api_fields_object(api_errors *e, const cJSON *obj, const char *ptr, const api_table *t,
                      void *dst, const cJSON **found) {
  const int n = api_table_size(t);
  for (int i = 0; i < n; i++)
    found[i] = NULL;
  if (!cJSON_IsObject(obj)) {
    api_errors_add(e, ptr, "must be an object, not %s", api_type_name(obj));
    return -1;
  }
  size_t off;
  for (const cJSON *it = obj->child; it; it = it->next) {
    char p[API_POINTER_MAX];
    api_pointer_key(p, ptr, it->string);
    int k = -1;
    for (int i = 0; i < n && it->string; i++) {
      const api_row *r = api_table_row(t, i, &off);
      if (r && strcmp(r->key, it->string) == 0) k = i;
    }
    if (k < 0) {
      char allowed[256] = "";
      for (int i = 0; i < n; i++) {
        const api_row *r = api_table_row(t, i, &off);
        if (r) api_append(allowed, sizeof allowed, ", ", r->key);
      }
      api_errors_add(e, p, "%s; allowed: %s", t->unknown ? t->unknown : "unknown key", allowed);
      continue;
    }
    if (found[k]) {
      api_errors_add(e, p, "duplicate key");
      continue;
    }
    found[k] = it;
    const api_row *r = api_table_row(t, k, &off);
    api_fields_value(e, r, it, p, (char *)dst + off);
  }
  for (int i = 0; i < n; i++) {
    const api_row *r = api_table_row(t, i, &off);
    if (r && !found[i] && api_table_required(t, i)) {
      char p[API_POINTER_MAX];
      api_pointer_key(p, ptr, r->key);
      if (r->hint)
        api_errors_add(e, p, "is required: %s", r->hint);
      else
        api_errors_add(e, p, "is required");
    }
  }
  for (int i = 0; i < n; i++) {
    const api_row *r = api_table_row(t, i, &off);
    if (!r || !(r->child || r->handler) || !found[i]) continue;
    char p[API_POINTER_MAX];
    api_pointer_key(p, ptr, r->key);
    if (r->handler) {
      r->handler(e, found[i], p, (char *)dst + off);
    } else {
      const cJSON *sub[API_FOUND_MAX];
      api_fields_object(e, found[i], p, r->child, (char *)dst + off + r->off, sub);
    }
  }
  return 0;
}

/* ---- arrays ---- */

int api_fields_count(const cJSON *arr, int cap) {
  int n = 0;
  for (const cJSON *it = arr->child; it && n <= cap; it = it->next)
    n++;
  return n;
}

int api_fields_array(api_errors *e, const cJSON *arr, const char *ptr, int min, int max,
                     const char *what, api_each_fn each, void *user) {
  const int n = cJSON_IsArray(arr) ? api_fields_count(arr, max) : -1;
  if (n < min || n > max) {
    char count[48], got[48] = "";
    if (min > 0)
      snprintf(count, sizeof count, "at least %d and at most %d", min, max);
    else
      snprintf(count, sizeof count, "at most %d", max);
    if (n > max)
      snprintf(got, sizeof got, "; got more");
    else if (n == 0)
      snprintf(got, sizeof got, "; got none");
    else if (n > 0)
      snprintf(got, sizeof got, "; got %d", n);
    api_errors_add(e, ptr, "must be an array of %s %s%s", count, what, got);
    return -1;
  }
  if (each) api_fields_each(arr, ptr, n, each, user);
  return n;
}

void api_fields_each(const cJSON *arr, const char *ptr, int n, api_each_fn each, void *user) {
  int i = 0;
  for (const cJSON *it = arr->child; it && i < n; it = it->next, i++) {
    char p[API_POINTER_MAX];
    api_pointer_index(p, ptr, i);
    each(user, it, p, i);
  }
}

int api_fields_vec(api_errors *e, const cJSON *arr, const char *ptr, int n, const api_row *rows,
                   const char *shape, double *v) {
  if (!cJSON_IsArray(arr) || api_fields_count(arr, n) != n) {
    api_errors_add(e, ptr, "must be %s", shape);
    return -1;
  }
  int i = 0;
  for (const cJSON *it = arr->child; it && i < n; it = it->next, i++) {
    char p[API_POINTER_MAX];
    api_pointer_index(p, ptr, i);
    api_fields_value(e, &rows[i], it, p, &v[i]);
  }
  return 0;
}
