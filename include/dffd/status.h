/* dffd: status codes shared by every module of the core, and the one form of error detail.
 *
 * The core never throws, never exits, never prints: every fallible call returns a dffd_status.
 * 0 is success; errors are negative. dffd_status_str gives a static, human-readable name.
 *
 * Error detail. A call that can say more than its status about what was wrong with its input
 * (the freeze, the binding stream, the control mesh) takes a last argument `dffd_error* err`.
 * NULL is allowed (no detail). Otherwise the call clears *err on entry (status DFFD_OK, message
 * "ok", no items) and fills it on failure: the status it returns, a static message naming the
 * problem ("non-manifold edge", "checksum mismatch (the file is corrupt)", ...; its status's
 * name when there is nothing more to say) and up to two positions in the caller's input, each
 * with what it is (item, item2: a dffd_error_item) and its value (index, index2). The header of
 * each call lists its messages and what their items name. Nothing in *err points into the
 * caller's memory or the object's: it stays valid after either is gone.
 */
#ifndef DFFD_STATUS_H
#define DFFD_STATUS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum dffd_status {
    DFFD_OK = 0,
    DFFD_ERR_INVALID_ARGUMENT = -1, /* NULL pointer, NaN/Inf coordinate, index out of range, bad option */
    DFFD_ERR_CAPACITY = -2,         /* a limit given at init (or the arena) is too small for the input */
    DFFD_ERR_DEGENERATE = -3,       /* degenerate geometry: fewer than 4 affinely independent points, zero-area facet, ... */
    DFFD_ERR_NUMERIC = -4,          /* a numeric failure the input did not announce (non-finite result, no convergence of a walk) */
    DFFD_ERR_OUTSIDE = -5,          /* a query point lies outside (or on the boundary of) the convex hull */
    DFFD_ERR_CORRUPT = -6,          /* a serialized object (binding) is truncated, has a bad checksum or an unknown version */
    DFFD_ERR_STATE = -7             /* call out of order (object not initialised, not built) */
} dffd_status;

/* Static string naming the status ("ok", "capacity exceeded", ...). Never NULL. */
const char* dffd_status_str(dffd_status s);

/* What an error's index (or index2) is: a 0-based position in the caller's input, or a value. */
typedef enum dffd_error_item {
    DFFD_ITEM_NONE = 0,     /* nothing (the index is 0) */
    DFFD_ITEM_VERTEX = 1,   /* a vertex of the caller's mesh or model */
    DFFD_ITEM_TRIANGLE = 2, /* a triangle of the caller's mesh or model */
    DFFD_ITEM_POINT = 3,    /* a point of one of the caller's point arrays (a control point, ...) */
    DFFD_ITEM_OFFSET = 4,   /* a byte offset in the caller's stream */
    DFFD_ITEM_VALUE = 5,    /* a value the caller gave (a vertex index a triangle holds, a count
                               asked for) */
    DFFD_ITEM_COUNT = 6     /* a count the input has (what bounds such a value) */
} dffd_error_item;

typedef struct dffd_error {
    dffd_status status;  /* what the call returned */
    const char* message; /* static, never NULL after a call: what was wrong ("ok": nothing) */
    uint32_t item;       /* dffd_error_item: what index is */
    uint32_t item2;      /* dffd_error_item: what index2 is (DFFD_ITEM_NONE: nothing) */
    uint64_t index;      /* the position (or value) item names; 0 for DFFD_ITEM_NONE */
    uint64_t index2;     /* the same for item2 */
} dffd_error;

/* Static name of an item ("vertex", "triangle", "point", "byte", "value", "count"; "" for
 * DFFD_ITEM_NONE and unknown items). Never NULL. */
const char* dffd_error_item_str(uint32_t item);

#ifdef __cplusplus
}
#endif

#endif
