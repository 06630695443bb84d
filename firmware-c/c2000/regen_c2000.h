/*
 * The C template on a TMS320 (C2000) with the DCAN module, through C2000Ware's driverlib: the
 * glue a TMS320F28379D or TMS320F280039C project adds around the node. It is compiled and tested
 * on the host against a recording fake of the driverlib calls it makes (test/c2000_fake/,
 * test/test_c2000.c); on a board, #include "driverlib.h" is C2000Ware's.
 *
 * Division of work, which is what serialises the node (nothing here disables interrupts):
 * - regen_c2000_isr, the CAN line-0 interrupt: takes each pending receive object with
 *   CAN_readMessage (interface register set IF2) into a ring of frames, and the controller's
 *   status on a status interrupt. It never touches the node.
 * - regen_c2000_poll, the background loop (or one timer interrupt, never both): empties the ring
 *   into regen_node_receive, runs regen_node_poll, reads the error counters, and sends with
 *   CAN_sendMessage (interface register set IF1). It is the only context that touches the node.
 *   The ring's head is written only by the ISR and its tail only by the poll, each a 16-bit
 *   store (one instruction on the C28x), so no lock is needed.
 * - The board's 1 ms timer only keeps the clock the poll reads (e.g. CPU timer 0 counting
 *   microseconds); call regen_c2000_poll at least every regen_c2000_poll_in_us.
 *
 * Message objects: 1 EcuBrake, 2 EcuStatus, 3 EcuFast, 4 EcuInfo (the DCAN sends pending objects
 * lowest number first, so a step's EcuFast leaves after its EcuBrake and EcuStatus as the
 * lockstep contract requires), 5..12 the plant's messages, one each, exact id match (no mask,
 * as C2000Ware's can_ex2_loopback_interrupts sets up its receive object), receive interrupt on.
 * A frame still waiting in its transmit object when the next one of that message is sent is
 * replaced by the newer one (CAN_sendMessage overwrites it) and counted in tx_replaced.
 */
#ifndef REGEN_C2000_H
#define REGEN_C2000_H

#include "driverlib.h"
#include "node.h"

#define REGEN_C2000_OBJ_ECU_BRAKE 1u
#define REGEN_C2000_OBJ_ECU_STATUS 2u
#define REGEN_C2000_OBJ_ECU_FAST 3u
#define REGEN_C2000_OBJ_ECU_INFO 4u
#define REGEN_C2000_OBJ_FIRST_RX 5u
#define REGEN_C2000_RX_OBJECTS 8u
#define REGEN_C2000_RING 16u /* a power of two */

/* DCAN bit timing: what CAN_setBitTiming takes (register fields, each the value minus 1) and
 * what it means. */
typedef struct {
    uint16_t prescaler, prescaler_extension, tseg1, tseg2, sjw; /* CAN_setBitTiming's arguments */
    uint16_t tq_per_bit, brp;
    uint16_t sample_point_permille; /* (1 + TSEG1) / tq_per_bit */
} regen_c2000_bit_timing_t;

/* Bit timing for `bit_rate` from the CAN module's clock: the most time quanta per bit (8..20)
 * that divide the clock exactly, the sample point at 75 % or just above, SJW = min(4, TSEG2).
 * Returns 0 when no exact prescaler exists. */
int regen_c2000_bit_timing(uint32_t can_clock_hz, uint32_t bit_rate, regen_c2000_bit_timing_t *t);

typedef struct {
    uint32_t base;
    regen_node_t node;
    volatile regen_frame_t ring[REGEN_C2000_RING];
    volatile uint16_t head, tail;
    volatile uint16_t bus_off; /* BOff from the last status interrupt */
    volatile uint32_t rx_frames, rx_ring_full, status_irqs, spurious_irqs;
    uint32_t tx_frames, tx_replaced, tx_unknown_id;
    regen_c2000_bit_timing_t timing;
} regen_c2000_t;

/* Sets up the DCAN at `base` (CANA_BASE, CANB_BASE) for 1 Mbit/s from can_clock_hz, its message
 * objects and interrupts, and starts it. Pins, clocks and the PIE (Interrupt_register(INT_CANA0,
 * ...)) are the board's. Returns 0 if the clock gives no exact 1 Mbit/s. */
int regen_c2000_init(regen_c2000_t *b, uint32_t base, uint32_t can_clock_hz, const regen_cal_t *cal);

/* The body of the CAN line-0 interrupt (the board's ISR then acknowledges PIE group 9). */
void regen_c2000_isr(regen_c2000_t *b);

/* The background's work at board time now_us. */
void regen_c2000_poll(regen_c2000_t *b, uint32_t now_us);

/* Microseconds until regen_c2000_poll must run again at the latest (0: now). */
uint32_t regen_c2000_poll_in_us(const regen_c2000_t *b, uint32_t now_us);

#endif
