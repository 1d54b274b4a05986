#include "fj_status.h"

const char *fj_status_str(fj_status_t status)
{
    switch (status) {
    case FJ_OK:
        return "ok";
    case FJ_ERR_NULL:
        return "a required pointer is NULL";
    case FJ_ERR_NOT_FINITE:
        return "value is NaN or infinite";
    case FJ_ERR_RANGE:
        return "outside its documented range";
    case FJ_ERR_UNSTABLE:
        return "the discretisation would be unstable at this sample time";
    case FJ_ERR_UNKNOWN_PARAM:
        return "no such parameter";
    case FJ_ERR_NOT_INTEGER:
        return "must be a whole number";
    case FJ_ERR_NUMERIC:
        return "the controller produced a non-finite value";
    case FJ_ERR_NOT_READY:
        return "not initialised";
    }
    return "unknown status";
}
