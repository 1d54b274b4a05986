/* test_fj_secoc: SipHash-2-4 against its published vectors, and the authenticated frames and their
 * freshness manager against protocol/vectors/secoc.json (which tests/python/test_secoc.py runs
 * against the Python twin), plus the branches the vectors cannot reach (NULL, lengths, clamps). */
#include <string.h>

#include "fj_secoc.h"
#include "fj_siphash.h"
#include "fj_test.h"
#include "fj_vectors_secoc.h"
#include "fj_vectors_siphash.h"

#define N_OF(a) (sizeof(a) / sizeof((a)[0]))

static void test_siphash_reference_vectors(void)
{
    fj_siphash_key_t key;
    uint8_t msg[64];
    fj_siphash_key_init(&key, fjv_siphash_key);
    for (size_t i = 0U; i < sizeof msg; ++i) {
        msg[i] = (uint8_t)i;
    }
    FJ_CHECK_EQ_INT(N_OF(fjv_siphash), 64);
    for (size_t i = 0U; i < N_OF(fjv_siphash); ++i) {
        const uint64_t h = fj_siphash24(&key, msg, fjv_siphash[i].len);
        FJ_CHECK_MSG(h == fjv_siphash[i].hash, "vector %u: 0x%08lx%08lx", (unsigned)i, (unsigned long)(h >> 32U),
                     (unsigned long)(h & 0xFFFFFFFFUL));
    }
    /* the paper's Appendix A: 15 bytes 00 .. 0e under key 00 .. 0f */
    FJ_CHECK(fj_siphash24(&key, msg, 15U) == 0xa129ca6149be45e5ULL);
}

/* fj_siphash24_words: the reference vectors of 8 .. 15 bytes, as the paper splits them in two words. */
static void test_siphash_words_vectors(void)
{
    fj_siphash_key_t key;
    fj_siphash_key_init(&key, fjv_siphash_key);
    unsigned checked = 0U;
    for (size_t i = 0U; i < N_OF(fjv_siphash); ++i) {
        const size_t len = fjv_siphash[i].len;
        if ((len < 8U) || (len > 15U)) {
            continue;
        }
        uint64_t m0 = 0U;
        uint64_t m1 = (uint64_t)len << 56U;
        for (size_t b = 0U; b < len; ++b) { /* message byte b is b (the vectors' messages 00 01 ..) */
            if (b < 8U) {
                m0 |= (uint64_t)b << (8U * b);
            } else {
                m1 |= (uint64_t)b << (8U * (b - 8U));
            }
        }
        FJ_CHECK_MSG(fj_siphash24_words(&key, m0, m1) == fjv_siphash[i].hash, "vector %u", (unsigned)i);
        checked++;
    }
    FJ_CHECK_EQ_INT(checked, 8);
    /* the paper's Appendix A: 15 bytes 00 .. 0e */
    FJ_CHECK(fj_siphash24_words(&key, 0x0706050403020100ULL, 0x0F0E0D0C0B0A0908ULL) == 0xa129ca6149be45e5ULL);
    FJ_CHECK(fj_siphash24_words(NULL, 0U, 0U) == 0U);
}

static void test_siphash_edges(void)
{
    fj_siphash_key_t key;
    fj_siphash_key_init(&key, fjv_siphash_key);
    FJ_CHECK(fj_siphash24(&key, NULL, 0U) == fjv_siphash[0].hash);
    FJ_CHECK(fj_siphash24(&key, NULL, 1U) == 0U);
    FJ_CHECK(fj_siphash24(NULL, fjv_siphash_key, 1U) == 0U);
    fj_siphash_key_init(NULL, fjv_siphash_key); /* no crash */
    fj_siphash_key_wipe(&key);
    FJ_CHECK(key.k0 == 0U && key.k1 == 0U);
    fj_siphash_key_wipe(NULL);
}

static void test_mac_vectors(void)
{
    fj_siphash_key_t key;
    fj_siphash_key_init(&key, fjv_secoc_key);
    for (size_t i = 0U; i < N_OF(fjv_macs); ++i) {
        const fjv_mac_t *v = &fjv_macs[i];
        FJ_CHECK_MSG(fj_secoc_mac(&key, v->can_id, v->payload, v->len, v->freshness) == v->mac, "mac %u", (unsigned)i);
    }
    FJ_CHECK(fj_secoc_mac(&key, 1U, NULL, 1U, 0U) == 0U);
    for (size_t i = 0U; i < N_OF(fjv_macs); ++i) { /* an empty payload needs no pointer */
        const fjv_mac_t *v = &fjv_macs[i];
        if (v->len == 0U) {
            FJ_CHECK(fj_secoc_mac(&key, v->can_id, NULL, 0U, v->freshness) == v->mac);
        }
    }
    FJ_CHECK(fj_secoc_mac(&key, 1U, fjv_macs[4].payload, FJ_SECOC_MAX_PAYLOAD + 1U, 0U) == 0U);
    FJ_CHECK(fj_secoc_mac(NULL, 1U, NULL, 0U, 0U) == 0U);
}

static int same(const uint8_t *a, const uint8_t *b, size_t n) { return memcmp(a, b, n) == 0; }

/* One step of a sequence; the check names the sequence and the step. */
static void run_step(const fjv_secoc_seq_t *seq, size_t k, const fjv_secoc_step_t *st, fj_secoc_tx_t *tx,
                     fj_secoc_rx_t *rx)
{
    uint8_t out[FJ_SECOC_RESYNC_BYTES] = {0};
    uint8_t trailer[FJ_SECOC_TRAILER_BYTES] = {0};
    fj_secoc_status_t s = FJ_SECOC_OK;
    switch (st->op) {
    case FJV_PROTECT:
        s = fj_secoc_protect(tx, st->can_id, st->payload, st->len, trailer);
        FJ_CHECK_MSG((s != FJ_SECOC_OK) || same(trailer, st->trailer, sizeof trailer), "%s step %u: trailer", seq->name,
                     (unsigned)k);
        FJ_CHECK_MSG(tx->last == st->after, "%s step %u: last %lu", seq->name, (unsigned)k, (unsigned long)tx->last);
        break;
    case FJV_VERIFY:
        s = fj_secoc_verify(rx, st->can_id, st->payload, st->len, st->trailer);
        FJ_CHECK_MSG(rx->highest == st->after, "%s step %u: highest %lu", seq->name, (unsigned)k,
                     (unsigned long)rx->highest);
        FJ_CHECK(rx->status == s);
        break;
    case FJV_CHALLENGE:
        fj_secoc_rx_challenge(rx, st->nonce, st->can_id, out, trailer);
        FJ_CHECK_MSG(same(out, st->payload, sizeof out) && same(trailer, st->trailer, sizeof trailer),
                     "%s step %u: request", seq->name, (unsigned)k);
        break;
    case FJV_ANSWER:
        s = fj_secoc_tx_answer(tx, st->can_id, st->payload, st->len, st->trailer, st->resync_id, out, trailer);
        FJ_CHECK_MSG((s != FJ_SECOC_OK) || (same(out, st->out, sizeof out) && same(trailer, st->out_trailer, 4U)),
                     "%s step %u: Resync", seq->name, (unsigned)k);
        FJ_CHECK_MSG(tx->last == st->after, "%s step %u: last %lu", seq->name, (unsigned)k, (unsigned long)tx->last);
        break;
    case FJV_RESYNC:
        s = fj_secoc_rx_resync(rx, st->can_id, st->payload, st->len, st->trailer);
        FJ_CHECK_MSG(rx->highest == st->after, "%s step %u: highest %lu", seq->name, (unsigned)k,
                     (unsigned long)rx->highest);
        break;
    case FJV_TX_RESTART:
        tx->last = st->after;
        break;
    default:
        FJ_CHECK_MSG(0, "%s step %u: unknown op %d", seq->name, (unsigned)k, st->op);
        break;
    }
    FJ_CHECK_MSG(s == st->status, "%s step %u: %s, expected %s", seq->name, (unsigned)k, fj_secoc_status_name(s),
                 fj_secoc_status_name(st->status));
}

static void test_sequences(void)
{
    for (size_t q = 0U; q < N_OF(fjv_secoc_seqs); ++q) {
        const fjv_secoc_seq_t *seq = &fjv_secoc_seqs[q];
        fj_secoc_tx_t tx;
        fj_secoc_rx_t rx;
        fj_secoc_tx_init(&tx, fjv_secoc_key, seq->tx_last);
        fj_secoc_rx_init(&rx, fjv_secoc_key, seq->window);
        FJ_CHECK(!rx.synced && !rx.armed && (rx.status == FJ_SECOC_NOT_SYNCED));
        for (size_t k = 0U; k < seq->count; ++k) {
            run_step(seq, k, &fjv_secoc_steps[seq->first + k], &tx, &rx);
        }
    }
}

static const uint8_t key_a[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
static const uint8_t key_b[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 17};

/* Brings rx in sync with tx through one challenge exchange. */
static fj_secoc_status_t exchange(fj_secoc_tx_t *tx, fj_secoc_rx_t *rx, uint32_t nonce)
{
    uint8_t req[8], req_t[4], resync[8], resync_t[4];
    fj_secoc_rx_challenge(rx, nonce, 0x7F0U, req, req_t);
    const fj_secoc_status_t s = fj_secoc_tx_answer(tx, 0x7F0U, req, 8U, req_t, 0x7F1U, resync, resync_t);
    return (s == FJ_SECOC_OK) ? fj_secoc_rx_resync(rx, 0x7F1U, resync, 8U, resync_t) : s;
}

static void test_another_key_is_refused(void)
{
    fj_secoc_tx_t tx;
    fj_secoc_tx_t intruder;
    fj_secoc_rx_t rx;
    fj_secoc_tx_init(&tx, key_a, 0U);
    fj_secoc_tx_init(&intruder, key_b, 0U);
    fj_secoc_rx_init(&rx, key_a, 8U);
    FJ_CHECK(exchange(&intruder, &rx, 42U) == FJ_SECOC_BAD_MAC); /* the request's MAC fails at the intruder */
    FJ_CHECK(exchange(&tx, &rx, 43U) == FJ_SECOC_OK);
    const uint8_t p[8] = {0x10, 0x20, 0x30, 0x40, 0x50, 0x60, 0x70, 0x80};
    uint8_t t[4];
    intruder.last = tx.last; /* even with the right freshness */
    FJ_CHECK(fj_secoc_protect(&intruder, 0x21U, p, 8U, t) == FJ_SECOC_OK);
    FJ_CHECK(fj_secoc_verify(&rx, 0x21U, p, 8U, t) == FJ_SECOC_BAD_MAC);
    /* every one of the 2^4 FV values with a guessed MAC: none accepted, the receiver unmoved */
    const uint32_t h = rx.highest;
    for (uint8_t fv = 0U; fv < 16U; ++fv) {
        t[0] = (uint8_t)((uint8_t)(fv << 4U) | (t[0] & 0x0FU));
        FJ_CHECK(fj_secoc_verify(&rx, 0x21U, p, 8U, t) != FJ_SECOC_OK);
    }
    FJ_CHECK(rx.highest == h);
    FJ_CHECK(fj_secoc_protect(&tx, 0x21U, p, 8U, t) == FJ_SECOC_OK);
    FJ_CHECK(fj_secoc_verify(&rx, 0x21U, p, 8U, t) == FJ_SECOC_OK);
    fj_secoc_tx_wipe(&tx);
    fj_secoc_rx_wipe(&rx);
    FJ_CHECK(tx.key.k0 == 0U && tx.key.k1 == 0U && rx.key.k0 == 0U && rx.key.k1 == 0U);
}

static void test_window_clamped(void)
{
    fj_secoc_tx_t tx;
    fj_secoc_rx_t rx;
    const uint8_t p[1] = {0};
    uint8_t t[4];
    fj_secoc_rx_init(&rx, key_a, 0U);
    FJ_CHECK_EQ_INT(rx.window, 1);
    fj_secoc_rx_init(&rx, key_a, 200U);
    FJ_CHECK_EQ_INT(rx.window, 16);
    /* window 16: any FV is a candidate; 15 lost frames are still OK, the last accepted is BAD_MAC */
    fj_secoc_tx_init(&tx, key_a, 1000U);
    FJ_CHECK(exchange(&tx, &rx, 7U) == FJ_SECOC_OK);
    FJ_CHECK(fj_secoc_protect(&tx, 0x22U, p, 1U, t) == FJ_SECOC_OK);
    FJ_CHECK(fj_secoc_verify(&rx, 0x22U, p, 1U, t) == FJ_SECOC_OK);
    FJ_CHECK(fj_secoc_verify(&rx, 0x22U, p, 1U, t) == FJ_SECOC_BAD_MAC);
    for (unsigned i = 0U; i < 16U; ++i) {
        FJ_CHECK(fj_secoc_protect(&tx, 0x22U, p, 1U, t) == FJ_SECOC_OK);
    }
    FJ_CHECK(fj_secoc_verify(&rx, 0x22U, p, 1U, t) == FJ_SECOC_OK);
    FJ_CHECK(rx.highest == tx.last);
}

static void test_bad_arguments(void)
{
    fj_secoc_tx_t tx;
    fj_secoc_rx_t rx;
    uint8_t p[FJ_SECOC_MAX_PAYLOAD + 1U] = {0};
    uint8_t t[4] = {0};
    uint8_t out[8] = {0};
    fj_secoc_tx_init(&tx, key_a, 5U);
    fj_secoc_rx_init(&rx, key_a, 8U);
    FJ_CHECK(fj_secoc_protect(&tx, 1U, p, sizeof p, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_protect(&tx, 1U, NULL, 1U, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_protect(&tx, 1U, p, 1U, NULL) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_protect(NULL, 1U, p, 1U, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(tx.last == 5U);                                                /* nothing counted */
    FJ_CHECK(fj_secoc_protect(&tx, 1U, NULL, 0U, t) == FJ_SECOC_OK);        /* an empty payload is fine */
    FJ_CHECK(fj_secoc_verify(&rx, 1U, NULL, 0U, t) == FJ_SECOC_NOT_SYNCED); /* an empty payload is fine */
    FJ_CHECK(fj_secoc_verify(&rx, 1U, p, sizeof p, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_verify(&rx, 1U, NULL, 1U, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_verify(&rx, 1U, p, 1U, NULL) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_verify(NULL, 1U, p, 1U, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_tx_answer(&tx, 1U, p, 7U, t, 2U, out, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_tx_answer(NULL, 1U, p, 8U, t, 2U, out, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_tx_answer(&tx, 1U, p, 8U, t, 2U, NULL, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_rx_resync(&rx, 1U, p, 9U, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_rx_resync(&rx, 1U, NULL, 8U, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_rx_resync(NULL, 1U, p, 8U, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_rx_resync(&rx, 1U, p, 8U, t) == FJ_SECOC_BAD_CHALLENGE); /* none armed */
    fj_secoc_rx_challenge(&rx, 1U, 2U, NULL, t);                               /* ignored */
    FJ_CHECK(!rx.armed);
    fj_secoc_rx_challenge(NULL, 1U, 2U, out, t);
    FJ_CHECK(fj_secoc_tx_answer(&tx, 1U, NULL, 8U, t, 2U, out, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_tx_answer(&tx, 1U, p, 8U, NULL, 2U, out, t) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_tx_answer(&tx, 1U, p, 8U, t, 2U, out, NULL) == FJ_SECOC_BAD_LENGTH);
    FJ_CHECK(fj_secoc_rx_resync(&rx, 1U, p, 8U, NULL) == FJ_SECOC_BAD_LENGTH);
    fj_secoc_rx_challenge(&rx, 1U, 2U, out, NULL); /* ignored */
    FJ_CHECK(!rx.armed);
    FJ_CHECK(tx.last == 6U); /* no refused answer moved the counter */
    tx.last = 77U;
    fj_secoc_tx_init(&tx, NULL, 0U); /* no key: nothing changes */
    FJ_CHECK(tx.last == 77U);
    rx.window = 3U;
    fj_secoc_rx_init(&rx, NULL, 8U);
    FJ_CHECK(rx.window == 3U);
    fj_siphash_key_t k = {1U, 2U};
    fj_siphash_key_init(&k, NULL);
    FJ_CHECK(k.k0 == 1U && k.k1 == 2U);
    fj_secoc_tx_init(NULL, key_a, 0U);
    fj_secoc_rx_init(NULL, key_a, 8U);
    fj_secoc_tx_wipe(NULL);
    fj_secoc_rx_wipe(NULL);
}

static void test_status_names(void)
{
    FJ_CHECK(strcmp(fj_secoc_status_name(FJ_SECOC_OK), "OK") == 0);
    FJ_CHECK(strcmp(fj_secoc_status_name(FJ_SECOC_BAD_MAC), "BAD_MAC") == 0);
    FJ_CHECK(strcmp(fj_secoc_status_name(FJ_SECOC_STALE), "STALE") == 0);
    FJ_CHECK(strcmp(fj_secoc_status_name(FJ_SECOC_NOT_SYNCED), "NOT_SYNCED") == 0);
    FJ_CHECK(strcmp(fj_secoc_status_name(FJ_SECOC_BAD_LENGTH), "BAD_LENGTH") == 0);
    FJ_CHECK(strcmp(fj_secoc_status_name(FJ_SECOC_BAD_CHALLENGE), "BAD_CHALLENGE") == 0);
    FJ_CHECK(strcmp(fj_secoc_status_name(FJ_SECOC_EXHAUSTED), "EXHAUSTED") == 0);
    FJ_CHECK(strcmp(fj_secoc_status_name((fj_secoc_status_t)99), "?") == 0);
}

int main(void)
{
    FJ_RUN(test_siphash_reference_vectors);
    FJ_RUN(test_siphash_words_vectors);
    FJ_RUN(test_siphash_edges);
    FJ_RUN(test_mac_vectors);
    FJ_RUN(test_sequences);
    FJ_RUN(test_another_key_is_refused);
    FJ_RUN(test_window_clamped);
    FJ_RUN(test_bad_arguments);
    FJ_RUN(test_status_names);
    return FJ_TEST_END();
}
