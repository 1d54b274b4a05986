/**
 * fj_unwrap: rebuilds a multi-turn int32 count from the wrapping low bits sent on the bus.
 *
 * The Sensor frame carries only the low 20 bits of each encoder count (FJ_PROTO_COUNT_BITS).
 * Between two updates the count must change by less than half the wrap, 2^(bits-1) counts
 * (2^19 = 128 revolutions of a 4096-count encoder, per frame); then
 *     value += sign_extend((raw - last_raw) mod 2^bits)
 * is exact, lost frames included. The first update adopts sign_extend(raw): the reconstructed
 * count equals the true one if that started within [-2^(bits-1), 2^(bits-1)). value itself
 * wraps modulo 2^32 (two's complement), like a 32-bit hardware counter.
 * Python twin: flexjoint.can.protocol.Unwrapper; protocol/vectors/unwrap.json is run by both.
 */
#ifndef FJ_UNWRAP_H
#define FJ_UNWRAP_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    uint32_t value;    /**< reconstructed count, as two's complement bits */
    uint32_t last_raw; /**< low bits of the previous update */
    uint32_t mask;     /**< 2^bits - 1 */
    uint8_t bits;      /**< wrap width, 2 .. 32 */
    bool started;
} fj_unwrap_t;

/** Starts an unwrapper for bits-wide wrapping counts; bits is clamped to 2 .. 32. */
void fj_unwrap_init(fj_unwrap_t *u, uint8_t bits);

/** Feeds one received count (only its low bits are used) and returns the multi-turn count. */
int32_t fj_unwrap_update(fj_unwrap_t *u, int32_t raw);

/** The current multi-turn count (0 before the first update). */
int32_t fj_unwrap_value(const fj_unwrap_t *u);

/** Sign-extends the low bits of raw (2 .. 32) to int32. */
int32_t fj_sign_extend(uint32_t raw, uint8_t bits);

#endif /* FJ_UNWRAP_H */
