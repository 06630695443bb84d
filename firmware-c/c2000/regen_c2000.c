#include "regen_c2000.h"

#include "regen.h"

/* The plant's messages, in receive-object order from REGEN_C2000_OBJ_FIRST_RX. */
static const uint16_t rx_ids[REGEN_C2000_RX_OBJECTS] = {
    REGEN_PLANT_FAST_FRAME_ID,    REGEN_PLANT_STEP_FRAME_ID,   REGEN_PLANT_SESSION_FRAME_ID,
    REGEN_PLANT_CHASSIS_FRAME_ID, REGEN_PLANT_DRIVER_FRAME_ID, REGEN_PLANT_BATTERY_FRAME_ID,
    REGEN_PLANT_BMS_FRAME_ID,     REGEN_PLANT_STATUS_FRAME_ID,
};
static const uint16_t rx_lens[REGEN_C2000_RX_OBJECTS] = {
    REGEN_PLANT_FAST_LENGTH,    REGEN_PLANT_STEP_LENGTH,   REGEN_PLANT_SESSION_LENGTH, REGEN_PLANT_CHASSIS_LENGTH,
    REGEN_PLANT_DRIVER_LENGTH, REGEN_PLANT_BATTERY_LENGTH, REGEN_PLANT_BMS_LENGTH,     REGEN_PLANT_STATUS_LENGTH,
};

int regen_c2000_bit_timing(uint32_t can_clock_hz, uint32_t bit_rate, regen_c2000_bit_timing_t *t)
{
    uint16_t tq;
    for (tq = 20u; tq >= 8u; tq--) {
        uint32_t per_bit = bit_rate * tq, brp;
        uint16_t tseg2, tseg1, sjw;
        if (per_bit == 0u || can_clock_hz % per_bit != 0u) {
            continue;
        }
        brp = can_clock_hz / per_bit;
        if (brp < 1u || brp > 1024u) {
            continue;
        }
        tseg2 = (uint16_t)(tq / 4u); /* sample point at (tq - tseg2) / tq >= 75 % */
        tseg1 = (uint16_t)(tq - 1u - tseg2);
        if (tseg1 > 16u || tseg2 < 1u || tseg2 > 8u) {
            continue;
        }
        sjw = tseg2 < 4u ? tseg2 : 4u;
        t->tq_per_bit = tq;
        t->brp = (uint16_t)brp;
        t->prescaler = (uint16_t)((brp - 1u) % 64u);
        t->prescaler_extension = (uint16_t)((brp - 1u) / 64u);
        t->tseg1 = (uint16_t)(tseg1 - 1u);
        t->tseg2 = (uint16_t)(tseg2 - 1u);
        t->sjw = (uint16_t)(sjw - 1u);
        t->sample_point_permille = (uint16_t)((1u + tseg1) * 1000ul / tq);
        return 1;
    }
    return 0;
}

int regen_c2000_init(regen_c2000_t *b, uint32_t base, uint32_t can_clock_hz, const regen_cal_t *cal)
{
    uint16_t i;
    b->base = base;
    b->head = b->tail = 0;
    b->bus_off = 0;
    b->rx_frames = b->rx_ring_full = b->status_irqs = b->spurious_irqs = 0;
    b->tx_frames = b->tx_replaced = b->tx_unknown_id = 0;
    regen_node_init(&b->node, cal);
    if (!regen_c2000_bit_timing(can_clock_hz, 1000000ul, &b->timing)) {
        return 0;
    }
    CAN_initModule(base);
    CAN_setBitTiming(base, b->timing.prescaler, b->timing.prescaler_extension, b->timing.tseg1, b->timing.tseg2,
                     b->timing.sjw);
    CAN_setupMessageObject(base, REGEN_C2000_OBJ_ECU_BRAKE, REGEN_ECU_BRAKE_FRAME_ID, CAN_MSG_FRAME_STD,
                           CAN_MSG_OBJ_TYPE_TX, 0, CAN_MSG_OBJ_NO_FLAGS, REGEN_ECU_BRAKE_LENGTH);
    CAN_setupMessageObject(base, REGEN_C2000_OBJ_ECU_STATUS, REGEN_ECU_STATUS_FRAME_ID, CAN_MSG_FRAME_STD,
                           CAN_MSG_OBJ_TYPE_TX, 0, CAN_MSG_OBJ_NO_FLAGS, REGEN_ECU_STATUS_LENGTH);
    CAN_setupMessageObject(base, REGEN_C2000_OBJ_ECU_FAST, REGEN_ECU_FAST_FRAME_ID, CAN_MSG_FRAME_STD,
                           CAN_MSG_OBJ_TYPE_TX, 0, CAN_MSG_OBJ_NO_FLAGS, REGEN_ECU_FAST_LENGTH);
    CAN_setupMessageObject(base, REGEN_C2000_OBJ_ECU_INFO, REGEN_ECU_INFO_FRAME_ID, CAN_MSG_FRAME_STD,
                           CAN_MSG_OBJ_TYPE_TX, 0, CAN_MSG_OBJ_NO_FLAGS, REGEN_ECU_INFO_LENGTH);
    for (i = 0; i < REGEN_C2000_RX_OBJECTS; i++) {
        CAN_setupMessageObject(base, REGEN_C2000_OBJ_FIRST_RX + i, rx_ids[i], CAN_MSG_FRAME_STD, CAN_MSG_OBJ_TYPE_RX,
                               0, CAN_MSG_OBJ_RX_INT_ENABLE, rx_lens[i]);
    }
    CAN_enableInterrupt(base, CAN_INT_IE0 | CAN_INT_ERROR | CAN_INT_STATUS);
    CAN_enableGlobalInterrupt(base, CAN_GLOBAL_INT_CANINT0);
    /* Bus-off recovery by the module itself after 10 ms (ABOTR counts module clocks). */
    CAN_setAutoBusOnTime(base, can_clock_hz / 100u);
    CAN_enableAutoBusOn(base);
    CAN_startModule(base);
    return 1;
}

/* One receive object into the ring. CAN_readMessage gives no DLC: it copies exactly DLC bytes,
 * one per 16-bit element (0..255), so elements it did not write keep a value no byte has. */
static void receive_object(regen_c2000_t *b, uint32_t obj)
{
    uint16_t buf[16];
    uint16_t i, dlc = 0;
    for (i = 0; i < 16u; i++) {
        buf[i] = 0xFFFFu;
    }
    if (!CAN_readMessage(b->base, obj, buf)) {
        return;
    }
    while (dlc < 15u && buf[dlc] != 0xFFFFu) {
        dlc++;
    }
    b->rx_frames++;
    if ((uint16_t)(b->head - b->tail) >= REGEN_C2000_RING) {
        b->rx_ring_full++;
        return;
    }
    {
        volatile regen_frame_t *f = &b->ring[b->head & (REGEN_C2000_RING - 1u)];
        f->id = rx_ids[obj - REGEN_C2000_OBJ_FIRST_RX];
        /* A DLC of 9..15 is 8 data bytes on classical CAN, and no regen.dbc length: the
         * supervisor rejects it as a wrong length. */
        f->len = (uint8_t)dlc;
        for (i = 0; i < 8u; i++) {
            f->data[i] = i < dlc ? REGEN_OCTET(buf[i]) : 0u;
        }
    }
    b->head = (uint16_t)(b->head + 1u); /* published after the frame is written */
}

void regen_c2000_isr(regen_c2000_t *b)
{
    uint16_t guard;
    /* INT0ID names the highest-priority pending source; each is cleared as it is served, so the
     * loop ends when it reads 0 (bounded, should a source refuse to clear). */
    for (guard = 0; guard <= REGEN_C2000_OBJ_FIRST_RX + REGEN_C2000_RX_OBJECTS; guard++) {
        uint32_t cause = CAN_getInterruptCause(b->base);
        if (cause == 0u) {
            break;
        }
        if (cause == CAN_INT_INT0ID_STATUS) {
            /* Reading the status register clears the status interrupt. */
            uint16_t es = CAN_getStatus(b->base);
            b->bus_off = (uint16_t)((es & CAN_STATUS_BUS_OFF) != 0u);
            b->status_irqs++;
        } else if (cause >= REGEN_C2000_OBJ_FIRST_RX && cause < REGEN_C2000_OBJ_FIRST_RX + REGEN_C2000_RX_OBJECTS) {
            receive_object(b, cause);
            CAN_clearInterruptStatus(b->base, cause);
        } else {
            b->spurious_irqs++;
            CAN_clearInterruptStatus(b->base, cause);
        }
    }
    CAN_clearGlobalInterruptStatus(b->base, CAN_GLOBAL_INT_CANINT0);
}

static uint32_t tx_object(uint16_t id)
{
    switch (id) {
    case REGEN_ECU_BRAKE_FRAME_ID: return REGEN_C2000_OBJ_ECU_BRAKE;
    case REGEN_ECU_STATUS_FRAME_ID: return REGEN_C2000_OBJ_ECU_STATUS;
    case REGEN_ECU_FAST_FRAME_ID: return REGEN_C2000_OBJ_ECU_FAST;
    case REGEN_ECU_INFO_FRAME_ID: return REGEN_C2000_OBJ_ECU_INFO;
    default: return 0u;
    }
}

static void send_all(regen_c2000_t *b, const regen_frames_t *out)
{
    uint8_t k;
    for (k = 0; k < out->count; k++) {
        const regen_frame_t *f = &out->frame[k];
        uint32_t obj = tx_object(f->id);
        uint16_t buf[8];
        uint16_t i;
        if (obj == 0u) {
            b->tx_unknown_id++;
            continue;
        }
        for (i = 0; i < 8u; i++) {
            buf[i] = i < f->len ? (uint16_t)((unsigned)f->data[i] & 0xFFu) : 0u;
        }
        if (CAN_getTxRequests(b->base) & (1ul << (obj - 1u))) {
            b->tx_replaced++; /* the last one of this message has not left yet: the newer wins */
        }
        CAN_sendMessage(b->base, obj, f->len, buf);
        b->tx_frames++;
    }
}

void regen_c2000_poll(regen_c2000_t *b, uint32_t now_us)
{
    regen_frames_t out;
    regen_bus_health_t h;
    uint32_t rec = 0, tec = 0;
    int passive = CAN_getErrorCount(b->base, &rec, &tec);
    h.tec = (uint8_t)(tec > 255u ? 255u : tec);
    h.rec = (uint8_t)(rec > 255u ? 255u : rec);
    /* REC stops at 127 on the DCAN; its RP flag says passive. */
    h.state = regen_can_state_of((unsigned)h.tec, passive ? 128u : (unsigned)h.rec, b->bus_off != 0u);
    regen_node_set_bus_health(&b->node, &h);
    while (b->tail != b->head) {
        const volatile regen_frame_t *q = &b->ring[b->tail & (REGEN_C2000_RING - 1u)];
        regen_frame_t f;
        uint16_t i;
        f.id = q->id;
        f.len = q->len;
        for (i = 0; i < 8u; i++) {
            f.data[i] = q->data[i];
        }
        b->tail = (uint16_t)(b->tail + 1u); /* the slot is free again */
        regen_node_receive(&b->node, now_us, &f, &out);
        send_all(b, &out);
    }
    regen_node_poll(&b->node, now_us, &out);
    send_all(b, &out);
}

uint32_t regen_c2000_poll_in_us(const regen_c2000_t *b, uint32_t now_us)
{
    return b->tail != b->head ? 0u : regen_node_poll_in_us(&b->node, now_us);
}
