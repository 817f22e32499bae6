// dffd internal: filling a caller's dffd_error (include/dffd/status.h describes the record).
//
// A call that reports detail is a public wrapper around an internal function that returns its
// status through dffd::fail where it knows what was wrong:
//
//     dffd_status dffd_x(..., dffd_error* err) {
//         dffd::error_clear(err);
//         return dffd::error_finish(err, x(..., err));
//     }
//
// error_finish names a failure that said nothing more with its status, so the record always
// agrees with the status returned.
#ifndef DFFD_ERROR_H
#define DFFD_ERROR_H

#include "dffd/status.h"

namespace dffd {

inline void error_clear(dffd_error* e) {
    if (!e) return;
    e->status = DFFD_OK;
    e->message = "ok";
    e->item = e->item2 = DFFD_ITEM_NONE;
    e->index = e->index2 = 0;
}

// Records the failure st in e (if not NULL) and returns st.
inline dffd_status fail(dffd_error* e, dffd_status st, const char* message,
                        dffd_error_item item = DFFD_ITEM_NONE, uint64_t index = 0,
                        dffd_error_item item2 = DFFD_ITEM_NONE, uint64_t index2 = 0) {
    if (!e) return st;
    e->status = st;
    e->message = message;
    e->item = item;
    e->index = index;
    e->item2 = item2;
    e->index2 = index2;
    return st;
}

// The call's last word: st, with e naming it by its status if nothing more was recorded.
inline dffd_status error_finish(dffd_error* e, dffd_status st) {
    if (!e) return st;
    if (st == DFFD_OK) {
        error_clear(e);
    } else if (e->status != st) {
        fail(e, st, dffd_status_str(st));
    }
    return st;
}

}  // namespace dffd

#endif
