/**
 * bench_aes_cmac: AES-128 (FIPS-197) and AES-CMAC (RFC 4493 / NIST SP 800-38B), kept in the
 * benchmark only, as the measured comparison behind the MAC primitive's choice
 * (docs/authentication.md; the protocol library uses SipHash-2-4, fj_siphash.h).
 *
 * The cheapest straightforward software AES for a Cortex-M4F: byte-oriented, one 256-byte S-box
 * table in flash, ShiftRows folded into SubBytes, MixColumns with a branch-free xtime; round
 * keys and the CMAC subkeys K1, K2 computed once at init. Its S-box lookups are indexed by
 * secret bytes: constant-time only on a part whose flash and SRAM have no cache (on an STM32G4
 * the flash ART accelerator caches), so a deployable AES would be a bitsliced one, slower still.
 * tests/c/protocol/test_bench_aes_cmac.c checks it against FIPS-197 Appendix C.1 and RFC 4493's
 * four examples. Pure C99, no allocation, no I/O.
 */
#ifndef BENCH_AES_CMAC_H
#define BENCH_AES_CMAC_H

#include <stddef.h>
#include <stdint.h>

#define BENCH_AES_BLOCK 16U

typedef struct {
    uint8_t round_keys[176]; /**< the 11 round keys of AES-128 */
    uint8_t k1[BENCH_AES_BLOCK];
    uint8_t k2[BENCH_AES_BLOCK];
} bench_cmac_t;

/** Expands the key and derives K1, K2 (RFC 4493 section 2.3). */
void bench_cmac_init(bench_cmac_t *ctx, const uint8_t key[BENCH_AES_BLOCK]);

/** One AES-128 block encryption with expanded round keys (in and out may be the same). */
void bench_aes128_encrypt(const uint8_t round_keys[176], const uint8_t in[BENCH_AES_BLOCK],
                          uint8_t out[BENCH_AES_BLOCK]);

/** AES-CMAC of len bytes at msg (RFC 4493 section 2.4): the full 128-bit tag. */
void bench_cmac(const bench_cmac_t *ctx, const uint8_t *msg, size_t len, uint8_t tag[BENCH_AES_BLOCK]);

#endif /* BENCH_AES_CMAC_H */
