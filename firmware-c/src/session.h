/*
 * The session protocol of message set 2.0 (docs/board-contract.md, "Sessions" and "Lockstep"),
 * board side, sans-IO: which state the board is in, what a PlantSession, a PlantStep or the
 * plant's other frames do to it, and when the bench counts as lost. It takes decoded facts and the
 * board's clock (microseconds, any epoch, wrapping at 2^32) and says what the node must do; the
 * node (node.c) owns the frames. The same rules as the Rust node's (ecu/src/session.rs), so the
 * bench meets one behaviour whichever board it talks to:
 *
 * - Idle (power-up, after every session) -> Ready on a Start it can serve, Refused on one it
 *   cannot (another ProtocolMajor or MsgSetMajor, or a step length not in REGEN_STEP_LENGTHS_US);
 *   a Start with the id of the session it is in is the bench repeating itself and is ignored, one
 *   with another id replaces it (the bench restarted).
 * - Ready -> Running on PlantStep 0 (lockstep) or the first plant measurement (real time).
 * - Running -> Idle on End or Abort of its session, the answered LastStep, PlantStatus Finished
 *   (real time) or Aborted, or a bench silent for more than 5 s (lockstep) / 1 s (real time).
 * - A PlantStep whose counter repeats the last one's is a double reception: not run, not answered;
 *   one whose Step is not the next is not run either. Both are counted.
 */
#ifndef REGEN_SESSION_H
#define REGEN_SESSION_H

#include "regen_types.h"

/* The session protocol this board implements (EcuInfo.ProtocolMajor/Minor). */
#define REGEN_PROTOCOL_MAJOR 2u
#define REGEN_PROTOCOL_MINOR 0u

/* A session ends by itself after this long without a PLANT frame (microseconds). */
#define REGEN_BENCH_LOST_LOCKSTEP_US 5000000ul
#define REGEN_BENCH_LOST_REALTIME_US 1000000ul

typedef enum {
    REGEN_SESSION_IDLE = 0,
    REGEN_SESSION_READY = 1,
    REGEN_SESSION_RUNNING = 2,
    REGEN_SESSION_REFUSED = 3
} regen_session_state_t;

typedef enum {
    REGEN_REFUSAL_NONE = 0,
    REGEN_REFUSAL_PROTOCOL,    /* another session-protocol major */
    REGEN_REFUSAL_MESSAGE_SET, /* another message-set major */
    REGEN_REFUSAL_STEP_LENGTH  /* a step length this board cannot run */
} regen_refusal_t;

/* A PlantSession Start, decoded. */
typedef struct {
    uint8_t id; /* 1..255 */
    uint8_t lockstep;
    uint32_t step_us;
    uint8_t protocol_major, protocol_minor, msg_set_major, msg_set_minor;
} regen_session_start_t;

typedef enum {
    REGEN_ACTION_NONE = 0,
    REGEN_ACTION_JOIN,   /* reset every piece of run state for the session, answer Ready now */
    REGEN_ACTION_REFUSE, /* answer Refused now */
    REGEN_ACTION_END     /* the session is over: Idle */
} regen_action_t;

typedef struct {
    uint32_t sessions, refused, ended, bench_lost;
    uint32_t repeated_steps, out_of_sequence_steps, steps_outside_session;
} regen_session_counters_t;

typedef struct {
    regen_session_state_t state;
    uint8_t echo;        /* EcuInfo.SessionEcho: the session joined, refused or last run; 0 first */
    uint8_t in_session;  /* Ready or Running: `current` is the session */
    regen_session_start_t current; /* the session joined, or the Start refused */
    regen_refusal_t last_refusal;
    uint32_t next_step;  /* the Step the next PlantStep must carry */
    int16_t last_tick_counter; /* -1: none in this session */
    uint32_t last_plant_us;    /* board time of the last PLANT frame in this session */
    regen_session_counters_t counters;
} regen_session_t;

/* Whether the board runs this step length (1, 2, 4, 5, 8, 10 ms: the bench's rates). */
int regen_session_step_length_ok(uint32_t step_us);

/* Why a Start cannot be served (REGEN_REFUSAL_NONE if it can). */
regen_refusal_t regen_session_refusal(const regen_session_start_t *s);

void regen_session_init(regen_session_t *s);

/* A PlantSession Start / End / Abort at board time now_us. */
regen_action_t regen_session_on_start(regen_session_t *s, uint32_t now_us, const regen_session_start_t *start);
regen_action_t regen_session_on_end(regen_session_t *s, uint8_t id);

/* A PlantSession that changes nothing (the bench repeating its Start): still a PLANT frame, so
 * it keeps the bench alive (docs/board-contract.md: "no PLANT frame for 5 s"). */
void regen_session_keep_alive(regen_session_t *s, uint32_t now_us);

/* Any PLANT frame but PlantSession, whose E2E check passed (it keeps the bench alive). Returns 1
 * when it starts a real-time run (the first measurement after Ready). */
int regen_session_on_plant_frame(regen_session_t *s, uint32_t now_us);

/* A PlantStep with this Step and alive counter: 1 to run it. */
int regen_session_on_tick(regen_session_t *s, uint32_t step, uint8_t counter);

/* The answered LastStep, or PlantStatus Finished (real time) / Aborted. */
regen_action_t regen_session_on_run_over(regen_session_t *s);

/* Board time now_us passes: END once the bench has been silent for longer than the mode allows. */
regen_action_t regen_session_poll(regen_session_t *s, uint32_t now_us);

/* Microseconds from now_us until regen_session_poll would end the session (0: due); only
 * meaningful in a session. */
uint32_t regen_session_lost_in_us(const regen_session_t *s, uint32_t now_us);

#endif
