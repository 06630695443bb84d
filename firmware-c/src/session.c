#include "session.h"

#include "regen_meta.h"

int regen_session_step_length_ok(uint32_t step_us)
{
    return step_us == 1000u || step_us == 2000u || step_us == 4000u || step_us == 5000u || step_us == 8000u ||
           step_us == 10000u;
}

regen_refusal_t regen_session_refusal(const regen_session_start_t *s)
{
    if (s->protocol_major != REGEN_PROTOCOL_MAJOR) {
        return REGEN_REFUSAL_PROTOCOL;
    }
    if (s->msg_set_major != REGEN_MSG_SET_MAJOR) {
        return REGEN_REFUSAL_MESSAGE_SET;
    }
    if (!regen_session_step_length_ok(s->step_us)) {
        return REGEN_REFUSAL_STEP_LENGTH;
    }
    return REGEN_REFUSAL_NONE;
}

void regen_session_init(regen_session_t *s)
{
    regen_session_counters_t zero = {0};
    s->state = REGEN_SESSION_IDLE;
    s->echo = 0;
    s->in_session = 0;
    s->current.id = 0;
    s->current.lockstep = 0;
    s->current.step_us = 0;
    s->current.protocol_major = s->current.protocol_minor = 0;
    s->current.msg_set_major = s->current.msg_set_minor = 0;
    s->last_refusal = REGEN_REFUSAL_NONE;
    s->next_step = 0;
    s->last_tick_counter = -1;
    s->last_plant_us = 0;
    s->counters = zero;
}

regen_action_t regen_session_on_start(regen_session_t *s, uint32_t now_us, const regen_session_start_t *start)
{
    regen_refusal_t why;
    if (s->in_session && s->current.id == start->id) {
        return REGEN_ACTION_NONE; /* the bench repeats its Start until it hears Ready */
    }
    s->echo = start->id;
    s->current = *start; /* kept when refused too, for the report; in_session says whether it runs */
    why = regen_session_refusal(start);
    s->last_refusal = why;
    if (why != REGEN_REFUSAL_NONE) {
        s->state = REGEN_SESSION_REFUSED;
        s->in_session = 0;
        s->counters.refused++;
        return REGEN_ACTION_REFUSE;
    }
    s->state = REGEN_SESSION_READY;
    s->in_session = 1;
    s->next_step = 0;
    s->last_tick_counter = -1;
    s->last_plant_us = now_us;
    s->counters.sessions++;
    return REGEN_ACTION_JOIN;
}

static regen_action_t finish(regen_session_t *s)
{
    s->state = REGEN_SESSION_IDLE;
    s->in_session = 0;
    s->counters.ended++;
    return REGEN_ACTION_END;
}

regen_action_t regen_session_on_end(regen_session_t *s, uint8_t id)
{
    return s->in_session && s->current.id == id ? finish(s) : REGEN_ACTION_NONE;
}

void regen_session_keep_alive(regen_session_t *s, uint32_t now_us)
{
    if (s->in_session) {
        s->last_plant_us = now_us;
    }
}

int regen_session_on_plant_frame(regen_session_t *s, uint32_t now_us)
{
    if (!s->in_session) {
        return 0;
    }
    s->last_plant_us = now_us;
    if (s->state == REGEN_SESSION_READY && !s->current.lockstep) {
        s->state = REGEN_SESSION_RUNNING;
        return 1;
    }
    return 0;
}

int regen_session_on_tick(regen_session_t *s, uint32_t step, uint8_t counter)
{
    if (!s->in_session || !s->current.lockstep) {
        s->counters.steps_outside_session++;
        return 0;
    }
    if (s->last_tick_counter == (int16_t)counter) {
        s->counters.repeated_steps++;
        return 0;
    }
    s->last_tick_counter = (int16_t)counter;
    if (step != s->next_step) {
        s->counters.out_of_sequence_steps++;
        return 0;
    }
    s->state = REGEN_SESSION_RUNNING;
    s->next_step = step + 1u;
    return 1;
}

regen_action_t regen_session_on_run_over(regen_session_t *s)
{
    return s->in_session ? finish(s) : REGEN_ACTION_NONE;
}

static uint32_t lost_limit_us(const regen_session_t *s)
{
    return s->current.lockstep ? (uint32_t)REGEN_BENCH_LOST_LOCKSTEP_US : (uint32_t)REGEN_BENCH_LOST_REALTIME_US;
}

regen_action_t regen_session_poll(regen_session_t *s, uint32_t now_us)
{
    /* Unsigned subtraction: the board's clock may wrap. */
    if (s->in_session && now_us - s->last_plant_us > lost_limit_us(s)) {
        s->counters.bench_lost++;
        return finish(s);
    }
    return REGEN_ACTION_NONE;
}

uint32_t regen_session_lost_in_us(const regen_session_t *s, uint32_t now_us)
{
    uint32_t silent = now_us - s->last_plant_us, limit = lost_limit_us(s);
    return silent > limit ? 0u : limit - silent + 1u;
}
