#include "supervisor.h"

#include "e2e.h"

#define TIMEOUT_CYCLES 10u
#define MAX_DELTA_COUNTER 2u
#define BAD_TO_INVALID 3u
#define GOOD_TO_VALID 2u

void regen_sup_init(regen_supervisor_t *s)
{
    regen_rx_counters_t zero = {0};
    s->len = 0;
    s->counters = zero;
}

int regen_sup_add(regen_supervisor_t *s, uint16_t id, uint8_t dlc, uint32_t cycle_ms)
{
    regen_sup_slot_t *slot;
    if (s->len >= REGEN_SUP_MAX_MESSAGES) {
        return 0;
    }
    slot = &s->slots[s->len++];
    slot->id = id;
    slot->dlc = dlc;
    slot->timeout_us = cycle_ms * 1000u * TIMEOUT_CYCLES;
    slot->last_rx_us = 0;
    slot->received = 0;
    slot->last_counter = -1;
    slot->bad_run = 0;
    slot->good_run = 0;
    slot->validity = REGEN_V_NEVER_RECEIVED;
    return 1;
}

static regen_sup_slot_t *find(regen_supervisor_t *s, uint16_t id)
{
    uint8_t i;
    for (i = 0; i < s->len; i++) {
        if (s->slots[i].id == id) {
            return &s->slots[i];
        }
    }
    return NULL;
}

static regen_rx_verdict_t classify(regen_supervisor_t *s, regen_sup_slot_t *slot, const uint8_t *data, uint8_t len)
{
    uint8_t counter, last, delta;
    if (len != slot->dlc) {
        return REGEN_RX_WRONG_LENGTH;
    }
    if (!regen_e2e_crc_ok(slot->id, data, len)) {
        return REGEN_RX_WRONG_CRC;
    }
    counter = regen_e2e_counter(data);
    if (counter > REGEN_E2E_COUNTER_MAX) {
        return REGEN_RX_INVALID_COUNTER;
    }
    if (slot->last_counter < 0) {
        return REGEN_RX_OK;
    }
    last = (uint8_t)slot->last_counter;
    delta = (uint8_t)((counter + 15u - last) % 15u);
    if (delta == 0) {
        return REGEN_RX_REPEATED;
    }
    if (delta == 1) {
        return REGEN_RX_OK;
    }
    if (delta <= MAX_DELTA_COUNTER + 1u) {
        s->counters.lost_frames += (uint32_t)(delta - 1u);
        return REGEN_RX_OK_SOME_LOST;
    }
    return REGEN_RX_WRONG_SEQUENCE;
}

regen_rx_verdict_t regen_sup_on_frame(regen_supervisor_t *s, uint32_t now_us, uint16_t id, const uint8_t *data,
                                      uint8_t len)
{
    regen_rx_counters_t *c = &s->counters;
    regen_sup_slot_t *slot = find(s, id);
    regen_rx_verdict_t v;
    if (slot == NULL) {
        c->unknown_id++;
        return REGEN_RX_UNKNOWN_ID;
    }
    v = classify(s, slot, data, len);
    switch (v) {
    case REGEN_RX_OK: c->ok++; break;
    case REGEN_RX_OK_SOME_LOST: c->ok_some_lost++; break;
    case REGEN_RX_REPEATED: c->repeated++; break;
    case REGEN_RX_WRONG_SEQUENCE: c->wrong_sequence++; break;
    case REGEN_RX_WRONG_CRC: c->wrong_crc++; break;
    case REGEN_RX_INVALID_COUNTER: c->invalid_counter++; break;
    case REGEN_RX_WRONG_LENGTH: c->wrong_length++; break;
    default: break;
    }
    /* A frame with a good CRC resynchronises the counter, even when its sequence was wrong. */
    if (v == REGEN_RX_OK || v == REGEN_RX_OK_SOME_LOST || v == REGEN_RX_WRONG_SEQUENCE || v == REGEN_RX_REPEATED) {
        slot->last_counter = (int16_t)regen_e2e_counter(data);
    }
    if (regen_rx_usable(v)) {
        int was_bad = slot->validity == REGEN_V_INVALID || slot->validity == REGEN_V_TIMEOUT;
        slot->last_rx_us = now_us;
        slot->received = 1;
        slot->bad_run = 0;
        if (slot->good_run < 255u) {
            slot->good_run++;
        }
        if (!was_bad || slot->good_run >= GOOD_TO_VALID) {
            slot->validity = REGEN_V_VALID;
        }
    } else {
        slot->good_run = 0;
        if (slot->bad_run < 255u) {
            slot->bad_run++;
        }
        if (slot->bad_run >= BAD_TO_INVALID) {
            slot->validity = REGEN_V_INVALID;
        }
    }
    return v;
}

void regen_sup_poll(regen_supervisor_t *s, uint32_t now_us)
{
    uint8_t i;
    for (i = 0; i < s->len; i++) {
        regen_sup_slot_t *slot = &s->slots[i];
        /* Never received counts from t = 0; unsigned subtraction survives the clock's wrap. */
        uint32_t age = now_us - (slot->received ? slot->last_rx_us : 0u);
        if (slot->validity != REGEN_V_TIMEOUT && age > slot->timeout_us) {
            if (slot->validity == REGEN_V_VALID) {
                s->counters.timeouts++;
            }
            slot->validity = REGEN_V_TIMEOUT;
            slot->good_run = 0;
        }
    }
}

regen_validity_t regen_sup_validity(const regen_supervisor_t *s, uint16_t id)
{
    uint8_t i;
    for (i = 0; i < s->len; i++) {
        if (s->slots[i].id == id) {
            return s->slots[i].validity;
        }
    }
    return REGEN_V_NEVER_RECEIVED;
}
