/* fj_secoc: authenticated frames and their freshness manager; see fj_secoc.h. */
#include "fj_secoc.h"

#include <string.h>

#define FJ_SECOC_ID_BYTES    2U
#define FJ_SECOC_FRESH_BYTES 4U
#define FJ_SECOC_AUTH_MAX    (FJ_SECOC_ID_BYTES + FJ_SECOC_MAX_PAYLOAD + FJ_SECOC_FRESH_BYTES)
/* A frame's payload (fj_proto.h: every frame's, and the resync's) and its message, 14 bytes. */
#define FJ_SECOC_FRAME_PAYLOAD 8U
#define FJ_SECOC_FRAME_MESSAGE (FJ_SECOC_ID_BYTES + FJ_SECOC_FRAME_PAYLOAD + FJ_SECOC_FRESH_BYTES)

static void store_le32(uint8_t *p, uint32_t v)
{
    for (unsigned i = 0U; i < 4U; ++i) {
        p[i] = (uint8_t)(v >> (8U * i));
    }
}

static uint32_t load_le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8U) | ((uint32_t)p[2] << 16U) | ((uint32_t)p[3] << 24U);
}

/* The MAC of (can_id, payload, freshness), its arguments checked by the caller. The payload of
 * every frame of the protocol (and of both resync frames) has FJ_SECOC_FRAME_PAYLOAD bytes: their
 * 14-byte message goes to SipHash as its two words, built from the fields (no buffer, no copy);
 * other lengths through a buffer of the message's bytes. */
static uint32_t mac_of(const fj_siphash_key_t *key, uint16_t can_id, const uint8_t *payload, size_t len,
                       uint32_t freshness)
{
    uint64_t h;
    if (len == FJ_SECOC_FRAME_PAYLOAD) {
        const uint32_t lo = load_le32(&payload[0]);
        const uint32_t hi = load_le32(&payload[4]);
        const uint64_t m0 = (uint64_t)can_id | ((uint64_t)lo << 16U) | ((uint64_t)(hi & 0xFFFFU) << 48U);
        const uint64_t m1 =
            (uint64_t)(hi >> 16U) | ((uint64_t)freshness << 16U) | ((uint64_t)FJ_SECOC_FRAME_MESSAGE << 56U);
        h = fj_siphash24_words(key, m0, m1);
    } else {
        uint8_t msg[FJ_SECOC_AUTH_MAX];
        msg[0] = (uint8_t)(can_id & 0xFFU);
        msg[1] = (uint8_t)(can_id >> 8U);
        if (len > 0U) {
            memcpy(&msg[FJ_SECOC_ID_BYTES], payload, len);
        }
        store_le32(&msg[FJ_SECOC_ID_BYTES + len], freshness);
        h = fj_siphash24(key, msg, FJ_SECOC_ID_BYTES + len + FJ_SECOC_FRESH_BYTES);
    }
    return (uint32_t)(h >> (64U - FJ_SECOC_MAC_BITS));
}

uint32_t fj_secoc_mac(const fj_siphash_key_t *key, uint16_t can_id, const uint8_t *payload, size_t len,
                      uint32_t freshness)
{
    if ((key == NULL) || (len > FJ_SECOC_MAX_PAYLOAD) || ((payload == NULL) && (len > 0U))) {
        return 0U;
    }
    return mac_of(key, can_id, payload, len, freshness);
}

static void write_trailer(uint8_t trailer[FJ_SECOC_TRAILER_BYTES], uint32_t freshness, uint32_t mac)
{
    const uint32_t fv = freshness & (FJ_SECOC_FV_MOD - 1U);
    const uint32_t word = (fv << FJ_SECOC_MAC_BITS) | (mac & FJ_SECOC_MAC_MASK);
    for (unsigned i = 0U; i < FJ_SECOC_TRAILER_BYTES; ++i) {
        trailer[i] = (uint8_t)(word >> (8U * (3U - i)));
    }
}

static uint32_t trailer_word(const uint8_t trailer[FJ_SECOC_TRAILER_BYTES])
{
    return ((uint32_t)trailer[0] << 24U) | ((uint32_t)trailer[1] << 16U) | ((uint32_t)trailer[2] << 8U) |
           (uint32_t)trailer[3];
}

/* True when the trailer's MAC is the MAC of (can_id, payload, freshness): one word comparison. */
static bool mac_matches(const fj_siphash_key_t *key, uint16_t can_id, const uint8_t *payload, size_t len,
                        uint32_t freshness, const uint8_t trailer[FJ_SECOC_TRAILER_BYTES])
{
    const uint32_t diff = (mac_of(key, can_id, payload, len, freshness) ^ trailer_word(trailer)) & FJ_SECOC_MAC_MASK;
    return diff == 0U;
}

void fj_secoc_tx_init(fj_secoc_tx_t *tx, const uint8_t key[FJ_SIPHASH_KEY_BYTES], uint32_t last)
{
    if ((tx == NULL) || (key == NULL)) {
        return;
    }
    fj_siphash_key_init(&tx->key, key);
    tx->last = last;
}

void fj_secoc_tx_wipe(fj_secoc_tx_t *tx)
{
    if (tx != NULL) {
        fj_siphash_key_wipe(&tx->key);
    }
}

fj_secoc_status_t fj_secoc_protect(fj_secoc_tx_t *tx, uint16_t can_id, const uint8_t *payload, size_t len,
                                   uint8_t trailer[FJ_SECOC_TRAILER_BYTES])
{
    if ((tx == NULL) || (trailer == NULL) || (len > FJ_SECOC_MAX_PAYLOAD) || ((payload == NULL) && (len > 0U))) {
        return FJ_SECOC_BAD_LENGTH;
    }
    if (tx->last == UINT32_MAX) {
        return FJ_SECOC_EXHAUSTED;
    }
    tx->last++;
    write_trailer(trailer, tx->last, mac_of(&tx->key, can_id, payload, len, tx->last));
    return FJ_SECOC_OK;
}

fj_secoc_status_t fj_secoc_tx_answer(fj_secoc_tx_t *tx, uint16_t request_id, const uint8_t *request, size_t request_len,
                                     const uint8_t request_trailer[FJ_SECOC_TRAILER_BYTES], uint16_t resync_id,
                                     uint8_t resync[FJ_SECOC_RESYNC_BYTES],
                                     uint8_t resync_trailer[FJ_SECOC_TRAILER_BYTES])
{
    if ((tx == NULL) || (request == NULL) || (request_trailer == NULL) || (resync == NULL) ||
        (resync_trailer == NULL) || (request_len != FJ_SECOC_RESYNC_BYTES)) {
        return FJ_SECOC_BAD_LENGTH;
    }
    if (((trailer_word(request_trailer) >> FJ_SECOC_MAC_BITS) != 0U) ||
        !mac_matches(&tx->key, request_id, request, request_len, 0U, request_trailer)) {
        return FJ_SECOC_BAD_MAC;
    }
    const uint32_t nonce = load_le32(&request[0]);
    const uint32_t highest = load_le32(&request[4]);
    const uint32_t from = (highest > tx->last) ? highest : tx->last;
    if (from == UINT32_MAX) {
        return FJ_SECOC_EXHAUSTED;
    }
    tx->last = from + 1U;
    store_le32(&resync[0], tx->last);
    store_le32(&resync[4], nonce);
    write_trailer(resync_trailer, tx->last, mac_of(&tx->key, resync_id, resync, FJ_SECOC_RESYNC_BYTES, tx->last));
    return FJ_SECOC_OK;
}

void fj_secoc_rx_init(fj_secoc_rx_t *rx, const uint8_t key[FJ_SIPHASH_KEY_BYTES], uint8_t window)
{
    if ((rx == NULL) || (key == NULL)) {
        return;
    }
    fj_siphash_key_init(&rx->key, key);
    uint8_t w = window;
    if (w < 1U) {
        w = 1U;
    }
    if (w > FJ_SECOC_WINDOW_MAX) {
        w = (uint8_t)FJ_SECOC_WINDOW_MAX;
    }
    rx->window = w;
    rx->highest = 0U;
    rx->nonce = 0U;
    rx->synced = false;
    rx->armed = false;
    rx->status = FJ_SECOC_NOT_SYNCED;
}

void fj_secoc_rx_wipe(fj_secoc_rx_t *rx)
{
    if (rx != NULL) {
        fj_siphash_key_wipe(&rx->key);
    }
}

static fj_secoc_status_t verify(fj_secoc_rx_t *rx, uint16_t can_id, const uint8_t *payload, size_t len,
                                const uint8_t trailer[FJ_SECOC_TRAILER_BYTES])
{
    if ((trailer == NULL) || (len > FJ_SECOC_MAX_PAYLOAD) || ((payload == NULL) && (len > 0U))) {
        return FJ_SECOC_BAD_LENGTH;
    }
    if (!rx->synced) {
        return FJ_SECOC_NOT_SYNCED;
    }
    /* F - H in 1 .. 16: the one value above H with the frame's low bits. */
    const uint32_t fv = trailer_word(trailer) >> FJ_SECOC_MAC_BITS;
    const uint32_t next = rx->highest + 1U; /* wraps to 0 only when H is 2^32 - 1: caught below */
    const uint32_t delta = ((fv - next) & (FJ_SECOC_FV_MOD - 1U)) + 1U;
    if ((delta > rx->window) || (rx->highest > (UINT32_MAX - delta))) {
        return FJ_SECOC_STALE;
    }
    const uint32_t freshness = rx->highest + delta;
    if (!mac_matches(&rx->key, can_id, payload, len, freshness, trailer)) {
        return FJ_SECOC_BAD_MAC;
    }
    rx->highest = freshness;
    return FJ_SECOC_OK;
}

fj_secoc_status_t fj_secoc_verify(fj_secoc_rx_t *rx, uint16_t can_id, const uint8_t *payload, size_t len,
                                  const uint8_t trailer[FJ_SECOC_TRAILER_BYTES])
{
    if (rx == NULL) {
        return FJ_SECOC_BAD_LENGTH;
    }
    rx->status = verify(rx, can_id, payload, len, trailer);
    return rx->status;
}

void fj_secoc_rx_challenge(fj_secoc_rx_t *rx, uint32_t nonce, uint16_t request_id,
                           uint8_t request[FJ_SECOC_RESYNC_BYTES], uint8_t request_trailer[FJ_SECOC_TRAILER_BYTES])
{
    if ((rx == NULL) || (request == NULL) || (request_trailer == NULL)) {
        return;
    }
    rx->nonce = nonce;
    rx->armed = true;
    store_le32(&request[0], nonce);
    store_le32(&request[4], rx->synced ? rx->highest : 0U);
    write_trailer(request_trailer, 0U, mac_of(&rx->key, request_id, request, FJ_SECOC_RESYNC_BYTES, 0U));
}

static fj_secoc_status_t resync_check(fj_secoc_rx_t *rx, uint16_t resync_id, const uint8_t *resync, size_t len,
                                      const uint8_t trailer[FJ_SECOC_TRAILER_BYTES])
{
    if ((resync == NULL) || (trailer == NULL) || (len != FJ_SECOC_RESYNC_BYTES)) {
        return FJ_SECOC_BAD_LENGTH;
    }
    if (!rx->armed || (load_le32(&resync[4]) != rx->nonce)) {
        return FJ_SECOC_BAD_CHALLENGE;
    }
    const uint32_t freshness = load_le32(&resync[0]);
    const uint32_t fv = trailer_word(trailer) >> FJ_SECOC_MAC_BITS;
    if ((fv != (freshness & (FJ_SECOC_FV_MOD - 1U))) ||
        !mac_matches(&rx->key, resync_id, resync, len, freshness, trailer)) {
        return FJ_SECOC_BAD_MAC;
    }
    if (rx->synced && (freshness <= rx->highest)) {
        return FJ_SECOC_STALE;
    }
    rx->highest = freshness;
    rx->synced = true;
    rx->armed = false;
    return FJ_SECOC_OK;
}

fj_secoc_status_t fj_secoc_rx_resync(fj_secoc_rx_t *rx, uint16_t resync_id, const uint8_t *resync, size_t len,
                                     const uint8_t trailer[FJ_SECOC_TRAILER_BYTES])
{
    if (rx == NULL) {
        return FJ_SECOC_BAD_LENGTH;
    }
    rx->status = resync_check(rx, resync_id, resync, len, trailer);
    return rx->status;
}

const char *fj_secoc_status_name(fj_secoc_status_t status)
{
    switch (status) {
    case FJ_SECOC_OK:
        return "OK";
    case FJ_SECOC_BAD_MAC:
        return "BAD_MAC";
    case FJ_SECOC_STALE:
        return "STALE";
    case FJ_SECOC_NOT_SYNCED:
        return "NOT_SYNCED";
    case FJ_SECOC_BAD_LENGTH:
        return "BAD_LENGTH";
    case FJ_SECOC_BAD_CHALLENGE:
        return "BAD_CHALLENGE";
    case FJ_SECOC_EXHAUSTED:
        return "EXHAUSTED";
    default:
        return "?";
    }
}
