/* api/design.h - JSON contract of the design and single-tether statics requests.
 *
 * Two request kinds, told apart by the top-level "kind" (api/design.schema.json is the
 * contract; docs/model.md §14 the prose):
 *   "design"   envelope sizing and stresses (seed 004 §2-5): hull geometry, line of sight,
 *              air and gas, lift budget, payload over height, optional inverse sizing
 *              ("sizing": {"payload_kg"}), stress resultants and the fabric strength needed.
 *   "statics"  single-tether statics (004 §6-7, 003 §III-IV): every trim root over a wind
 *              sweep, confluence tension, tether profile (blow-by, height, length), optional
 *              wind-independent confluence point (003 eq 9-10) and the static margin.
 * SI units in the key names, angles in degrees (keys ending _deg) at this edge only.
 * Validation is table-driven: every error is collected with its JSON pointer, the bound
 * and the unit (api_errors_add); unknown keys, wrong types and non-finite numbers are
 * rejected. Both entry points are fast (well under a second for the examples) and meant
 * to answer synchronously (CLI `aerotether design|statics FILE`, POST /v1/design|statics).
 */
#ifndef API_DESIGN_H
#define API_DESIGN_H

#include <stddef.h>

#include <cjson/cJSON.h>

#include "api/scenario.h"

#define API_DESIGN_MAX_SPEEDS   256  /* wind speeds per statics sweep (limit) */
#define API_DESIGN_MAX_CURVE    512  /* points of the payload-over-height curve (limit) */
#define API_DESIGN_MAX_ELEMENTS 2000 /* tether elements in a statics request (limit) */

/* Parses, validates and answers a design request (text of len bytes, need not be
 * NUL-terminated). On success returns 0 and *result (free with cJSON_Delete). On invalid
 * input returns -1, *result NULL and errs holds every problem (pointer + message). A
 * computation that cannot succeed (e.g. no envelope carries the payload) is reported the
 * same way, with the pointer of the input to change. */
int api_design_json(const char *text, size_t len, cJSON **result, api_errors *errs);

/* The same for a statics request. Cases of the sweep that have no solution (no trim root
 * in the range, tether too heavy) are kept in the result with an "error" member. */
int api_statics_json(const char *text, size_t len, cJSON **result, api_errors *errs);

#endif
