/**
 * fj_secoc: authenticated CAN frames in the style of AUTOSAR SecOC: a truncated MAC over
 * (CAN ID, payload, freshness value) under a pre-shared 128-bit key, and the freshness manager
 * (one monotonic 32-bit counter per direction, its truncated form in the frame, its
 * reconstruction at the receiver, and an authenticated resync). Design, threat model and the
 * figures behind every length: docs/authentication.md.
 *
 * Secured frame = payload (0 .. FJ_SECOC_MAX_PAYLOAD bytes) followed by a 4-byte trailer:
 *   trailer[0] [7:4]  FV: the low FJ_SECOC_FV_BITS (4) bits of the 32-bit freshness counter F
 *   trailer[0] [3:0]  MAC bits 27 .. 24
 *   trailer[1 .. 3]   MAC bits 23 .. 0 (big-endian)
 * MAC = the 28 most significant bits of SipHash-2-4 (fj_siphash.h) over the data to
 * authenticate: CAN ID (11 bits, as 2 bytes little-endian) || payload || F (4 bytes LE). The
 * payload's length follows from the message's (SipHash encodes it), so no two (ID, payload, F)
 * give the same message.
 *
 * Sender (fj_secoc_tx_t): every secured frame uses the next counter value, last + 1. When last
 * is 2^32 - 1 the sender is EXHAUSTED: nothing more is sent under this key (at one frame per
 * millisecond that is 49.7 days of frames; a new key starts again).
 *
 * Receiver (fj_secoc_rx_t, one per direction), fj_secoc_verify:
 *   - not synced (after init)           -> NOT_SYNCED; no MAC is computed
 *   - len > FJ_SECOC_MAX_PAYLOAD        -> BAD_LENGTH
 *   - F = the one value in (H, H + 16] whose low 4 bits are FV, H the highest accepted;
 *     F - H > window (or F would pass 2^32 - 1) -> STALE; no MAC is computed. With window W
 *                                          (1 .. 16), a frame of the last 16 - W accepted
 *                                          (a replay, a late duplicate) is STALE, and so is a
 *                                          frame after W or more lost ones (then resync)
 *   - MAC over F wrong                  -> BAD_MAC (forged, corrupted, another key, or a replay
 *                                          older than the last 16 - W frames)
 *   - otherwise                         -> OK; H = F
 *   Only OK changes the state: no refused frame moves H, so none can desync the receiver.
 *
 * Resync, authenticated both ways and bound to a challenge so that no recorded exchange can be
 * replayed (the receiver arms one challenge at a time; the nonce is the caller's, e.g. from the
 * MCU's TRNG, and must not repeat under a key):
 *   1. receiver, fj_secoc_rx_challenge: ResyncRequest payload = nonce (4 bytes LE) || H (4 bytes LE,
 *      0 if not synced), trailer with FV 0 and the MAC over (request ID, payload, F = 0);
 *   2. sender, fj_secoc_tx_answer: checks that MAC, moves its counter to max(last, H) + 1 and
 *      sends it in Resync: payload = F (4 bytes LE) || nonce (4 bytes LE), trailer as any frame
 *      (FV = F's low bits, MAC over F). A replayed old request costs the sender one counter
 *      value and cannot move it back;
 *   3. receiver, fj_secoc_rx_resync: BAD_LENGTH (payload not 8 bytes), BAD_CHALLENGE (no challenge
 *      armed, or another nonce), BAD_MAC (MAC, or FV not F's low bits), STALE (synced and
 *      F <= H), else OK: H = F, synced, challenge used up.
 *
 * The status values are shared with the Python twin (flexjoint.can.secoc), and
 * protocol/vectors/secoc.json is run by both. Secret: the key words inside the state objects
 * (fj_secoc_tx_wipe / fj_secoc_rx_wipe clear them). Pure C99, no allocation, no I/O; the MAC
 * check is a single word comparison, with no early exit on the first differing bit.
 */
#ifndef FJ_SECOC_H
#define FJ_SECOC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fj_siphash.h"

#define FJ_SECOC_FV_BITS       4U  /**< freshness bits carried in a frame */
#define FJ_SECOC_FV_MOD        16U /**< 2^FJ_SECOC_FV_BITS */
#define FJ_SECOC_MAC_BITS      28U /**< truncated MAC bits carried in a frame */
#define FJ_SECOC_TRAILER_BYTES 4U  /**< FV + MAC after the payload */
#define FJ_SECOC_MAX_PAYLOAD   60U /**< a 64-byte CAN FD frame minus the trailer */
#define FJ_SECOC_RESYNC_BYTES  8U  /**< payload of ResyncRequest and Resync */
#define FJ_SECOC_WINDOW_MAX    16U /**< largest receiver window (any FV) */
#define FJ_SECOC_MAC_MASK      0x0FFFFFFFUL

typedef enum {
    FJ_SECOC_OK = 0,            /**< authentic and fresh: use it */
    FJ_SECOC_BAD_MAC = 1,       /**< MAC mismatch: forged, corrupted, or another key */
    FJ_SECOC_STALE = 2,         /**< freshness not ahead of the highest accepted within the window */
    FJ_SECOC_NOT_SYNCED = 3,    /**< the receiver has no freshness yet: resync first */
    FJ_SECOC_BAD_LENGTH = 4,    /**< payload too long (or a resync payload not 8 bytes), or NULL */
    FJ_SECOC_BAD_CHALLENGE = 5, /**< a Resync that answers no armed challenge */
    FJ_SECOC_EXHAUSTED = 6      /**< the sender's counter is at 2^32 - 1: a new key is needed */
} fj_secoc_status_t;

/** Sender state of one direction. Caller-owned; holds the key. */
typedef struct {
    fj_siphash_key_t key;
    uint32_t last; /**< freshness of the last secured frame (0: none yet) */
} fj_secoc_tx_t;

/** Receiver state of one direction. Caller-owned; holds the key. */
typedef struct {
    fj_siphash_key_t key;
    uint32_t highest; /**< highest accepted freshness (valid when synced) */
    uint32_t nonce;   /**< the armed challenge (valid when armed) */
    uint8_t window;   /**< largest accepted F - highest, 1 .. 16 */
    bool synced;
    bool armed;
    fj_secoc_status_t status; /**< result of the last verify or resync */
} fj_secoc_rx_t;

/** The 28-bit MAC of (can_id, payload[0 .. len-1], freshness); 0 for a NULL argument. */
uint32_t fj_secoc_mac(const fj_siphash_key_t *key, uint16_t can_id, const uint8_t *payload, size_t len,
                      uint32_t freshness);

/** Starts a sender with the key bytes; its next frame uses freshness last + 1 (0: a new key). */
void fj_secoc_tx_init(fj_secoc_tx_t *tx, const uint8_t key[FJ_SIPHASH_KEY_BYTES], uint32_t last);

/** Clears the sender's key. */
void fj_secoc_tx_wipe(fj_secoc_tx_t *tx);

/**
 * Secures one frame: uses freshness last + 1 and writes the trailer. OK, BAD_LENGTH (len >
 * FJ_SECOC_MAX_PAYLOAD or a NULL pointer) or EXHAUSTED; nothing is written or counted unless OK.
 */
fj_secoc_status_t fj_secoc_protect(fj_secoc_tx_t *tx, uint16_t can_id, const uint8_t *payload, size_t len,
                                   uint8_t trailer[FJ_SECOC_TRAILER_BYTES]);

/**
 * Answers a ResyncRequest (request_id, request[8], request_trailer) with a Resync frame under resync_id
 * (resync[8], resync_trailer): OK, BAD_LENGTH, BAD_MAC (the request is not authentic: nothing is
 * written, the counter is unchanged) or EXHAUSTED.
 */
fj_secoc_status_t fj_secoc_tx_answer(fj_secoc_tx_t *tx, uint16_t request_id, const uint8_t *request, size_t request_len,
                                     const uint8_t request_trailer[FJ_SECOC_TRAILER_BYTES], uint16_t resync_id,
                                     uint8_t resync[FJ_SECOC_RESYNC_BYTES],
                                     uint8_t resync_trailer[FJ_SECOC_TRAILER_BYTES]);

/** Starts a receiver, not synced, no challenge armed; window is clamped to 1 .. 16. */
void fj_secoc_rx_init(fj_secoc_rx_t *rx, const uint8_t key[FJ_SIPHASH_KEY_BYTES], uint8_t window);

/** Clears the receiver's key. */
void fj_secoc_rx_wipe(fj_secoc_rx_t *rx);

/** Checks one secured frame (payload, len, its trailer); see the table above. */
fj_secoc_status_t fj_secoc_verify(fj_secoc_rx_t *rx, uint16_t can_id, const uint8_t *payload, size_t len,
                                  const uint8_t trailer[FJ_SECOC_TRAILER_BYTES]);

/**
 * Arms the challenge nonce (replacing any armed one) and writes the ResyncRequest under
 * request_id (request[8], request_trailer). The receiver's state is otherwise unchanged.
 */
void fj_secoc_rx_challenge(fj_secoc_rx_t *rx, uint32_t nonce, uint16_t request_id,
                           uint8_t request[FJ_SECOC_RESYNC_BYTES], uint8_t request_trailer[FJ_SECOC_TRAILER_BYTES]);

/** Checks a Resync frame against the armed challenge; see the resync steps above. */
fj_secoc_status_t fj_secoc_rx_resync(fj_secoc_rx_t *rx, uint16_t resync_id, const uint8_t *resync, size_t len,
                                     const uint8_t trailer[FJ_SECOC_TRAILER_BYTES]);

/** A short name, e.g. "BAD_MAC"; "?" for a value that is not a status. Never NULL. */
const char *fj_secoc_status_name(fj_secoc_status_t status);

#endif /* FJ_SECOC_H */
