/* server/runs_meta.h - a run's labels and note, the filters of GET /v1/runs and its page
 * tokens.
 *
 * DESIGN
 * Labels are string key/value pairs that a user attaches to a run, at submission
 * (POST /v1/runs?label=key:value&note=...) or later (PATCH /v1/runs/{id} with a JSON merge
 * patch, RFC 7396: {"labels": {"k": "v", "gone": null}, "note": "..."}). The store keeps
 * them as a JSON object text (store_run.labels). Keys follow a strict rule, so that they
 * are safe in a URL, in a JSON path and in a shell: 1 to 63 characters of
 * [A-Za-z0-9._/-], starting with a letter or digit. Values are 0 to 255 bytes of UTF-8
 * without control characters; a run has at most 16 labels; a note is at most 4096 bytes.
 * The list's page token is opaque: it carries the cursor and a fingerprint of the
 * filters, so a token used with other filters is refused rather than silently wrong.
 */
#ifndef SERVER_RUNS_META_H
#define SERVER_RUNS_META_H

#include <stddef.h>

#include <cjson/cJSON.h>

#include "api/fields.h"
#include "server/store.h"

#define RUNS_MAX_LABELS      16
#define RUNS_LABEL_KEY_MAX   63
#define RUNS_LABEL_VALUE_MAX 255
#define RUNS_NOTE_MAX        4096

/* NULL if key is a valid label key, else why not. */
const char *runs_label_key_error(const char *key);
/* NULL if value is a valid label value, else why not. */
const char *runs_label_value_error(const char *value);

/* Adds "key:value" (a query parameter named param) to the object labels; 0, or -1 with
 * an error under param. */
int runs_label_arg(cJSON *labels, const char *arg, const char *param, api_errors *errs);
/* 0 if note is a valid note, else -1 with an error under where. */
int runs_note_check(const char *note, const char *where, api_errors *errs);

/* Applies the PATCH body (a JSON merge patch of {labels, note}) to labels (an object,
 * changed in place) and, when the body has "note", sets *note_set = 1 and *note to a new
 * string ("" = cleared; the caller frees). 0, or -1 with errors (JSON pointers). */
int runs_meta_patch(const char *body, size_t len, cJSON *labels, char **note, int *note_set,
                    api_errors *errs);

/* Adds a list filter's label=key[:value] argument to f (the value points into arg, which
 * must outlive f; the key is copied: runs_filter_free releases it). 0, or -1 with an error. */
int runs_filter_label(store_filter *f, const char *arg, api_errors *errs);
void runs_filter_free(store_filter *f);
/* RFC 3339 date-time ("2026-12-17T18:00:00Z", "...T18:00:00.5+01:00") or date
 * ("2026-12-17", midnight UTC) into unix seconds; 0, or -1 when not one. */
int runs_parse_time(const char *text, double *unix_s);

#define RUNS_TOKEN_LEN 32
/* The page token that continues f's listing after the run with sequence number seq. */
void runs_page_token(const store_filter *f, long long seq, char out[RUNS_TOKEN_LEN]);
/* The cursor of a token for the same filters: 0, or -1 when it is not one of ours or was
 * issued for other filters. */
int runs_page_token_parse(const store_filter *f, const char *token, long long *seq);

#endif
