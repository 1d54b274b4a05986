/* bench_aes_cmac: AES-128 and AES-CMAC from FIPS-197 and RFC 4493; see bench_aes_cmac.h. */
#include "bench_aes_cmac.h"

#include <string.h>

/* FIPS-197 Figure 7: the S-box. */
static const uint8_t sbox[256] = {
    0x63, 0x7c, 0x77, 0x7b, 0xf2, 0x6b, 0x6f, 0xc5, 0x30, 0x01, 0x67, 0x2b, 0xfe, 0xd7, 0xab, 0x76, 0xca, 0x82, 0xc9,
    0x7d, 0xfa, 0x59, 0x47, 0xf0, 0xad, 0xd4, 0xa2, 0xaf, 0x9c, 0xa4, 0x72, 0xc0, 0xb7, 0xfd, 0x93, 0x26, 0x36, 0x3f,
    0xf7, 0xcc, 0x34, 0xa5, 0xe5, 0xf1, 0x71, 0xd8, 0x31, 0x15, 0x04, 0xc7, 0x23, 0xc3, 0x18, 0x96, 0x05, 0x9a, 0x07,
    0x12, 0x80, 0xe2, 0xeb, 0x27, 0xb2, 0x75, 0x09, 0x83, 0x2c, 0x1a, 0x1b, 0x6e, 0x5a, 0xa0, 0x52, 0x3b, 0xd6, 0xb3,
    0x29, 0xe3, 0x2f, 0x84, 0x53, 0xd1, 0x00, 0xed, 0x20, 0xfc, 0xb1, 0x5b, 0x6a, 0xcb, 0xbe, 0x39, 0x4a, 0x4c, 0x58,
    0xcf, 0xd0, 0xef, 0xaa, 0xfb, 0x43, 0x4d, 0x33, 0x85, 0x45, 0xf9, 0x02, 0x7f, 0x50, 0x3c, 0x9f, 0xa8, 0x51, 0xa3,
    0x40, 0x8f, 0x92, 0x9d, 0x38, 0xf5, 0xbc, 0xb6, 0xda, 0x21, 0x10, 0xff, 0xf3, 0xd2, 0xcd, 0x0c, 0x13, 0xec, 0x5f,
    0x97, 0x44, 0x17, 0xc4, 0xa7, 0x7e, 0x3d, 0x64, 0x5d, 0x19, 0x73, 0x60, 0x81, 0x4f, 0xdc, 0x22, 0x2a, 0x90, 0x88,
    0x46, 0xee, 0xb8, 0x14, 0xde, 0x5e, 0x0b, 0xdb, 0xe0, 0x32, 0x3a, 0x0a, 0x49, 0x06, 0x24, 0x5c, 0xc2, 0xd3, 0xac,
    0x62, 0x91, 0x95, 0xe4, 0x79, 0xe7, 0xc8, 0x37, 0x6d, 0x8d, 0xd5, 0x4e, 0xa9, 0x6c, 0x56, 0xf4, 0xea, 0x65, 0x7a,
    0xae, 0x08, 0xba, 0x78, 0x25, 0x2e, 0x1c, 0xa6, 0xb4, 0xc6, 0xe8, 0xdd, 0x74, 0x1f, 0x4b, 0xbd, 0x8b, 0x8a, 0x70,
    0x3e, 0xb5, 0x66, 0x48, 0x03, 0xf6, 0x0e, 0x61, 0x35, 0x57, 0xb9, 0x86, 0xc1, 0x1d, 0x9e, 0xe1, 0xf8, 0x98, 0x11,
    0x69, 0xd9, 0x8e, 0x94, 0x9b, 0x1e, 0x87, 0xe9, 0xce, 0x55, 0x28, 0xdf, 0x8c, 0xa1, 0x89, 0x0d, 0xbf, 0xe6, 0x42,
    0x68, 0x41, 0x99, 0x2d, 0x0f, 0xb0, 0x54, 0xbb, 0x16,
};

/* Multiplication by x in GF(2^8) modulo x^8 + x^4 + x^3 + x + 1, without a branch. */
static uint8_t xtime(uint8_t b) { return (uint8_t)((uint8_t)(b << 1U) ^ (uint8_t)(0x1BU & (uint8_t)(0U - (b >> 7U)))); }

/* FIPS-197 section 5.2, Nk = 4. */
static void expand_key(const uint8_t key[BENCH_AES_BLOCK], uint8_t rk[176])
{
    uint8_t rcon = 0x01U;
    memcpy(rk, key, BENCH_AES_BLOCK);
    for (unsigned i = 16U; i < 176U; i += 4U) {
        uint8_t t[4] = {rk[i - 4U], rk[i - 3U], rk[i - 2U], rk[i - 1U]};
        if ((i % 16U) == 0U) { /* RotWord, SubWord, Rcon */
            const uint8_t t0 = t[0];
            t[0] = (uint8_t)(sbox[t[1]] ^ rcon);
            t[1] = sbox[t[2]];
            t[2] = sbox[t[3]];
            t[3] = sbox[t0];
            rcon = xtime(rcon);
        }
        for (unsigned j = 0U; j < 4U; ++j) {
            rk[i + j] = (uint8_t)(rk[i + j - 16U] ^ t[j]);
        }
    }
}

/* MixColumns of one column (FIPS-197 section 5.1.3) and AddRoundKey, on 4 bytes. */
static void mix_column(const uint8_t a[4], const uint8_t k[4], uint8_t out[4])
{
    const uint8_t all = (uint8_t)(a[0] ^ a[1] ^ a[2] ^ a[3]);
    out[0] = (uint8_t)(a[0] ^ all ^ xtime((uint8_t)(a[0] ^ a[1])) ^ k[0]);
    out[1] = (uint8_t)(a[1] ^ all ^ xtime((uint8_t)(a[1] ^ a[2])) ^ k[1]);
    out[2] = (uint8_t)(a[2] ^ all ^ xtime((uint8_t)(a[2] ^ a[3])) ^ k[2]);
    out[3] = (uint8_t)(a[3] ^ all ^ xtime((uint8_t)(a[3] ^ a[0])) ^ k[3]);
}

void bench_aes128_encrypt(const uint8_t round_keys[176], const uint8_t in[BENCH_AES_BLOCK],
                          uint8_t out[BENCH_AES_BLOCK])
{
    /* SubBytes and ShiftRows in one pass: byte r of column c comes from column (c + r) mod 4. */
    static const uint8_t shift[BENCH_AES_BLOCK] = {0, 5, 10, 15, 4, 9, 14, 3, 8, 13, 2, 7, 12, 1, 6, 11};
    uint8_t s[BENCH_AES_BLOCK];
    uint8_t t[BENCH_AES_BLOCK];
    for (unsigned i = 0U; i < BENCH_AES_BLOCK; ++i) {
        s[i] = (uint8_t)(in[i] ^ round_keys[i]);
    }
    for (unsigned round = 1U; round < 10U; ++round) {
        for (unsigned i = 0U; i < BENCH_AES_BLOCK; ++i) {
            t[i] = sbox[s[shift[i]]];
        }
        const uint8_t *k = &round_keys[16U * round];
        for (unsigned c = 0U; c < BENCH_AES_BLOCK; c += 4U) {
            mix_column(&t[c], &k[c], &s[c]);
        }
    }
    for (unsigned i = 0U; i < BENCH_AES_BLOCK; ++i) { /* the last round: no MixColumns */
        out[i] = (uint8_t)(sbox[s[shift[i]]] ^ round_keys[160U + i]);
    }
}

/* K << 1, with Rb = 0x87 folded into the last byte when the top bit was set (RFC 4493 2.3). */
static void double_block(const uint8_t in[BENCH_AES_BLOCK], uint8_t out[BENCH_AES_BLOCK])
{
    const uint8_t carry = (uint8_t)(0U - (in[0] >> 7U));
    for (unsigned i = 0U; i < BENCH_AES_BLOCK - 1U; ++i) {
        out[i] = (uint8_t)((uint8_t)(in[i] << 1U) | (in[i + 1U] >> 7U));
    }
    out[BENCH_AES_BLOCK - 1U] = (uint8_t)((uint8_t)(in[BENCH_AES_BLOCK - 1U] << 1U) ^ (carry & 0x87U));
}

void bench_cmac_init(bench_cmac_t *ctx, const uint8_t key[BENCH_AES_BLOCK])
{
    static const uint8_t zero[BENCH_AES_BLOCK] = {0};
    uint8_t l[BENCH_AES_BLOCK];
    expand_key(key, ctx->round_keys);
    bench_aes128_encrypt(ctx->round_keys, zero, l);
    double_block(l, ctx->k1);
    double_block(ctx->k1, ctx->k2);
}

void bench_cmac(const bench_cmac_t *ctx, const uint8_t *msg, size_t len, uint8_t tag[BENCH_AES_BLOCK])
{
    uint8_t x[BENCH_AES_BLOCK] = {0};
    const size_t blocks = (len == 0U) ? 1U : (len + BENCH_AES_BLOCK - 1U) / BENCH_AES_BLOCK;
    for (size_t b = 0U; b + 1U < blocks; ++b) {
        for (unsigned i = 0U; i < BENCH_AES_BLOCK; ++i) {
            x[i] ^= msg[BENCH_AES_BLOCK * b + i];
        }
        bench_aes128_encrypt(ctx->round_keys, x, x);
    }
    /* The last block: complete -> xor K1; else padded with 10..0 -> xor K2. */
    const size_t start = BENCH_AES_BLOCK * (blocks - 1U);
    const size_t rest = len - start;
    const uint8_t *k = (rest == BENCH_AES_BLOCK) ? ctx->k1 : ctx->k2;
    for (unsigned i = 0U; i < BENCH_AES_BLOCK; ++i) {
        uint8_t m = 0U;
        if (i < rest) {
            m = msg[start + i];
        } else if (i == rest) {
            m = 0x80U;
        }
        x[i] = (uint8_t)(x[i] ^ m ^ k[i]);
    }
    bench_aes128_encrypt(ctx->round_keys, x, tag);
}
