/*
 * The board-independent ECU node: the one place that maps regen.dbc's signals onto the control
 * law's quantities, and the session protocol of message set 2.0 around it (session.h). Frames and
 * the board's clock in, frames out; no I/O, no heap, so a board (a C2000's CAN module, an STM32's
 * bxCAN) and the host shim (SocketCAN) wrap the same code. Decoding and packing are cantools'
 * generated C (regen.c); encoding rounds to the nearest raw value itself, because cantools'
 * encoders truncate (see README.md).
 *
 * A board does two things, whatever its CAN driver:
 * - regen_node_receive for every received frame, and
 * - regen_node_poll whenever regen_node_poll_in_us says (at the latest), and after receiving;
 * both fill `out` with the frames to send at once, in order. Times are the board's clock in
 * microseconds, any epoch, wrapping at 2^32 (71 minutes).
 *
 * Outside a session the node sends EcuInfo every 20 ms (Idle, Ready or Refused). A PlantSession
 * Start resets every piece of run state (regen_run_t: supervision, the law's integrators, every
 * alive counter, the step bookkeeping), takes StepLength as the control period and answers
 * Ready at once. Then:
 * - lockstep: each PlantStep k runs one control step and answers EcuBrake (k a multiple of
 *   10 ms / step), EcuStatus (of 20 ms / step) and EcuFast last with StepEcho = k & 0xFF; frames
 *   received after tick k-1 are stamped with the simulated time k x step;
 * - real time: from the first plant measurement, a control step every step length on the board's
 *   clock (missed periods are skipped, not run in a burst), frames on their cycle times.
 *
 * Both are called from one context only (a board's background loop, or one interrupt): on a
 * C2000 the receive interrupt queues frames and the background loop feeds them in (c2000/).
 */
#ifndef REGEN_NODE_H
#define REGEN_NODE_H

#include "law.h"
#include "regen_types.h"
#include "session.h"
#include "supervisor.h"

#define REGEN_FRAMES_MAX 4u

typedef struct {
    uint16_t id; /* standard 11-bit id */
    uint8_t len;
    uint8_t data[8]; /* one octet per element, 0..255 */
} regen_frame_t;

typedef struct {
    regen_frame_t frame[REGEN_FRAMES_MAX];
    uint8_t count;
} regen_frames_t;

/* The board's CAN controller as its driver reads it (EcuStatus.CanBusState, EcuInfo TEC/REC). */
typedef enum {
    REGEN_CAN_ERROR_ACTIVE = 0,
    REGEN_CAN_ERROR_WARNING = 1,
    REGEN_CAN_ERROR_PASSIVE = 2,
    REGEN_CAN_BUS_OFF = 3
} regen_can_state_t;

typedef struct {
    regen_can_state_t state;
    uint8_t tec, rec; /* saturated at 255 */
} regen_bus_health_t;

/* Everything a session Start resets. */
typedef struct {
    regen_law_t law;
    regen_supervisor_t sup;
    regen_inputs_t in;
    regen_outputs_t last;
    uint8_t counter_fast, counter_brake, counter_status;
    uint8_t version_mismatch, plant_safe_state;
    uint32_t step_us;      /* the control period: the session's StepLength */
    uint32_t next_step_us; /* lockstep: the simulated time frames received now belong to;
                              real time: the board time of the next step */
    uint32_t t0_us;        /* real time: the board time the run started (supervision counts from it) */
    uint32_t steps;
    uint32_t encode_saturated; /* commands outside the DBC's ranges, saturated (a law bug) */
} regen_run_t;

typedef struct {
    regen_cal_t cal;
    regen_session_t session;
    regen_run_t run;
    uint8_t counter_info;
    uint8_t info_due; /* the next EcuInfo is due at once (power-up) */
    uint32_t next_info_us;
    regen_bus_health_t bus;
    uint32_t dropped_frames;  /* frames that did not fit `out` (never with this schedule) */
    uint32_t rejected_events; /* PlantStep / PlantSession frames failing E2E, length or value table */
    /* Totals over every session (the run's own counters restart at each Start). */
    regen_rx_counters_t rx_total;
    uint32_t steps_total, encode_saturated_total;
} regen_node_t;

/* A node with calibration `cal`, Idle. */
void regen_node_init(regen_node_t *n, const regen_cal_t *cal);

/* One received frame at board time now_us. */
void regen_node_receive(regen_node_t *n, uint32_t now_us, const regen_frame_t *f, regen_frames_t *out);

/* What is due at board time now_us: EcuInfo outside a session, a real-time control step, the
 * bench-lost check. */
void regen_node_poll(regen_node_t *n, uint32_t now_us, regen_frames_t *out);

/* Microseconds from now_us until regen_node_poll next has work (0: now). */
uint32_t regen_node_poll_in_us(const regen_node_t *n, uint32_t now_us);

/* The driver's reading of the CAN controller, reported from the next frame on. */
void regen_node_set_bus_health(regen_node_t *n, const regen_bus_health_t *h);

/* The state from a CAN controller's error counters (ISO 11898-1: warning at 96, passive at 128);
 * bus-off comes from the controller's own flag. */
regen_can_state_t regen_can_state_of(unsigned tec, unsigned rec, int bus_off);

regen_session_state_t regen_node_session_state(const regen_node_t *n);

/* Receive counters over every session so far, the current one included. */
regen_rx_counters_t regen_node_rx_totals(const regen_node_t *n);

/* Rounds value to the nearest raw value of a signal with this scale and offset, saturated to
 * [raw_min, raw_max]; NaN becomes the raw value nearest 0. Sets *saturated when it clamped. In
 * the float path (REGEN_FLOAT) this is float arithmetic with a 32-bit raw value. */
regen_raw_t regen_encode_raw(regen_real_t value, regen_real_t scale, regen_real_t offset, regen_raw_t raw_min,
                             regen_raw_t raw_max, int *saturated);

#endif
