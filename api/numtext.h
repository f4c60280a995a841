/* api/numtext.h - the shortest round-trip text of a double, the number format of every
 * export (trajectory CSV/NDJSON/JSON, reports, bundles, batch tables).
 *
 * api_numtext(v) is the shortest decimal that strtod reads back as v bit for bit (the same
 * digits as Python's repr, JavaScript's Number.prototype.toString and Ryu choose: the
 * fewest significant digits, and of those the nearest to v), printed as printf's %.Pg
 * prints it with P = max(15, its digits): "0.1", "0.30000000000000004", "1e+23", "5e-324", "-0",
 * "9007199254740994". Not a finite number: the %.17g text ("nan", "-nan", "inf", "-inf"),
 * as before; callers that must not print those (JSON) test isfinite first.
 *
 * How: glibc's printf rounds exactly, so "%.15g" is the nearest 15-digit decimal. For a
 * normal double whose significand is not a power of two (the interval of decimals that read
 * back as v is then symmetric about v and narrower than half a 15-digit step):
 *   - if any decimal of at most 15 digits reads back as v, it is the nearest 15-digit one,
 *     and "%.15g" prints it with its trailing zeros dropped;
 *   - else if any 16-digit one does, the nearest does ("%.16g"); else "%.17g" always does.
 * Subnormals (fewer significant bits) and powers of two (the interval below v is half the
 * one above) take the exact path: for each precision p = 1..17 both p-digit decimals that
 * bracket v are tried, the nearest first. Every answer is checked with strtod. */
#ifndef API_NUMTEXT_H
#define API_NUMTEXT_H

/* Bytes buf must hold (the longest text, "-2.2250738585072014e-308", is 24 with its NUL). */
#define API_NUMTEXT_MAX 32

/* Writes the text of v into buf (API_NUMTEXT_MAX bytes); returns its length. */
int api_numtext(double v, char *buf);

#endif
