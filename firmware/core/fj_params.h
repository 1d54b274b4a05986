/**
 * fj_params: every parameter of the core (fj_config_t) by name and by index.
 *
 * The table serves the command line (`--set controller.c1=40`), the Python bench and, with the
 * drive's own table (firmware/drive/fj_drive_config.h), the CAN parameter service. Values travel as
 * float; integer, boolean and enumerated parameters must then be whole numbers. Each entry carries
 * its valid range, unit and a one-line description, so a host can print a full, self-describing
 * parameter list. The entry type and fj_param_check/store/load serve any such table.
 */
#ifndef FJ_PARAMS_H
#define FJ_PARAMS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fj_config.h"
#include "fj_status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { FJ_PARAM_FLOAT = 0, FJ_PARAM_UINT = 1, FJ_PARAM_BOOL = 2, FJ_PARAM_ENUM = 3 } fj_param_type_t;

/** Range flags. */
#define FJ_PARAM_MIN_OPEN 1U /**< value must be > min (else >= min) */
#define FJ_PARAM_MAX_OPEN 2U /**< value must be < max (else <= max) */

/* 20 bytes an entry on a 32-bit MCU (without the text): the narrow fields last, packed together. */
typedef struct {
    const char *name; /**< "section.field", e.g. "controller.c1" */
    float min;
    float max;
    const char *choices;  /**< FJ_PARAM_ENUM: comma-separated names of 0, 1, ...; else "" */
#ifndef FJ_PARAMS_NO_TEXT /* a drive's image keeps no text it does not serve (fj_params.c) */
    const char *unit;     /**< "" when dimensionless */
    const char *doc;      /**< one line, with the paper's equation number where there is one */
#endif
    uint16_t offset; /**< offset of the field in its table's struct (fj_config_t for this one) */
    uint8_t type;    /**< fj_param_type_t */
    uint8_t flags;   /**< FJ_PARAM_MIN_OPEN | FJ_PARAM_MAX_OPEN */
} fj_param_info_t;

/* Units and one-line docs serve hosts (fj-drive --list-params, `flexjoint params`); a drive's image
 * defines FJ_PARAMS_NO_TEXT and keeps them (strings and pointers) out of its flash, where they were
 * the table's largest part (names and choices stay: the parameter service needs them). */
#ifdef FJ_PARAMS_NO_TEXT
#define FJ_PARAM_ENTRY(name, offset, type, min, max, flags, unit, choices, doc)                                        \
    {                                                                                                                  \
        name, min, max, choices, (uint16_t)(offset), (uint8_t)(type), (uint8_t)(flags)                                 \
    }
#else
#define FJ_PARAM_ENTRY(name, offset, type, min, max, flags, unit, choices, doc)                                        \
    {                                                                                                                  \
        name, min, max, choices, unit, doc, (uint16_t)(offset), (uint8_t)(type), (uint8_t)(flags)                      \
    }
#endif

/** Checks a value against an entry's type and range: FJ_ERR_UNKNOWN_PARAM for NULL. */
fj_status_t fj_param_check(const fj_param_info_t *info, float value);

/** Stores a (checked) value into the entry's field of base, the struct its table describes. */
void fj_param_store(const fj_param_info_t *info, void *base, float value);

/** Reads the entry's field of base as float. */
float fj_param_load(const fj_param_info_t *info, const void *base);

/** Number of parameters. */
uint32_t fj_param_count(void);

/** Entry at index, or NULL when index >= fj_param_count(). */
const fj_param_info_t *fj_param_info(uint32_t index);

/** a and b are the same name (both non-NULL). The tables' lookups use it rather than strcmp, whose
 *  word-at-a-time version in the MCU's C library is 732 bytes of flash for a few lookups at init. */
bool fj_name_equal(const char *a, const char *b);

/** Index of the parameter with this exact name, or FJ_ERR_UNKNOWN_PARAM. */
fj_status_t fj_param_find(const char *name, uint32_t *index);

/** Checks a value against the entry's type and range without storing it. */
fj_status_t fj_param_validate(uint32_t index, float value);

/** Validates and stores; on error the configuration is unchanged. */
fj_status_t fj_param_set(fj_config_t *cfg, uint32_t index, float value);

/** Reads a parameter as float. */
fj_status_t fj_param_get(const fj_config_t *cfg, uint32_t index, float *value);

#ifdef __cplusplus
}
#endif

#endif /* FJ_PARAMS_H */
