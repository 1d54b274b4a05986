#include "fj_g4_can.h"

#include <string.h>

#include "fj_g4_board.h"
#include "fj_g4_regs.h"

/* 1 Mbit/s from 170 MHz: 170 MHz / 5 / (1 + 25 + 8) = 1 000 000 (see fj_g4_can.h). */
#define FJ_G4_CAN_BRP   5U
#define FJ_G4_CAN_TSEG1 25U
#define FJ_G4_CAN_TSEG2 8U
#define FJ_G4_CAN_SJW   8U

typedef char fj_g4_can_bitrate_check
    [(FJ_G4_SYSCLK_HZ / FJ_G4_CAN_BRP / (1U + FJ_G4_CAN_TSEG1 + FJ_G4_CAN_TSEG2) == 1000000UL) ? 1 : -1];

static fj_can_frame_t txq[FJ_G4_CAN_TXQ];
static uint32_t txq_head; /* next to send */
static uint32_t txq_count;
static fj_g4_can_stats_t stats;

static uint32_t pack(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

static void unpack(uint32_t w, uint8_t *b)
{
    for (uint32_t i = 0U; i < 4U; i++) {
        b[i] = (uint8_t)((w >> (8U * i)) & 0xFFU);
    }
}

void fj_g4_can_init(uint8_t node)
{
    G4_RCC_CCIPR = (G4_RCC_CCIPR & ~G4_RCC_CCIPR_FDCANSEL_MASK) | G4_RCC_CCIPR_FDCANSEL_PCLK1;
    G4_RCC_AHB2ENR |= G4_RCC_AHB2ENR_GPIOAEN;
    G4_RCC_APB1ENR1 |= G4_RCC_APB1ENR1_FDCANEN;
    (void)G4_RCC_APB1ENR1;
    fj_g4_gpio_af(G4_GPIOA, 11U, 9U); /* FDCAN1_RX */
    fj_g4_gpio_af(G4_GPIOA, 12U, 9U); /* FDCAN1_TX */

    /* Configuration: INIT, then CCE unlocks the protected registers. */
    G4_FDCAN_CCCR &= ~G4_FDCAN_CCCR_CSR;
    G4_FDCAN_CCCR |= G4_FDCAN_CCCR_INIT;
    while ((G4_FDCAN_CCCR & G4_FDCAN_CCCR_INIT) == 0U) {
    }
    G4_FDCAN_CCCR |= G4_FDCAN_CCCR_CCE;
    G4_FDCAN_CCCR &= ~(G4_FDCAN_CCCR_FDOE | G4_FDCAN_CCCR_BRSE | G4_FDCAN_CCCR_DAR); /* classic CAN,
                                                                            automatic retransmission */
    G4_FDCAN_NBTP = G4_FDCAN_NBTP_VALUE(FJ_G4_CAN_BRP, FJ_G4_CAN_TSEG1, FJ_G4_CAN_TSEG2, FJ_G4_CAN_SJW);

    for (uint32_t i = 0U; i < G4_SRAMCAN_WORDS; i++) {
        G4_SRAMCAN_WORD(4U * i) = 0U;
    }
    const uint32_t id = (uint32_t)FJ_PROTO_CAN_ID(node, 0U);
    const uint32_t mask = FJ_PROTO_ID_MAX & ~FJ_PROTO_CMD_MASK; /* 0x7E0 */
    G4_SRAMCAN_WORD(G4_SRAMCAN_FLS) = G4_FDCAN_SFT_CLASSIC | G4_FDCAN_SFEC_FIFO0 | (id << 16) | mask;
    G4_FDCAN_RXGFC = G4_FDCAN_RXGFC_LSS(1U) | G4_FDCAN_RXGFC_ANFS_REJECT | G4_FDCAN_RXGFC_ANFE_REJECT |
                     G4_FDCAN_RXGFC_RRFS | G4_FDCAN_RXGFC_RRFE;
    G4_FDCAN_TXBC = 0U; /* TFQM = 0: Tx FIFO, frames leave in the order they were queued */

    G4_FDCAN_ILS = 0U; /* every interrupt group on line 0 (FDCAN1_IT0) */
    G4_FDCAN_IE = G4_FDCAN_IR_RF0N | G4_FDCAN_IR_RF0L | G4_FDCAN_IR_TC | G4_FDCAN_IR_BO;
    G4_FDCAN_TXBTIE = 0x7U; /* TC for all three Tx buffers */
    G4_FDCAN_ILE = G4_FDCAN_ILE_EINT0;
    G4_FDCAN_IR = 0xFFFFFFFFUL;

    txq_head = 0U;
    txq_count = 0U;
    G4_FDCAN_CCCR &= ~G4_FDCAN_CCCR_INIT; /* joins the bus after 11 recessive bits; CCE clears */
}

bool fj_g4_can_receive(fj_can_frame_t *frame)
{
    for (;;) {
        const uint32_t status = G4_FDCAN_RXF0S;
        if (G4_FDCAN_RXF0S_F0FL(status) == 0U) {
            return false;
        }
        const uint32_t index = G4_FDCAN_RXF0S_F0GI(status);
        const uint32_t base = G4_SRAMCAN_RF0 + index * G4_SRAMCAN_ELEMENT;
        const uint32_t r0 = G4_SRAMCAN_WORD(base);
        const uint32_t r1 = G4_SRAMCAN_WORD(base + 4U);
        uint8_t data[8];
        unpack(G4_SRAMCAN_WORD(base + 8U), &data[0]);
        unpack(G4_SRAMCAN_WORD(base + 12U), &data[4]);
        G4_FDCAN_RXF0A = index;
        stats.rx++;
        if ((r0 & (G4_FDCAN_E0_XTD | G4_FDCAN_E0_RTR)) != 0U || (r1 & G4_FDCAN_E1_FDF) != 0U) {
            continue; /* the filters reject these; never hand one on */
        }
        frame->id = (r0 >> G4_FDCAN_E0_STDID_SHIFT) & FJ_PROTO_ID_MAX;
        frame->dlc = (uint8_t)((r1 >> G4_FDCAN_E1_DLC_SHIFT) & 0xFU);
        const uint32_t len = (frame->dlc < 8U) ? frame->dlc : 8U;
        memset(frame->data, 0, sizeof frame->data);
        memcpy(frame->data, data, len);
        return true;
    }
}

void fj_g4_can_pump(void)
{
    while (txq_count > 0U) {
        const uint32_t status = G4_FDCAN_TXFQS;
        if ((status & G4_FDCAN_TXFQS_TFQF) != 0U) {
            return;
        }
        const fj_can_frame_t *f = &txq[txq_head];
        const uint32_t index = G4_FDCAN_TXFQS_TFQPI(status);
        if (index >= G4_SRAMCAN_TX_ELEMENTS) { /* TFQPI is 2 bits; 3 would write past the message RAM */
            stats.tx_bad_index++;
            return;
        }
        const uint32_t base = G4_SRAMCAN_TXB + index * G4_SRAMCAN_ELEMENT;
        const uint32_t dlc = (f->dlc < 8U) ? f->dlc : 8U;
        G4_SRAMCAN_WORD(base) = (f->id & FJ_PROTO_ID_MAX) << G4_FDCAN_E0_STDID_SHIFT;
        G4_SRAMCAN_WORD(base + 4U) = dlc << G4_FDCAN_E1_DLC_SHIFT; /* classic, no Tx event */
        G4_SRAMCAN_WORD(base + 8U) = pack(&f->data[0]);
        G4_SRAMCAN_WORD(base + 12U) = pack(&f->data[4]);
        G4_FDCAN_TXBAR = G4_BIT(index);
        txq_head = (txq_head + 1U) % FJ_G4_CAN_TXQ;
        txq_count--;
        stats.tx++;
    }
}

bool fj_g4_can_send(const fj_can_frame_t *frame)
{
    if (txq_count >= FJ_G4_CAN_TXQ) {
        stats.tx_dropped++;
        return false;
    }
    txq[(txq_head + txq_count) % FJ_G4_CAN_TXQ] = *frame;
    txq_count++;
    fj_g4_can_pump();
    return true;
}

uint32_t fj_g4_can_service(void)
{
    const uint32_t flags = G4_FDCAN_IR;
    G4_FDCAN_IR = flags; /* write 1 to clear */
    if ((flags & G4_FDCAN_IR_RF0L) != 0U) {
        stats.rx_lost++;
    }
    if (((flags & G4_FDCAN_IR_BO) != 0U) && fj_g4_can_is_bus_off()) {
        stats.bus_off++;
        G4_FDCAN_CCCR &= ~G4_FDCAN_CCCR_INIT; /* bus-off set INIT: start the recovery sequence */
    }
    return flags;
}

bool fj_g4_can_is_bus_off(void) { return (G4_FDCAN_PSR & G4_FDCAN_PSR_BO) != 0U; }

const fj_g4_can_stats_t *fj_g4_can_stats(void) { return &stats; }
