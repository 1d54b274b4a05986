/* fj_siphash: SipHash-2-4 from the paper's specification; see fj_siphash.h. */
#include "fj_siphash.h"

#define FJ_SIP_C_ROUNDS 2U
#define FJ_SIP_D_ROUNDS 4U

static uint64_t rotl(uint64_t x, unsigned b) { return (x << b) | (x >> (64U - b)); }

static uint64_t load_le64(const uint8_t *p)
{
    return (uint64_t)p[0] | ((uint64_t)p[1] << 8U) | ((uint64_t)p[2] << 16U) | ((uint64_t)p[3] << 24U) |
           ((uint64_t)p[4] << 32U) | ((uint64_t)p[5] << 40U) | ((uint64_t)p[6] << 48U) | ((uint64_t)p[7] << 56U);
}

/* The final word: the bytes from full to len (0 .. 7 of them) and len mod 256 in its most
 * significant byte. */
static uint64_t final_word(const uint8_t *msg, size_t full, size_t len)
{
    uint64_t m = 0U;
    for (size_t j = len; j > full; --j) { /* the last byte first: it ends highest */
        m = (m << 8U) | (uint64_t)msg[j - 1U];
    }
    return m | ((uint64_t)(len & 0xFFU) << 56U);
}

/*
 * One SipRound (the paper's Fig. 2) on the four state words. A macro rather than a function so
 * that the state stays in registers at -Os (a function on a state struct costs a load and a store
 * of all four words per round: 35 % more instructions per MAC on Cortex-M4F, `flexjoint bench`).
 */
#define FJ_SIPROUND(v0, v1, v2, v3)                                                                                    \
    do {                                                                                                               \
        (v0) += (v1);                                                                                                  \
        (v1) = rotl((v1), 13U) ^ (v0);                                                                                 \
        (v0) = rotl((v0), 32U);                                                                                        \
        (v2) += (v3);                                                                                                  \
        (v3) = rotl((v3), 16U) ^ (v2);                                                                                 \
        (v0) += (v3);                                                                                                  \
        (v3) = rotl((v3), 21U) ^ (v0);                                                                                 \
        (v2) += (v1);                                                                                                  \
        (v1) = rotl((v1), 17U) ^ (v2);                                                                                 \
        (v2) = rotl((v2), 32U);                                                                                        \
    } while (0)

/* The state from the key; the constants are "somepseudorandomlygeneratedbytes" in ASCII. */
#define FJ_SIP_INIT(key, v0, v1, v2, v3)                                                                               \
    do {                                                                                                               \
        (v0) = (key)->k0 ^ 0x736f6d6570736575ULL;                                                                      \
        (v1) = (key)->k1 ^ 0x646f72616e646f6dULL;                                                                      \
        (v2) = (key)->k0 ^ 0x6c7967656e657261ULL;                                                                      \
        (v3) = (key)->k1 ^ 0x7465646279746573ULL;                                                                      \
    } while (0)

/* Compression of one message word m: c = 2 SipRounds. */
#define FJ_SIP_COMPRESS(v0, v1, v2, v3, m)                                                                             \
    do {                                                                                                               \
        (v3) ^= (m);                                                                                                   \
        for (unsigned r_ = 0U; r_ < FJ_SIP_C_ROUNDS; ++r_) {                                                           \
            FJ_SIPROUND(v0, v1, v2, v3);                                                                               \
        }                                                                                                              \
        (v0) ^= (m);                                                                                                   \
    } while (0)

/* Finalization: d = 4 SipRounds; the result is v0 ^ v1 ^ v2 ^ v3 afterwards. */
#define FJ_SIP_FINALIZE(v0, v1, v2, v3)                                                                                \
    do {                                                                                                               \
        (v2) ^= 0xFFU;                                                                                                 \
        for (unsigned r_ = 0U; r_ < FJ_SIP_D_ROUNDS; ++r_) {                                                           \
            FJ_SIPROUND(v0, v1, v2, v3);                                                                               \
        }                                                                                                              \
    } while (0)

void fj_siphash_key_init(fj_siphash_key_t *key, const uint8_t bytes[FJ_SIPHASH_KEY_BYTES])
{
    if ((key == NULL) || (bytes == NULL)) {
        return;
    }
    key->k0 = load_le64(bytes);
    key->k1 = load_le64(bytes + 8U);
}

void fj_siphash_key_wipe(fj_siphash_key_t *key)
{
    if (key == NULL) {
        return;
    }
    volatile uint64_t *w = &key->k0;
    *w = 0U;
    w = &key->k1;
    *w = 0U;
}

uint64_t fj_siphash24(const fj_siphash_key_t *key, const uint8_t *msg, size_t len)
{
    if ((key == NULL) || ((msg == NULL) && (len > 0U))) {
        return 0U;
    }
    uint64_t v0;
    uint64_t v1;
    uint64_t v2;
    uint64_t v3;
    FJ_SIP_INIT(key, v0, v1, v2, v3);
    /* Every full word, then the final one (one compression in the loop: one copy of its rounds in
     * the code). */
    const size_t full = len - (len % 8U);
    for (size_t i = 0U; i <= full; i += 8U) {
        const uint64_t m = (i < full) ? load_le64(msg + i) : final_word(msg, full, len);
        FJ_SIP_COMPRESS(v0, v1, v2, v3, m);
    }
    FJ_SIP_FINALIZE(v0, v1, v2, v3);
    return v0 ^ v1 ^ v2 ^ v3;
}

uint64_t fj_siphash24_words(const fj_siphash_key_t *key, uint64_t m0, uint64_t m1)
{
    if (key == NULL) {
        return 0U;
    }
    uint64_t v0;
    uint64_t v1;
    uint64_t v2;
    uint64_t v3;
    FJ_SIP_INIT(key, v0, v1, v2, v3);
    FJ_SIP_COMPRESS(v0, v1, v2, v3, m0);
    FJ_SIP_COMPRESS(v0, v1, v2, v3, m1);
    FJ_SIP_FINALIZE(v0, v1, v2, v3);
    return v0 ^ v1 ^ v2 ^ v3;
}
