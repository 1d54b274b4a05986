/**
 * fj_g4_can: FDCAN1 of the STM32G474 in classic CAN mode at 1 Mbit/s, register-level (RM0440,
 * "Controller area network with flexible data rate").
 *
 * Bit timing: kernel clock PCLK1 = 170 MHz (RCC_CCIPR.FDCANSEL = PCLK1), prescaler 5, so one time
 * quantum is 29.4 ns and a bit 34 tq: sync 1 + TSEG1 25 + TSEG2 8, sample point 26/34 = 76.5 %,
 * SJW 8 tq. Oscillator tolerance of this timing: min(PS2)/(2 (13 bit - PS2)) = 8/868 = 0.92 %
 * per node (CAN's rule), within which both clocks must stay.
 *
 * Acceptance: one classic (ID, mask) filter, ID node << 5, mask 0x7E0: every standard data frame of
 * this node (commands 0 .. 31) goes to Rx FIFO 0; all other frames, extended and remote frames are
 * rejected by the hardware. Receiving: fj_g4_can_receive() empties Rx FIFO 0 (3 elements), from
 * the FDCAN1_IT0 interrupt (RF0N). Sending: frames go through a software queue of
 * FJ_G4_CAN_TXQ frames into the 3-element Tx FIFO, in order; each transmission-complete interrupt
 * (TC) refills it (fj_g4_can_pump()). Pins: PA11 = FDCAN1_RX, PA12 = FDCAN1_TX (AF9).
 *
 * Not reentrant: call everything from handlers of one priority (fj_g4_board.h).
 */
#ifndef FJ_G4_CAN_H
#define FJ_G4_CAN_H

#include <stdbool.h>
#include <stdint.h>

#include "fj_proto.h"

#define FJ_G4_CAN_TXQ 16U

typedef struct {
    uint32_t rx;           /**< frames taken from Rx FIFO 0 */
    uint32_t rx_lost;      /**< Rx FIFO 0 overflows (RF0L) */
    uint32_t tx;           /**< frames handed to the hardware */
    uint32_t tx_dropped;   /**< frames refused because the software queue was full */
    uint32_t bus_off;      /**< bus-off events (each one restarts the controller) */
    uint32_t tx_bad_index; /**< Tx FIFO put indices beyond its 3 elements (nothing written; the port latches CAN_TX) */
} fj_g4_can_stats_t;

/** Configures FDCAN1 and its pins and starts it on the bus (interrupt line 0: RF0N, RF0L, TC, BO;
 *  the NVIC side is the caller's). */
void fj_g4_can_init(uint8_t node);

/** The next frame of Rx FIFO 0, or false when it is empty. */
bool fj_g4_can_receive(fj_can_frame_t *frame);

/** Queues a frame for transmission; false (and counted) when the queue is full. */
bool fj_g4_can_send(const fj_can_frame_t *frame);

/** Moves queued frames into free Tx FIFO elements. */
void fj_g4_can_pump(void);

/** Reads and clears the interrupt flags (G4_FDCAN_IR_*), counts lost frames and bus-off events,
 *  and restarts the controller after a bus-off (it rejoins after 129 x 11 recessive bits). */
uint32_t fj_g4_can_service(void);

/** The controller is bus-off now. */
bool fj_g4_can_is_bus_off(void);

const fj_g4_can_stats_t *fj_g4_can_stats(void);

#endif /* FJ_G4_CAN_H */
