/* api/batch_expand.c - the scenarios a batch generates (api/batch.h): JSON pointers into
 * the base, the scenario of run i, and the check of every generated scenario before
 * anything runs. */
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/batch_in.h"

/* Messages nest a scenario error inside a batch one; they are cut at the api_error size on
 * purpose (snprintf), which GCC would otherwise warn about at every nesting. */
#pragma GCC diagnostic ignored "-Wformat-truncation"

#define CELL_ERRS_MAX 8 /* cells reported before validation stops */

/* ---- JSON pointers ---- */

/* Next reference token of p (after its '/') into tok, unescaped; returns the rest or NULL. */
static const char *pointer_token(const char *p, char *tok, size_t n) {
  if (*p != '/') return NULL;
  p++;
  size_t k = 0;
  while (*p && *p != '/') {
    char c = *p++;
    if (c == '~') {
      if (*p == '0')
        c = '~';
      else if (*p == '1')
        c = '/';
      else
        return NULL;
      p++;
    }
    if (k + 1 < n) tok[k++] = c;
  }
  tok[k] = '\0';
  return p;
}

static int array_index(const char *tok, int size) {
  if (!tok[0] || strlen(tok) > 9) return -1;
  for (const char *c = tok; *c; c++)
    if (!isdigit((unsigned char)*c)) return -1;
  if (tok[0] == '0' && tok[1]) return -1;
  int i = atoi(tok);
  return i < size ? i : -1;
}

cJSON *api_json_pointer_get(const cJSON *doc, const char *pointer) {
  const cJSON *cur = doc;
  const char *p = pointer;
  char tok[API_POINTER_MAX];
  while (cur && *p) {
    p = pointer_token(p, tok, sizeof tok);
    if (!p) return NULL;
    if (cJSON_IsObject(cur)) {
      cur = cJSON_GetObjectItemCaseSensitive(cur, tok);
    } else if (cJSON_IsArray(cur)) {
      int i = array_index(tok, cJSON_GetArraySize(cur));
      cur = i < 0 ? NULL : cJSON_GetArrayItem(cur, i);
    } else {
      return NULL;
    }
  }
  return (cJSON *)(size_t)cur; /* the document is the caller's to modify */
}

int api_json_pointer_set(cJSON *doc, const char *pointer, cJSON *value, char *why, size_t n) {
  if (!pointer[0] || pointer[0] != '/') {
    snprintf(why, n, "must be a JSON pointer into the scenario (RFC 6901), e.g. /seed");
    cJSON_Delete(value);
    return -1;
  }
  if (value && value->string && !(value->type & cJSON_StringIsConst)) {
    cJSON_free(value->string); /* a duplicated member keeps its old key */
    value->string = NULL;
  }
  cJSON *cur = doc;
  const char *p = pointer;
  char tok[API_POINTER_MAX];
  char at[API_POINTER_MAX] = "";
  for (;;) {
    p = pointer_token(p, tok, sizeof tok);
    if (!p) {
      snprintf(why, n, "%s is not a valid JSON pointer (a '~' must be ~0 or ~1)", pointer);
      cJSON_Delete(value);
      return -1;
    }
    int last = *p == '\0';
    if (cJSON_IsObject(cur)) {
      cJSON *next = cJSON_GetObjectItemCaseSensitive(cur, tok);
      if (last) {
        if (next)
          cJSON_ReplaceItemInObjectCaseSensitive(cur, tok, value);
        else
          cJSON_AddItemToObject(cur, tok, value);
        return 0;
      }
      if (!next) {
        snprintf(why, n, "%s does not resolve in the base scenario: no member '%s' in %s", pointer,
                 tok, at[0] ? at : "the top level");
        cJSON_Delete(value);
        return -1;
      }
      cur = next;
    } else if (cJSON_IsArray(cur)) {
      int i = array_index(tok, cJSON_GetArraySize(cur));
      if (i < 0) {
        snprintf(why, n, "%s does not resolve in the base scenario: %s has %d items, no '%s'",
                 pointer, at[0] ? at : "the top level", cJSON_GetArraySize(cur), tok);
        cJSON_Delete(value);
        return -1;
      }
      cJSON *next = cJSON_GetArrayItem(cur, i);
      if (last) {
        cJSON_ReplaceItemViaPointer(cur, next, value);
        return 0;
      }
      cur = next;
    } else {
      snprintf(why, n, "%s does not resolve in the base scenario: %s is not an object or array",
               pointer, at);
      cJSON_Delete(value);
      return -1;
    }
    size_t used = (size_t)(p - pointer);
    if (used >= sizeof at) used = sizeof at - 1;
    memcpy(at, pointer, used);
    at[used] = '\0';
  }
}

/* ---- validation of the generated scenarios ---- */

/* Validates a scenario document; on failure copies its first error into msg. */
static int scenario_ok(const cJSON *doc, char *msg, size_t n, api_errors *tmp) {
  char *text = cJSON_PrintUnformatted(doc);
  if (!text) {
    snprintf(msg, n, "out of memory");
    return 0;
  }
  api_scenario *sc = NULL;
  tmp->n = 0;
  tmp->truncated = 0;
  int rc = api_scenario_parse(text, strlen(text), &sc, tmp);
  free(text);
  api_scenario_free(sc);
  if (rc == 0) return 1;
  if (tmp->n > 0)
    snprintf(msg, n, "%s: %s%s", tmp->items[0].pointer[0] ? tmp->items[0].pointer : "(root)",
             tmp->items[0].message, tmp->n > 1 ? " (and more)" : "");
  else
    snprintf(msg, n, "invalid scenario");
  return 0;
}

static void value_text(const cJSON *v, char *out, size_t n) {
  char *t = cJSON_PrintUnformatted(v);
  snprintf(out, n, "%s", t ? t : "?");
  if (strlen(out) > 40) snprintf(out + 37, n - 37, "...");
  free(t);
}

static void validate_axes(const api_batch *b, api_errors *e, api_errors *tmp) {
  char msg[288], why[288], vt[48];
  for (int a = 0; a < b->n_axes; a++) {
    const api_batch_axis *ax = &b->axes[a];
    for (int k = 0; k < ax->n; k++) {
      cJSON *doc = cJSON_Duplicate(b->base, 1);
      if (!doc) return;
      const cJSON *v = cJSON_GetArrayItem(ax->values, k);
      char ptr[API_POINTER_MAX];
      if (api_json_pointer_set(doc, ax->pointer, cJSON_Duplicate(v, 1), why, sizeof why)) {
        api_pointer_key(ptr, ax->def_pointer, "pointer");
        api_errors_add(e, ptr, "axis '%s': %s", ax->name, why);
        cJSON_Delete(doc);
        break;
      }
      if (!scenario_ok(doc, msg, sizeof msg, tmp)) {
        value_text(v, vt, sizeof vt);
        snprintf(ptr, sizeof ptr, "%s/values/%d", ax->def_pointer, k);
        api_errors_add(e, ptr, "axis '%s' (%s = %s): %s", ax->name, ax->pointer, vt, msg);
      }
      cJSON_Delete(doc);
    }
  }
}

int api_batch_axis_index(const api_batch *b, int cell, int a) {
  if (b->zip) return cell;
  int idx = cell;
  for (int k = b->n_axes - 1; k > a; k--)
    idx /= b->axes[k].n;
  return idx % b->axes[a].n;
}

static void validate_cells(const api_batch *b, api_errors *e, api_errors *tmp) {
  if (b->n_axes < 2) return; /* one axis: every cell was checked alone */
  char msg[288];
  int bad = 0;
  for (int cell = 0; cell < b->n_cells && bad < CELL_ERRS_MAX; cell++) {
    api_batch_plan_info plan = {.planned = b->n_runs};
    cJSON *doc = api_batch_scenario(b, &plan, cell * b->realisations, NULL);
    if (!doc) return;
    if (!scenario_ok(doc, msg, sizeof msg, tmp)) {
      char where[160] = "";
      size_t used = 0;
      for (int a = 0; a < b->n_axes && used < sizeof where - 1; a++) {
        char vt[48];
        value_text(cJSON_GetArrayItem(b->axes[a].values, api_batch_axis_index(b, cell, a)), vt,
                   sizeof vt);
        used += (size_t)snprintf(where + used, sizeof where - used, "%s%s = %s", a ? ", " : "",
                                 b->axes[a].name, vt);
      }
      api_errors_add(e, "/sweep", "cell %d (%s): %s", cell, where, msg);
      bad++;
    }
    cJSON_Delete(doc);
  }
}

void api_batch_set_params(const api_batch *b, cJSON *doc, const double *x) {
  char why[288];
  for (int p = 0; p < b->n_params; p++)
    api_json_pointer_set(doc, b->params[p].pointer, cJSON_CreateNumber(x[p]), why, sizeof why);
}

static void validate_search(const api_batch *b, api_errors *e, api_errors *tmp) {
  double x[API_BATCH_MAX_PARAMS];
  char msg[288], why[288], ptr[API_POINTER_MAX];
  for (int p = 0; p < b->n_params; p++) {
    cJSON *doc = cJSON_Duplicate(b->base, 1);
    if (!doc) return;
    if (api_json_pointer_set(doc, b->params[p].pointer, cJSON_CreateNumber(b->params[p].initial),
                             why, sizeof why)) {
      api_pointer_index(ptr, "/search/parameters", p);
      api_pointer_key(ptr, ptr, "pointer");
      api_errors_add(e, ptr, "parameter '%s': %s", b->params[p].name, why);
    }
    cJSON_Delete(doc);
  }
  if (e->n) return;
  /* the start, each parameter at each bound with the others at the start, both corners */
  for (int t = -2; t < 2 * b->n_params + 1; t++) {
    for (int p = 0; p < b->n_params; p++) {
      x[p] = b->params[p].initial;
      if (t == -2) x[p] = b->params[p].min;
      if (t == -1) x[p] = b->params[p].max;
    }
    int which = t >= 1 ? (t - 1) / 2 : -1;
    if (which >= 0) x[which] = (t - 1) % 2 ? b->params[which].max : b->params[which].min;
    cJSON *doc = cJSON_Duplicate(b->base, 1);
    if (!doc) return;
    api_batch_set_params(b, doc, x);
    if (!scenario_ok(doc, msg, sizeof msg, tmp)) {
      if (which >= 0) {
        api_pointer_index(ptr, "/search/parameters", which);
        api_errors_add(e, ptr, "parameter '%s' (%s = %g): %s", b->params[which].name,
                       b->params[which].pointer, x[which], msg);
      } else {
        api_errors_add(e, "/search/parameters", "%s (every parameter at its %s): %s",
                       t == 0 ? "the start" : "a corner",
                       t == -2 ? "min" : (t == -1 ? "max" : "initial"), msg);
      }
    }
    cJSON_Delete(doc);
    if (e->n >= CELL_ERRS_MAX) return;
  }
}

void api_batch_check_scenarios(const api_batch *b, api_errors *errs) {
  api_errors *tmp = malloc(sizeof *tmp);
  if (!tmp) {
    api_errors_add(errs, "", "out of memory");
    return;
  }
  char msg[288];
  if (!scenario_ok(b->base, msg, sizeof msg, tmp))
    api_errors_add(errs, "/base", "the base scenario (with the overrides) is invalid: %s", msg);
  else if (b->kind == API_BATCH_SEARCH)
    validate_search(b, errs, tmp);
  else {
    validate_axes(b, errs, tmp);
    if (!errs->n) validate_cells(b, errs, tmp);
  }
  free(tmp);
}

/* ---- the scenario of a run ---- */

unsigned long long api_batch_base_seed(const cJSON *doc) {
  const cJSON *s = cJSON_GetObjectItemCaseSensitive(doc, "seed");
  return cJSON_IsNumber(s) && s->valuedouble >= 0 ? (unsigned long long)s->valuedouble : 0;
}

cJSON *api_batch_scenario(const api_batch *b, const api_batch_plan_info *plan, int i,
                          unsigned long long *seed) {
  if (i < 0 || i >= plan->planned) return NULL;
  cJSON *doc = cJSON_Duplicate(b->base, 1);
  if (!doc) return NULL;
  char why[288];
  int K = b->realisations, r = i % K, cell = i / K;
  unsigned long long sd = api_batch_base_seed(doc);
  if (b->kind == API_BATCH_SEARCH) {
    api_batch_set_params(b, doc, plan->x + (size_t)cell * b->n_params);
  } else {
    for (int a = 0; a < b->n_axes; a++) {
      const cJSON *v = cJSON_GetArrayItem(b->axes[a].values, api_batch_axis_index(b, cell, a));
      api_json_pointer_set(doc, b->axes[a].pointer, cJSON_Duplicate(v, 1), why, sizeof why);
    }
  }
  if (b->has_mc || b->kind == API_BATCH_SEARCH) {
    sd = api_batch_seed(b->base_seed, r);
    api_json_pointer_set(doc, "/seed", cJSON_CreateNumber((double)sd), why, sizeof why);
  }
  if (seed) *seed = sd;
  return doc;
}
