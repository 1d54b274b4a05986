/* fj_e2e: AUTOSAR E2E Profile 1 style protection; see fj_e2e.h. */
#include "fj_e2e.h"

#define FJ_CRC8_POLY 0x1DU
#define FJ_CRC8_INIT 0xFFU
#define FJ_CRC8_XOR  0xFFU

/* Bitwise update: 8 iterations per byte; small, no table in flash. */
static uint8_t crc8_update(uint8_t crc, uint8_t byte)
{
    uint8_t c = (uint8_t)(crc ^ byte);
    for (unsigned i = 0U; i < 8U; ++i) {
        c = ((c & 0x80U) != 0U) ? (uint8_t)((uint8_t)(c << 1U) ^ FJ_CRC8_POLY) : (uint8_t)(c << 1U);
    }
    return c;
}

uint8_t fj_crc8_sae_j1850(const uint8_t *data, size_t len)
{
    uint8_t crc = FJ_CRC8_INIT;
    for (size_t i = 0U; (data != NULL) && (i < len); ++i) {
        crc = crc8_update(crc, data[i]);
    }
    return (uint8_t)(crc ^ FJ_CRC8_XOR);
}

uint8_t fj_e2e_crc(uint16_t data_id, const uint8_t *data, size_t len)
{
    uint8_t crc = FJ_CRC8_INIT;
    crc = crc8_update(crc, (uint8_t)(data_id & 0xFFU));
    crc = crc8_update(crc, (uint8_t)(data_id >> 8U));
    for (size_t i = 1U; (data != NULL) && (i < len); ++i) {
        crc = crc8_update(crc, data[i]);
    }
    return (uint8_t)(crc ^ FJ_CRC8_XOR);
}

void fj_e2e_tx_init(fj_e2e_tx_t *tx)
{
    if (tx != NULL) {
        tx->counter = 0U;
    }
}

uint8_t fj_e2e_tx_next(fj_e2e_tx_t *tx)
{
    if (tx == NULL) {
        return 0U;
    }
    const uint8_t c = (uint8_t)(tx->counter & FJ_E2E_COUNTER_MASK);
    tx->counter = (uint8_t)((c + 1U) & FJ_E2E_COUNTER_MASK);
    return c;
}

void fj_e2e_protect(uint16_t data_id, uint8_t counter, uint8_t *data, size_t len)
{
    if ((data == NULL) || (len < 2U)) {
        return;
    }
    const uint8_t keep = (uint8_t)(data[1] & (uint8_t)~FJ_E2E_COUNTER_MASK);
    data[1] = (uint8_t)(keep | (counter & FJ_E2E_COUNTER_MASK));
    data[0] = fj_e2e_crc(data_id, data, len);
}

void fj_e2e_rx_init(fj_e2e_rx_t *rx, uint8_t max_delta)
{
    if (rx == NULL) {
        return;
    }
    uint8_t m = max_delta;
    if (m < 1U) {
        m = 1U;
    }
    if (m > FJ_E2E_MAX_DELTA_LIMIT) {
        m = FJ_E2E_MAX_DELTA_LIMIT;
    }
    rx->max_delta_init = m;
    rx->max_delta = m;
    rx->last_counter = 0U;
    rx->lost = 0U;
    rx->waiting_first = true;
    rx->status = FJ_E2E_NO_NEW_DATA;
}

static fj_e2e_status_t accept(fj_e2e_rx_t *rx, uint8_t counter, uint8_t lost, fj_e2e_status_t s)
{
    rx->last_counter = counter;
    rx->max_delta = rx->max_delta_init;
    rx->lost = lost;
    return s;
}

static fj_e2e_status_t check(fj_e2e_rx_t *rx, uint16_t data_id, const uint8_t *data, size_t len)
{
    if (data == NULL) {
        if (!rx->waiting_first && (rx->max_delta < FJ_E2E_MAX_DELTA_LIMIT)) {
            rx->max_delta++;
        }
        return FJ_E2E_NO_NEW_DATA;
    }
    if ((len < 2U) || (fj_e2e_crc(data_id, data, len) != data[0])) {
        return FJ_E2E_WRONG_CRC;
    }
    const uint8_t counter = (uint8_t)(data[1] & FJ_E2E_COUNTER_MASK);
    if (rx->waiting_first) {
        rx->waiting_first = false;
        return accept(rx, counter, 0U, FJ_E2E_INITIAL);
    }
    const uint8_t delta = (uint8_t)((uint8_t)(counter - rx->last_counter) & FJ_E2E_COUNTER_MASK);
    if (delta == 0U) {
        return FJ_E2E_REPEATED;
    }
    if (delta == 1U) {
        return accept(rx, counter, 0U, FJ_E2E_OK);
    }
    if (delta <= rx->max_delta) {
        return accept(rx, counter, (uint8_t)(delta - 1U), FJ_E2E_OK_SOME_LOST);
    }
    return accept(rx, counter, 0U, FJ_E2E_WRONG_SEQUENCE);
}

fj_e2e_status_t fj_e2e_check(fj_e2e_rx_t *rx, uint16_t data_id, const uint8_t *data, size_t len)
{
    if (rx == NULL) {
        return FJ_E2E_NO_NEW_DATA;
    }
    rx->status = check(rx, data_id, data, len);
    return rx->status;
}

bool fj_e2e_status_usable(fj_e2e_status_t status)
{
    return (status == FJ_E2E_OK) || (status == FJ_E2E_OK_SOME_LOST) || (status == FJ_E2E_INITIAL);
}

const char *fj_e2e_status_name(fj_e2e_status_t status)
{
    switch (status) {
    case FJ_E2E_OK:
        return "OK";
    case FJ_E2E_NO_NEW_DATA:
        return "NO_NEW_DATA";
    case FJ_E2E_WRONG_CRC:
        return "WRONG_CRC";
    case FJ_E2E_INITIAL:
        return "INITIAL";
    case FJ_E2E_REPEATED:
        return "REPEATED";
    case FJ_E2E_OK_SOME_LOST:
        return "OK_SOME_LOST";
    case FJ_E2E_WRONG_SEQUENCE:
        return "WRONG_SEQUENCE";
    default:
        return "?";
    }
}
