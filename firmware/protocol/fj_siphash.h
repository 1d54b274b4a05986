/**
 * fj_siphash: SipHash-2-4, the keyed pseudo-random function of J.-P. Aumasson and D. J. Bernstein,
 * "SipHash: a fast short-input PRF" (INDOCRYPT 2012), as their paper specifies it: a 128-bit key
 * k = k0 || k1 (two little-endian 64-bit words), the message in little-endian 64-bit words with
 * the length (mod 256) in the last byte of the final word, 2 SipRounds per word (c = 2) and 4 in
 * the finalization (d = 4), a 64-bit result.
 *
 * It is the MAC primitive of flexjoint's authenticated frames (fj_secoc.h; the choice against
 * AES-128-CMAC, with its measured cost on Cortex-M4F, is in docs/authentication.md). Its
 * arithmetic is add, rotate and xor on 64-bit words only: no table, no branch on key or data, so
 * its time depends on the message length alone. The key's words are kept in the caller's
 * fj_siphash_key_t (no copy anywhere else); fj_siphash_key_wipe clears it.
 *
 * Checked against the paper's appendix vector and the 64 reference vectors (key 00 01 .. 0f,
 * messages 00, 00 01, .., 00 .. 3e) in protocol/vectors/siphash.json, by tests/c/protocol (the
 * vectors of 8 to 15 bytes through fj_siphash24_words too) and by the Python twin
 * (flexjoint.can.secoc.siphash24).
 *
 * Pure C99, no allocation, no I/O.
 */
#ifndef FJ_SIPHASH_H
#define FJ_SIPHASH_H

#include <stddef.h>
#include <stdint.h>

#define FJ_SIPHASH_KEY_BYTES 16U /**< key length in bytes */

/** A SipHash key as its two little-endian 64-bit words. Caller-owned; treat as secret. */
typedef struct {
    uint64_t k0; /**< key bytes 0 .. 7 */
    uint64_t k1; /**< key bytes 8 .. 15 */
} fj_siphash_key_t;

/** Loads the 16 key bytes (k0 = bytes 0 .. 7, k1 = bytes 8 .. 15, little-endian). */
void fj_siphash_key_init(fj_siphash_key_t *key, const uint8_t bytes[FJ_SIPHASH_KEY_BYTES]);

/** Overwrites the key with zeros (through a volatile pointer, so the stores are kept). */
void fj_siphash_key_wipe(fj_siphash_key_t *key);

/**
 * SipHash-2-4 of len bytes at msg (msg may be NULL when len is 0). The 8 output bytes of the
 * reference implementation are this value's little-endian bytes. A NULL key, or a NULL msg with
 * len > 0, returns 0.
 */
uint64_t fj_siphash24(const fj_siphash_key_t *key, const uint8_t *msg, size_t len);

/**
 * SipHash-2-4 of a message of 8 to 15 bytes given as its two 64-bit words, as the paper splits it:
 * m0 = bytes 0 .. 7, m1 = the final word, bytes 8 .. len - 1 in its low bytes (little-endian) and
 * len in its most significant byte. Equal to fj_siphash24 of those bytes; for a caller that builds
 * a message of a fixed shape from its fields (fj_secoc_mac's 14 bytes) with no buffer and no byte
 * loop. A NULL key returns 0.
 */
uint64_t fj_siphash24_words(const fj_siphash_key_t *key, uint64_t m0, uint64_t m1);

#endif /* FJ_SIPHASH_H */
