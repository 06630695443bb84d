/*
 * Receive supervision of the plant's messages, sans-IO: frames and a time in microseconds go in,
 * a validity per message comes out. The same rules as the bench's own supervisor
 * (firmware-link/src/supervision.rs), so a C board and the Rust node judge a link alike:
 *
 * - timeout: 10 cycle times (GenMsgCycleTime) without a usable frame;
 * - every frame classified in AUTOSAR E2E Profile 1 terms: OK, OK-SOME-LOST (the counter jumped by
 *   2 or 3), REPEATED, WRONG-SEQUENCE (a larger jump, or backwards), WRONG-CRC, plus wrong length
 *   and the invalid counter 15; only OK and OK-SOME-LOST frames may be used;
 * - debounced: invalid after 3 bad frames in a row, valid again after 2 good ones.
 */
#ifndef REGEN_SUPERVISOR_H
#define REGEN_SUPERVISOR_H

#include "regen_types.h"

#define REGEN_SUP_MAX_MESSAGES 8u

typedef enum {
    REGEN_V_NEVER_RECEIVED = 0,
    REGEN_V_VALID,
    REGEN_V_TIMEOUT,
    REGEN_V_INVALID
} regen_validity_t;

typedef enum {
    REGEN_RX_OK = 0,
    REGEN_RX_OK_SOME_LOST,
    REGEN_RX_REPEATED,
    REGEN_RX_WRONG_SEQUENCE,
    REGEN_RX_WRONG_CRC,
    REGEN_RX_INVALID_COUNTER,
    REGEN_RX_WRONG_LENGTH,
    REGEN_RX_UNKNOWN_ID
} regen_rx_verdict_t;

typedef struct {
    uint32_t ok, ok_some_lost, lost_frames, repeated, wrong_sequence, wrong_crc, invalid_counter,
        wrong_length, unknown_id, timeouts;
} regen_rx_counters_t;

typedef struct {
    uint16_t id;
    uint8_t dlc;
    uint32_t timeout_us;
    uint32_t last_rx_us;
    uint8_t received;     /* a usable frame has arrived (last_rx_us is set) */
    int16_t last_counter; /* -1: none yet */
    uint8_t bad_run, good_run;
    regen_validity_t validity;
} regen_sup_slot_t;

typedef struct {
    regen_sup_slot_t slots[REGEN_SUP_MAX_MESSAGES];
    uint8_t len;
    regen_rx_counters_t counters;
} regen_supervisor_t;

/* Empties the table. */
void regen_sup_init(regen_supervisor_t *s);

/* Supervises message `id` of `dlc` bytes sent every `cycle_ms`; 0 when the table is full. */
int regen_sup_add(regen_supervisor_t *s, uint16_t id, uint8_t dlc, uint32_t cycle_ms);

/* Classifies one received standard-id frame. Times are microseconds on any clock that wraps at 2^32. */
regen_rx_verdict_t regen_sup_on_frame(regen_supervisor_t *s, uint32_t now_us, uint16_t id, const uint8_t *data,
                                      uint8_t len);

/* Turns messages whose timeout has passed into REGEN_V_TIMEOUT. */
void regen_sup_poll(regen_supervisor_t *s, uint32_t now_us);

/* The validity of `id` (REGEN_V_NEVER_RECEIVED for a message not in the table). */
regen_validity_t regen_sup_validity(const regen_supervisor_t *s, uint16_t id);

/* Whether a frame with this verdict may update the inputs. */
static inline int regen_rx_usable(regen_rx_verdict_t v)
{
    return v == REGEN_RX_OK || v == REGEN_RX_OK_SOME_LOST;
}

#endif
