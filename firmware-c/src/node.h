/*
 * The board-independent ECU node: the one place that maps regen.dbc's signals onto the control
 * law's quantities. Frames and a time in microseconds in, frames out; no I/O, no clock, no heap,
 * so a board (a C2000's CAN module, an STM32's bxCAN) and the host shim (SocketCAN) wrap the same
 * code. Decoding and packing are cantools' generated C (regen.c); encoding rounds to the nearest
 * raw value itself, because cantools' encoders truncate (see README.md).
 *
 * Free-running (regen_node_tick every step on the board's clock): EcuFast every step, EcuBrake
 * every 10 ms, EcuStatus every 20 ms. Lockstep: regen_node_on_frame returns 1 for a valid
 * PlantStep; regen_node_lockstep_step then runs that step and returns EcuBrake (on multiples of
 * 10 ms), EcuStatus (multiples of 20 ms) and EcuFast last, carrying the step's low byte. Until
 * the first PlantStep, send regen_node_heartbeat every 20 ms: the bench waits for it before it
 * sends step 0.
 */
#ifndef REGEN_NODE_H
#define REGEN_NODE_H

#include <stdint.h>

#include "law.h"
#include "supervisor.h"

typedef struct {
    uint16_t id; /* standard 11-bit id */
    uint8_t len;
    uint8_t data[8];
} regen_frame_t;

typedef struct {
    regen_frame_t frame[3];
    uint8_t count;
} regen_frames_t;

typedef struct {
    regen_cal_t cal;
    regen_law_t law;
    regen_supervisor_t sup;
    regen_inputs_t in;
    regen_outputs_t last;
    uint8_t counter_fast, counter_brake, counter_status;
    uint8_t version_mismatch, plant_safe_state;
    uint32_t step_us, next_step_us, steps;
    uint32_t encode_saturated; /* commands outside the DBC's ranges, saturated (a law bug) */
} regen_node_t;

/* A node with calibration `cal` running every `step_us` (1000; the plant's step below 1 kHz). */
void regen_node_init(regen_node_t *n, const regen_cal_t *cal, uint32_t step_us);

/* One received frame. Returns 1 and sets *step for a valid PlantStep tick, else 0. */
int regen_node_on_frame(regen_node_t *n, uint32_t now_us, const regen_frame_t *f, uint32_t *step);

/* Lockstep: the simulated time frames received now belong to (stamp them with it). */
uint32_t regen_node_lockstep_clock_us(const regen_node_t *n);

/* Lockstep: runs step k and fills `out` in send order (EcuFast last). */
void regen_node_lockstep_step(regen_node_t *n, uint32_t k, regen_frames_t *out);

/* Free-running: one step at now_us on the board's clock. */
void regen_node_tick(regen_node_t *n, uint32_t now_us, regen_frames_t *out);

/* The start-up heartbeat: EcuStatus in its Init state. */
void regen_node_heartbeat(regen_node_t *n, regen_frame_t *out);

/* Rounds value to the nearest raw value of a signal with this scale and offset, saturated to
 * [raw_min, raw_max]; NaN becomes the raw value nearest 0. Sets *saturated when it clamped. */
int64_t regen_encode_raw(double value, double scale, double offset, int64_t raw_min, int64_t raw_max, int *saturated);

#endif
