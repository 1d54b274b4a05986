/**
 * fj_status: error codes of the flexjoint core.
 *
 * Every function that can fail returns an fj_status_t; FJ_OK is zero. Nothing in the core asserts,
 * allocates or prints: a caller turns a status into a message with fj_status_str().
 */
#ifndef FJ_STATUS_H
#define FJ_STATUS_H

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    FJ_OK = 0,
    FJ_ERR_NULL = 1,          /**< a required pointer was NULL */
    FJ_ERR_NOT_FINITE = 2,    /**< a value was NaN or infinite */
    FJ_ERR_RANGE = 3,         /**< a parameter is outside its documented range */
    FJ_ERR_UNSTABLE = 4,      /**< sample time and gains make a discretisation unstable */
    FJ_ERR_UNKNOWN_PARAM = 5, /**< no parameter with that index or name */
    FJ_ERR_NOT_INTEGER = 6,   /**< an integer, boolean or enumerated parameter got a fraction */
    FJ_ERR_NUMERIC = 7,       /**< the controller produced a non-finite value (latched as a fault) */
    FJ_ERR_NOT_READY = 8      /**< the object was not initialised successfully */
} fj_status_t;

/** A short English description of a status, e.g. "outside its documented range". Never NULL. */
const char *fj_status_str(fj_status_t status);

#ifdef __cplusplus
}
#endif

#endif /* FJ_STATUS_H */
