/* server/utf8.h - UTF-8 checks for what the service reads and echoes (RFC 3629: no
 * overlong forms, no surrogates, nothing past U+10FFFF). */
#ifndef SERVER_UTF8_H
#define SERVER_UTF8_H

#include <stddef.h>

/* Length of the valid UTF-8 prefix of s[0..n): n when all of it is valid, else the byte
 * offset of the first invalid or truncated sequence. */
size_t utf8_valid_prefix(const char *s, size_t n);

/* Copies the NUL-terminated src into dst (size cap > 0), cut so that it stays valid UTF-8:
 * never in the middle of a character; an invalid byte becomes '?'. */
void utf8_copy(char *dst, size_t cap, const char *src);

#endif
