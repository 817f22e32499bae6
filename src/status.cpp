// dffd: names of the status codes and of the error items.
#include "dffd/status.h"

extern "C" const char* dffd_status_str(dffd_status s) {
    switch (s) {
        case DFFD_OK: return "ok";
        case DFFD_ERR_INVALID_ARGUMENT: return "invalid argument";
        case DFFD_ERR_CAPACITY: return "capacity exceeded";
        case DFFD_ERR_DEGENERATE: return "degenerate input";
        case DFFD_ERR_NUMERIC: return "numeric failure";
        case DFFD_ERR_OUTSIDE: return "outside the convex hull";
        case DFFD_ERR_CORRUPT: return "corrupt data";
        case DFFD_ERR_STATE: return "call out of order";
    }
    return "unknown status";
}

extern "C" const char* dffd_error_item_str(uint32_t item) {
    switch (item) {
        case DFFD_ITEM_VERTEX: return "vertex";
        case DFFD_ITEM_TRIANGLE: return "triangle";
        case DFFD_ITEM_POINT: return "point";
        case DFFD_ITEM_OFFSET: return "byte";
        case DFFD_ITEM_VALUE: return "value";
        case DFFD_ITEM_COUNT: return "count";
    }
    return "";
}
