/* server/runs_meta.c - labels, note, list filters, page tokens (see runs_meta.h). */
#define _DEFAULT_SOURCE /* timegm */
#include "server/runs_meta.h"

#include <ctype.h>
#include <inttypes.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "server/utf8.h"

const char *runs_label_key_error(const char *key) {
  size_t n = strlen(key);
  if (n == 0 || n > RUNS_LABEL_KEY_MAX) return "a label key is 1 to 63 characters";
  if (!isalnum((unsigned char)key[0])) return "a label key starts with a letter or a digit";
  for (size_t i = 0; i < n; i++)
    if (!isalnum((unsigned char)key[i]) && !strchr("._/-", key[i]))
      return "a label key holds only letters, digits and . _ / -";
  return NULL;
}

const char *runs_label_value_error(const char *value) {
  size_t n = strlen(value);
  if (n > RUNS_LABEL_VALUE_MAX) return "a label value is at most 255 bytes";
  if (utf8_valid_prefix(value, n) != n) return "a label value must be UTF-8";
  for (size_t i = 0; i < n; i++)
    if ((unsigned char)value[i] < 0x20 || value[i] == 0x7f)
      return "a label value holds no control characters";
  return NULL;
}

static int count_members(const cJSON *o) {
  int n = 0;
  for (const cJSON *c = o ? o->child : NULL; c; c = c->next)
    n++;
  return n;
}

int runs_label_arg(cJSON *labels, const char *arg, const char *param, api_errors *errs) {
  const char *colon = arg ? strchr(arg, ':') : NULL;
  if (!colon) {
    api_errors_add(errs, param, "must be key:value (got '%.60s')", arg ? arg : "");
    return -1;
  }
  char key[RUNS_LABEL_KEY_MAX + 2];
  size_t kl = (size_t)(colon - arg);
  snprintf(key, sizeof key, "%.*s", (int)(kl < sizeof key - 1 ? kl : sizeof key - 1), arg);
  const char *why =
      kl > RUNS_LABEL_KEY_MAX ? "a label key is 1 to 63 characters" : runs_label_key_error(key);
  if (!why) why = runs_label_value_error(colon + 1);
  if (why) {
    api_errors_add(errs, param, "%s (got '%.60s')", why, arg);
    return -1;
  }
  cJSON_DeleteItemFromObjectCaseSensitive(labels, key);
  if (count_members(labels) >= RUNS_MAX_LABELS) {
    api_errors_add(errs, param, "a run has at most %d labels", RUNS_MAX_LABELS);
    return -1;
  }
  cJSON_AddStringToObject(labels, key, colon + 1);
  return 0;
}

int runs_note_check(const char *note, const char *where, api_errors *errs) {
  size_t n = strlen(note);
  if (n > RUNS_NOTE_MAX) {
    api_errors_add(errs, where, "a note is at most %d bytes (got %zu)", RUNS_NOTE_MAX, n);
    return -1;
  }
  if (utf8_valid_prefix(note, n) != n) {
    api_errors_add(errs, where, "a note must be UTF-8");
    return -1;
  }
  return 0;
}

int runs_meta_patch(const char *body, size_t len, cJSON *labels, char **note, int *note_set,
                    api_errors *errs) {
  *note = NULL;
  *note_set = 0;
  cJSON *p = cJSON_ParseWithLength(body ? body : "", len);
  if (!cJSON_IsObject(p)) {
    api_errors_add(
        errs, "", "must be a JSON object {\"labels\": {key: value | null}, \"note\": text | null}");
    cJSON_Delete(p);
    return -1;
  }
  for (const cJSON *m = p->child; m; m = m->next) {
    char ptr[API_POINTER_MAX];
    api_pointer_key(ptr, "", m->string);
    if (strcmp(m->string, "labels") == 0) {
      if (cJSON_IsNull(m)) { /* merge patch: null removes every label */
        while (labels->child)
          cJSON_Delete(cJSON_DetachItemViaPointer(labels, labels->child));
        continue;
      }
      if (!cJSON_IsObject(m)) {
        api_errors_add(errs, ptr, "must be an object of label values (strings) or null");
        continue;
      }
      for (const cJSON *l = m->child; l; l = l->next) {
        char lp[API_POINTER_MAX];
        api_pointer_key(lp, ptr, l->string);
        const char *why = runs_label_key_error(l->string);
        if (!why && !cJSON_IsNull(l) && !cJSON_IsString(l))
          why = "a label value is a string (or null to remove the label)";
        if (!why && cJSON_IsString(l)) why = runs_label_value_error(l->valuestring);
        if (why) {
          api_errors_add(errs, lp, "%s", why);
          continue;
        }
        cJSON_DeleteItemFromObjectCaseSensitive(labels, l->string);
        if (cJSON_IsString(l)) cJSON_AddStringToObject(labels, l->string, l->valuestring);
      }
      if (count_members(labels) > RUNS_MAX_LABELS)
        api_errors_add(errs, ptr, "a run has at most %d labels (this patch leaves %d)",
                       RUNS_MAX_LABELS, count_members(labels));
    } else if (strcmp(m->string, "note") == 0) {
      if (!cJSON_IsNull(m) && !cJSON_IsString(m)) {
        api_errors_add(errs, ptr, "must be a string or null");
        continue;
      }
      const char *t = cJSON_IsString(m) ? m->valuestring : "";
      if (runs_note_check(t, ptr, errs)) continue;
      free(*note);
      *note = strdup(t);
      *note_set = 1;
    } else {
      api_errors_add(errs, ptr, "unknown member; a run's editable fields are labels and note");
    }
  }
  cJSON_Delete(p);
  if (errs->n) {
    free(*note);
    *note = NULL;
    *note_set = 0;
    return -1;
  }
  return 0;
}

int runs_filter_label(store_filter *f, const char *arg, api_errors *errs) {
  if (f->nlabels == STORE_FILTER_LABELS) {
    api_errors_add(errs, "label", "at most %d label filters", STORE_FILTER_LABELS);
    return -1;
  }
  const char *colon = strchr(arg, ':');
  char *key = colon ? strndup(arg, (size_t)(colon - arg)) : strdup(arg);
  if (!key) return -1;
  const char *why = runs_label_key_error(key);
  if (!why && colon) why = runs_label_value_error(colon + 1);
  if (why) {
    api_errors_add(errs, "label", "%s; the filter is label=key:value or label=key (got '%.60s')",
                   why, arg);
    free(key);
    return -1;
  }
  f->label_keys[f->nlabels] = key; /* freed by runs_filter_free */
  f->label_values[f->nlabels] = colon ? colon + 1 : NULL;
  f->nlabels++;
  return 0;
}

void runs_filter_free(store_filter *f) {
  for (int i = 0; i < f->nlabels; i++)
    free((void *)(uintptr_t)f->label_keys[i]);
  f->nlabels = 0;
}

int runs_parse_time(const char *t, double *unix_s) {
  if (!t) return -1;
  int y, mo, d, h = 0, mi = 0, n = 0;
  double sec = 0;
  if (sscanf(t, "%4d-%2d-%2d%n", &y, &mo, &d, &n) != 3 || n != 10) return -1;
  const char *p = t + n;
  long off = 0;
  if (*p) {
    if (*p != 'T' && *p != 't' && *p != ' ') return -1;
    int k = 0;
    if (sscanf(p + 1, "%2d:%2d:%lf%n", &h, &mi, &sec, &k) != 3 || k < 8) return -1;
    p += 1 + k;
    if (*p == 'Z' || *p == 'z') {
      p++;
    } else if (*p == '+' || *p == '-') {
      int oh, om, j = 0;
      if (sscanf(p + 1, "%2d:%2d%n", &oh, &om, &j) != 2 || j != 5 || oh > 23 || om > 59) return -1;
      off = (*p == '-' ? -1 : 1) * (oh * 3600L + om * 60L);
      p += 6;
    } else {
      return -1;
    }
    if (*p) return -1;
  }
  if (mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || !(sec >= 0 && sec < 61))
    return -1;
  struct tm tm = {.tm_year = y - 1900, .tm_mon = mo - 1, .tm_mday = d, .tm_hour = h, .tm_min = mi};
  time_t base = timegm(&tm);
  if (base == (time_t)-1) return -1;
  *unix_s = (double)base + sec - (double)off;
  return 0;
}

/* FNV-1a of the filters (not the cursor): a token is bound to the listing it came from. */
static uint64_t fingerprint(const store_filter *f) {
  char buf[2048];
  int n = snprintf(buf, sizeof buf, "%u|%s|%.17g", f->state_mask, f->name ? f->name : "",
                   f->created_after_s);
  for (int i = 0; i < f->nlabels && n > 0 && (size_t)n < sizeof buf; i++)
    n += snprintf(buf + n, sizeof buf - (size_t)n, "|%s%s%s", f->label_keys[i],
                  f->label_values[i] ? ":" : "", f->label_values[i] ? f->label_values[i] : "");
  uint64_t h = 1469598103934665603ULL;
  for (const char *p = buf; *p; p++)
    h = (h ^ (unsigned char)*p) * 1099511628211ULL;
  return h;
}

void runs_page_token(const store_filter *f, long long seq, char out[RUNS_TOKEN_LEN]) {
  uint64_t fp = fingerprint(f);
  snprintf(out, RUNS_TOKEN_LEN, "%016" PRIx64 "%08" PRIx32, (uint64_t)seq ^ fp,
           (uint32_t)(fp >> 32));
}

int runs_page_token_parse(const store_filter *f, const char *token, long long *seq) {
  if (!token || strlen(token) != 24) return -1;
  for (const char *p = token; *p; p++)
    if (!isxdigit((unsigned char)*p) || isupper((unsigned char)*p)) return -1;
  char a[17], b[9];
  memcpy(a, token, 16);
  a[16] = 0;
  memcpy(b, token + 16, 8);
  b[8] = 0;
  uint64_t fp = fingerprint(f);
  if ((uint32_t)strtoul(b, NULL, 16) != (uint32_t)(fp >> 32)) return -1;
  uint64_t v = strtoull(a, NULL, 16) ^ fp;
  if (v == 0 || v > (uint64_t)INT64_MAX) return -1;
  *seq = (long long)v;
  return 0;
}
