/**
 * fj_e2e: end-to-end protection of CAN frames in the style of AUTOSAR E2E Profile 1.
 *
 * Frame header (every flexjoint frame, see protocol/README.md):
 *   byte 0        CRC-8 SAE J1850 (poly 0x1D, init 0xFF, final xor 0xFF) computed over
 *                 data-ID low byte, data-ID high byte, then bytes 1 .. len-1 (not byte 0);
 *   byte 1 [3:0]  alive counter, +1 per transmission, 0 .. 15, wrapping 15 -> 0.
 * The data ID is the frame's 11-bit CAN ID (P1 "DATAID_BOTH"), so a frame replayed under another
 * ID or node fails the CRC. Deviation from P1: the counter uses all 16 values (P1 stops at 14).
 *
 * Receiver (fj_e2e_check), called once per received frame, or with data == NULL once per
 * period in which no frame arrived:
 *   - data == NULL                       -> NO_NEW_DATA; the accepted jump grows by one (the
 *                                           sender kept counting), up to 15
 *   - CRC mismatch (or len < 2)          -> WRONG_CRC; state unchanged
 *   - first valid frame after init       -> INITIAL; counter adopted
 *   - delta = (counter - last) mod 16:
 *       0                                -> REPEATED; state unchanged
 *       1                                -> OK
 *       2 .. max_delta                   -> OK_SOME_LOST (rx->lost = delta - 1)
 *       otherwise                        -> WRONG_SEQUENCE; the counter is adopted (resync), so
 *                                           the next in-order frame is OK again
 *   After OK, OK_SOME_LOST, INITIAL and WRONG_SEQUENCE the accepted jump is reset to max_delta.
 * Only OK, OK_SOME_LOST and INITIAL carry usable data (fj_e2e_status_usable).
 * The status values are AUTOSAR's E2E_P01STATUS_* codes; emulator/flexjoint/can/protocol.py uses
 * the same numbers, and protocol/vectors/e2e.json is run by both.
 *
 * Pure C99, no allocation, no I/O; every function is reentrant on distinct state objects.
 */
#ifndef FJ_E2E_H
#define FJ_E2E_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define FJ_E2E_COUNTER_MASK    0x0FU /**< alive counter bits in byte 1 */
#define FJ_E2E_MAX_DELTA_LIMIT 15U   /**< largest meaningful max_delta */

typedef enum {
    FJ_E2E_OK = 0x00,            /**< next frame in sequence */
    FJ_E2E_NO_NEW_DATA = 0x01,   /**< called without a frame */
    FJ_E2E_WRONG_CRC = 0x02,     /**< CRC mismatch: frame corrupted or not for this data ID */
    FJ_E2E_INITIAL = 0x04,       /**< first valid frame since init */
    FJ_E2E_REPEATED = 0x08,      /**< same counter as the last accepted frame */
    FJ_E2E_OK_SOME_LOST = 0x20,  /**< counter jumped by 2 .. max_delta */
    FJ_E2E_WRONG_SEQUENCE = 0x40 /**< counter jumped further (or went backwards) */
} fj_e2e_status_t;

/** Sender state: the next alive counter to use. */
typedef struct {
    uint8_t counter;
} fj_e2e_tx_t;

/** Receiver state of one data ID (one CAN ID). */
typedef struct {
    uint8_t max_delta_init; /**< configured largest accepted jump, 1 .. 15 */
    uint8_t max_delta;      /**< currently accepted jump (grows on NO_NEW_DATA) */
    uint8_t last_counter;   /**< counter of the last accepted frame */
    uint8_t lost;           /**< frames lost before the last OK_SOME_LOST (else 0) */
    bool waiting_first;     /**< no valid frame seen since init */
    fj_e2e_status_t status; /**< result of the last check */
} fj_e2e_rx_t;

/** CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xor 0xFF) of len bytes; "123456789" gives 0x4B. */
uint8_t fj_crc8_sae_j1850(const uint8_t *data, size_t len);

/** The E2E CRC of a frame: over data_id low, data_id high, data[1 .. len-1]. len >= 1. */
uint8_t fj_e2e_crc(uint16_t data_id, const uint8_t *data, size_t len);

/** Starts a sender at counter 0. */
void fj_e2e_tx_init(fj_e2e_tx_t *tx);

/** Returns the counter for the next frame and advances (0 .. 15, wrapping). */
uint8_t fj_e2e_tx_next(fj_e2e_tx_t *tx);

/**
 * Writes the counter (low nibble of data[1], high nibble kept) and then the CRC (data[0]).
 * len >= 2, else nothing is written.
 */
void fj_e2e_protect(uint16_t data_id, uint8_t counter, uint8_t *data, size_t len);

/** Resets a receiver: the next valid frame is INITIAL. max_delta is clamped to 1 .. 15. */
void fj_e2e_rx_init(fj_e2e_rx_t *rx, uint8_t max_delta);

/** Checks one received frame (or data == NULL: none this period); see the table above. */
fj_e2e_status_t fj_e2e_check(fj_e2e_rx_t *rx, uint16_t data_id, const uint8_t *data, size_t len);

/** True for OK, OK_SOME_LOST and INITIAL: the frame's data may be used. */
bool fj_e2e_status_usable(fj_e2e_status_t status);

/** A short name, e.g. "OK_SOME_LOST"; "?" for a value that is not a status. Never NULL. */
const char *fj_e2e_status_name(fj_e2e_status_t status);

#endif /* FJ_E2E_H */
