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
 * How (three paths, every one exact):
 * - 1e-14 <= |v| < 2^53 (99% of a trajectory's values), significand not a power of two, a
 *   compiler with 128-bit integers: integer arithmetic only (api/numtext.c integer_path):
 *   the interval of decimals that read back as v, scaled by a power of ten, has exact
 *   128-bit ends; the shortest integers inside and the nearest of them follow. ~100 ns.
 * - other normal doubles whose significand is not a power of two: glibc's printf rounds
 *   exactly, so "%.16e" gives the nearest 17 digits (the interval is then symmetric about v
 *   and narrower than half a 15-digit step):
 *   if any decimal of at most 15 digits reads back as v, it is the nearest 15-digit one;
 *   else if any 16-digit one does, the nearest does; else the 17 digits do. The 16- and
 *   15-digit nearest are roundings of the 17 digits, checked against half an ulp (strtod
 *   when that cannot tell). ~600 ns.
 * - zero, subnormals (fewer significant bits) and powers of two (the interval below v is
 *   half the one above): for each precision p = 1..17 both p-digit decimals that bracket v
 *   are tried with strtod, the nearest first. */
#ifndef API_NUMTEXT_H
#define API_NUMTEXT_H

/* Bytes buf must hold (the longest text, "-2.2250738585072014e-308", is 24 with its NUL). */
#define API_NUMTEXT_MAX 32

/* Writes the text of v into buf (API_NUMTEXT_MAX bytes); returns its length. */
int api_numtext(double v, char *buf);

#endif
