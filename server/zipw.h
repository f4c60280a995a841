/* server/zipw.h - a zip archive produced as a pull stream (GET /v1/runs/{id}/bundle.zip).
 *
 * DESIGN
 * Entries are sources (a copy of a buffer, or a file read when its turn comes), listed
 * first and then read out in bounded chunks by zipw_read, for an MHD content-reader
 * callback: a bundle of any size costs one input and one output buffer, never the
 * archive in memory. Each entry is deflated by zlib (raw deflate, method 8) and written
 * with a data descriptor (general purpose flag bit 3, APPNOTE 4.3.9), so neither its CRC
 * nor its sizes are needed before its data; the central directory follows the last
 * entry. Names are UTF-8 (flag bit 11). No ZIP64: each entry and the whole archive must
 * stay below 4 GiB (a larger file fails the stream); run trajectories are bounded far
 * below that by --max-trajectory-mb.
 */
#ifndef SERVER_ZIPW_H
#define SERVER_ZIPW_H

#include <stddef.h>
#include <sys/types.h>

typedef struct zipw zipw;

zipw *zipw_new(double mtime_unix_s);
/* Adds an entry holding a copy of data. 0, or -1 (no memory, too many entries). */
int zipw_add_mem(zipw *z, const char *name, const void *data, size_t len);
/* Adds an entry read from path when the stream reaches it (taken as it is then). */
int zipw_add_file(zipw *z, const char *name, const char *path);
/* Adds an entry read from a pull stream (read gives up to max bytes, 0 at its end, -1 on
 * an error) when the stream reaches it; close(user) when the archive is freed (also when
 * this fails: -1). */
int zipw_add_stream(zipw *z, const char *name, ssize_t (*read)(void *user, char *buf, size_t max),
                    void (*close)(void *user), void *user);
/* Copies up to max bytes of the archive; 0 at its end, -1 on an error (a file that
 * cannot be read, or past 4 GiB). */
ssize_t zipw_read(zipw *z, char *buf, size_t max);
void zipw_free(zipw *z);

#endif
