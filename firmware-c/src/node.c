#include "node.h"

#include <string.h>

#include "e2e.h"
#include "regen.h"
#include "regen_meta.h"

#define INFO_PERIOD_US ((uint32_t)REGEN_ECU_INFO_CYCLE_MS * 1000u)

regen_raw_t regen_encode_raw(regen_real_t value, regen_real_t scale, regen_real_t offset, regen_raw_t raw_min,
                             regen_raw_t raw_max, int *saturated)
{
    regen_real_t x = (value - offset) / scale;
    if (!(x == x)) {
        x = (REGEN_REAL(0.0) - offset) / scale;
        *saturated = 1;
    }
    if (x <= (regen_real_t)raw_min) {
        *saturated |= x < (regen_real_t)raw_min - REGEN_REAL(0.5);
        return raw_min;
    }
    if (x >= (regen_real_t)raw_max) {
        *saturated |= x > (regen_real_t)raw_max + REGEN_REAL(0.5);
        return raw_max;
    }
    /* Half away from zero, as the DBC codec does; no libm needed. x is inside the raw range
     * here, so the conversion cannot overflow. */
    return x >= REGEN_REAL(0.0) ? (regen_raw_t)(x + REGEN_REAL(0.5)) : -(regen_raw_t)(-x + REGEN_REAL(0.5));
}

/* One signal through regen_encode_raw with its DBC scale, offset and range; *sat set on clamping. */
#define ENCODE(sat, value, MSG_SIG)                                                                              \
    regen_encode_raw(REGEN_REAL(value), REGEN_REAL(MSG_SIG##_SCALE), REGEN_REAL(MSG_SIG##_OFFSET),               \
                     (regen_raw_t)MSG_SIG##_RAW_MIN, (regen_raw_t)MSG_SIG##_RAW_MAX, (sat))

/* Whether board time `now` has reached `t` (both wrap; they are within 2^31 us of each other). */
static int reached(uint32_t now, uint32_t t)
{
    return (uint32_t)(now - t) < 0x80000000u;
}

static uint32_t until(uint32_t now, uint32_t t)
{
    return reached(now, t) ? 0u : t - now;
}

static void add_counters(regen_rx_counters_t *to, const regen_rx_counters_t *c)
{
    to->ok += c->ok;
    to->ok_some_lost += c->ok_some_lost;
    to->lost_frames += c->lost_frames;
    to->repeated += c->repeated;
    to->wrong_sequence += c->wrong_sequence;
    to->wrong_crc += c->wrong_crc;
    to->invalid_counter += c->invalid_counter;
    to->wrong_length += c->wrong_length;
    to->unknown_id += c->unknown_id;
    to->timeouts += c->timeouts;
}

/* Every piece of run state as at power-up, with control period step_us. */
static void reset_run(regen_node_t *n, uint32_t step_us)
{
    regen_run_t *r = &n->run;
    add_counters(&n->rx_total, &r->sup.counters);
    n->steps_total += r->steps;
    n->encode_saturated_total += r->encode_saturated;
    memset(r, 0, sizeof *r);
    r->step_us = step_us;
    regen_law_init(&r->law);
    regen_sup_init(&r->sup);
    regen_sup_add(&r->sup, REGEN_PLANT_FAST_FRAME_ID, REGEN_PLANT_FAST_LENGTH, REGEN_PLANT_FAST_CYCLE_MS);
    regen_sup_add(&r->sup, REGEN_PLANT_CHASSIS_FRAME_ID, REGEN_PLANT_CHASSIS_LENGTH, REGEN_PLANT_CHASSIS_CYCLE_MS);
    regen_sup_add(&r->sup, REGEN_PLANT_DRIVER_FRAME_ID, REGEN_PLANT_DRIVER_LENGTH, REGEN_PLANT_DRIVER_CYCLE_MS);
    regen_sup_add(&r->sup, REGEN_PLANT_BATTERY_FRAME_ID, REGEN_PLANT_BATTERY_LENGTH, REGEN_PLANT_BATTERY_CYCLE_MS);
    regen_sup_add(&r->sup, REGEN_PLANT_BMS_FRAME_ID, REGEN_PLANT_BMS_LENGTH, REGEN_PLANT_BMS_CYCLE_MS);
    regen_sup_add(&r->sup, REGEN_PLANT_STATUS_FRAME_ID, REGEN_PLANT_STATUS_LENGTH, REGEN_PLANT_STATUS_CYCLE_MS);
}

void regen_node_init(regen_node_t *n, const regen_cal_t *cal)
{
    memset(n, 0, sizeof *n);
    n->cal = *cal;
    regen_session_init(&n->session);
    reset_run(n, (uint32_t)REGEN_ECU_FAST_CYCLE_MS * 1000u);
    n->info_due = 1;
}

regen_can_state_t regen_can_state_of(unsigned tec, unsigned rec, int bus_off)
{
    unsigned worst = tec > rec ? tec : rec;
    if (bus_off) {
        return REGEN_CAN_BUS_OFF;
    }
    return worst >= 128u ? REGEN_CAN_ERROR_PASSIVE : (worst >= 96u ? REGEN_CAN_ERROR_WARNING : REGEN_CAN_ERROR_ACTIVE);
}

/* At most 255: where uint8_t is 16 bits a driver could hand over more. */
static uint8_t saturated_octet(unsigned v)
{
    return (uint8_t)(v > 255u ? 255u : v);
}

void regen_node_set_bus_health(regen_node_t *n, const regen_bus_health_t *h)
{
    n->bus.state = h->state;
    n->bus.tec = saturated_octet(h->tec);
    n->bus.rec = saturated_octet(h->rec);
}

regen_session_state_t regen_node_session_state(const regen_node_t *n)
{
    return n->session.state;
}

regen_rx_counters_t regen_node_rx_totals(const regen_node_t *n)
{
    regen_rx_counters_t t = n->rx_total;
    add_counters(&t, &n->run.sup.counters);
    return t;
}

/* The next slot of `out`, or NULL (counted) when full. */
static regen_frame_t *slot(regen_node_t *n, regen_frames_t *out)
{
    if (out->count >= REGEN_FRAMES_MAX) {
        n->dropped_frames++;
        return NULL;
    }
    return &out->frame[out->count++];
}

static void finish(regen_frame_t *f, uint16_t id, uint8_t len, uint8_t *counter)
{
    f->id = id;
    f->len = len;
    regen_e2e_protect(id, f->data, len, *counter);
    *counter = regen_e2e_next_counter(*counter);
}

static void fast_frame(regen_node_t *n, uint8_t echo, regen_frames_t *out)
{
    const regen_outputs_t *o = &n->run.last;
    regen_frame_t *f = slot(n, out);
    struct regen_ecu_fast_t m;
    int s = 0;
    if (f == NULL) {
        return;
    }
    memset(&m, 0, sizeof m);
    m.mode = (uint8_t)o->mode;
    m.boost_duty = (uint16_t)ENCODE(&s, o->boost_duty, REGEN_ECU_FAST_BOOST_DUTY);
    m.regen_current_cmd = (uint16_t)ENCODE(&s, o->regen_current_cmd_a, REGEN_ECU_FAST_REGEN_CURRENT_CMD);
    m.drive_torque_req = (uint16_t)ENCODE(&s, o->drive_torque_nm, REGEN_ECU_FAST_DRIVE_TORQUE_REQ);
    m.step_echo = echo;
    memset(f->data, 0, sizeof f->data);
    (void)regen_ecu_fast_pack(f->data, &m, REGEN_ECU_FAST_LENGTH);
    finish(f, REGEN_ECU_FAST_FRAME_ID, REGEN_ECU_FAST_LENGTH, &n->run.counter_fast);
    n->run.encode_saturated += (uint32_t)s;
}

static void brake_frame(regen_node_t *n, regen_frames_t *out)
{
    const regen_outputs_t *o = &n->run.last;
    regen_frame_t *f = slot(n, out);
    struct regen_ecu_brake_t m;
    int s = 0;
    if (f == NULL) {
        return;
    }
    memset(&m, 0, sizeof m);
    m.slip_ctrl_front = o->slip_front;
    m.slip_ctrl_rear = o->slip_rear;
    m.friction_torque_front =
        (uint16_t)ENCODE(&s, o->friction_torque_front_nm, REGEN_ECU_BRAKE_FRICTION_TORQUE_FRONT);
    m.friction_torque_rear = (uint16_t)ENCODE(&s, o->friction_torque_rear_nm, REGEN_ECU_BRAKE_FRICTION_TORQUE_REAR);
    memset(f->data, 0, sizeof f->data);
    (void)regen_ecu_brake_pack(f->data, &m, REGEN_ECU_BRAKE_LENGTH);
    finish(f, REGEN_ECU_BRAKE_FRAME_ID, REGEN_ECU_BRAKE_LENGTH, &n->run.counter_brake);
    n->run.encode_saturated += (uint32_t)s;
}

static void status_frame(regen_node_t *n, regen_frames_t *out)
{
    const regen_outputs_t *o = &n->run.last;
    regen_frame_t *f = slot(n, out);
    struct regen_ecu_status_t m;
    int s = 0;
    if (f == NULL) {
        return;
    }
    memset(&m, 0, sizeof m);
    m.controller_state = (uint8_t)o->state;
    m.fault_bits = o->fault_bits;
    m.strategy = REGEN_ECU_STATUS_STRATEGY_EXTERNAL_CHOICE;
    m.can_bus_state = (uint8_t)n->bus.state;
    m.fuzzy_ratio = (uint16_t)ENCODE(&s, o->regen_share, REGEN_ECU_STATUS_FUZZY_RATIO);
    m.regen_force = (uint16_t)ENCODE(&s, o->regen_force_n, REGEN_ECU_STATUS_REGEN_FORCE);
    m.msg_set_major = REGEN_MSG_SET_MAJOR;
    memset(f->data, 0, sizeof f->data);
    (void)regen_ecu_status_pack(f->data, &m, REGEN_ECU_STATUS_LENGTH);
    finish(f, REGEN_ECU_STATUS_FRAME_ID, REGEN_ECU_STATUS_LENGTH, &n->run.counter_status);
    n->run.encode_saturated += (uint32_t)s;
}

static void info_frame(regen_node_t *n, regen_frames_t *out)
{
    regen_frame_t *f = slot(n, out);
    struct regen_ecu_info_t m;
    if (f == NULL) {
        return;
    }
    memset(&m, 0, sizeof m);
    m.session_state = (uint8_t)n->session.state;
    m.can_bus_state = (uint8_t)n->bus.state;
    m.session_echo = n->session.echo;
    m.protocol_major = REGEN_PROTOCOL_MAJOR;
    m.protocol_minor = REGEN_PROTOCOL_MINOR;
    m.msg_set_major = REGEN_MSG_SET_MAJOR;
    m.msg_set_minor = REGEN_MSG_SET_MINOR;
    m.tx_error_count = n->bus.tec;
    m.rx_error_count = n->bus.rec;
    memset(f->data, 0, sizeof f->data);
    (void)regen_ecu_info_pack(f->data, &m, REGEN_ECU_INFO_LENGTH);
    finish(f, REGEN_ECU_INFO_FRAME_ID, REGEN_ECU_INFO_LENGTH, &n->counter_info);
}

/* Carries out what the session machine decided; each announces itself with an EcuInfo now. */
static void act(regen_node_t *n, uint32_t now_us, regen_action_t a, regen_frames_t *out)
{
    if (a == REGEN_ACTION_NONE) {
        return;
    }
    if (a == REGEN_ACTION_JOIN) {
        reset_run(n, n->session.current.step_us);
    }
    info_frame(n, out);
    n->info_due = 0;
    n->next_info_us = now_us + INFO_PERIOD_US;
}

static regen_health_t health(regen_validity_t v)
{
    return v == REGEN_V_VALID ? REGEN_IN_OK : (v == REGEN_V_INVALID ? REGEN_IN_INVALID : REGEN_IN_STALE);
}

/* One control step at run time t_us (simulated in lockstep, since the run's start in real time). */
static void control(regen_node_t *n, uint32_t t_us)
{
    regen_run_t *r = &n->run;
    regen_sup_poll(&r->sup, t_us);
    r->in.motor = health(regen_sup_validity(&r->sup, REGEN_PLANT_FAST_FRAME_ID));
    r->in.chassis = health(regen_sup_validity(&r->sup, REGEN_PLANT_CHASSIS_FRAME_ID));
    r->in.driver = health(regen_sup_validity(&r->sup, REGEN_PLANT_DRIVER_FRAME_ID));
    r->in.battery = health(regen_sup_validity(&r->sup, REGEN_PLANT_BATTERY_FRAME_ID));
    r->in.bms = health(regen_sup_validity(&r->sup, REGEN_PLANT_BMS_FRAME_ID));
    regen_law_step(&r->law, &n->cal, &r->in, (float)r->step_us * 1e-6f, &r->last);
    if (r->version_mismatch) {
        r->last.fault_bits = (uint8_t)(r->last.fault_bits | REGEN_FAULT_VERSION);
    }
    r->steps++;
}

/* A step's frames: EcuBrake every floor(10 ms / step) steps, EcuStatus every floor(20 ms / step)
 * (at least every step), EcuFast always and last. */
static void emit(regen_node_t *n, uint32_t step, uint8_t echo, regen_frames_t *out)
{
    uint32_t brake_every = (uint32_t)REGEN_ECU_BRAKE_CYCLE_MS * 1000u / n->run.step_us;
    uint32_t status_every = (uint32_t)REGEN_ECU_STATUS_CYCLE_MS * 1000u / n->run.step_us;
    if (step % (brake_every ? brake_every : 1u) == 0) {
        brake_frame(n, out);
    }
    if (step % (status_every ? status_every : 1u) == 0) {
        status_frame(n, out);
    }
    fast_frame(n, echo, out);
}

static int is_plant_message(uint16_t id)
{
    return id == REGEN_PLANT_FAST_FRAME_ID || id == REGEN_PLANT_CHASSIS_FRAME_ID || id == REGEN_PLANT_DRIVER_FRAME_ID ||
           id == REGEN_PLANT_BATTERY_FRAME_ID || id == REGEN_PLANT_BMS_FRAME_ID || id == REGEN_PLANT_STATUS_FRAME_ID;
}

/* An event frame (PlantStep, PlantSession): right length, right CRC, a counter that is not 15. */
static int event_ok(const regen_frame_t *f, uint8_t len)
{
    return f->len == len && regen_e2e_crc_ok(f->id, f->data, f->len) &&
           regen_e2e_counter(f->data) <= REGEN_E2E_COUNTER_MAX;
}

static void on_session_frame(regen_node_t *n, uint32_t now_us, const regen_frame_t *f, regen_frames_t *out)
{
    struct regen_plant_session_t m;
    if (!event_ok(f, REGEN_PLANT_SESSION_LENGTH) || regen_plant_session_unpack(&m, f->data, f->len) != 0 ||
        m.session_mode > 1u) {
        n->rejected_events++;
        return;
    }
    if (m.command == REGEN_PLANT_SESSION_COMMAND_START_CHOICE) {
        regen_session_start_t s;
        s.id = m.session_id;
        s.lockstep = (uint8_t)(m.session_mode == REGEN_PLANT_SESSION_SESSION_MODE_LOCKSTEP_CHOICE);
        s.step_us = m.step_length;
        s.protocol_major = m.protocol_major;
        s.protocol_minor = m.protocol_minor;
        s.msg_set_major = m.msg_set_major;
        s.msg_set_minor = m.msg_set_minor;
        regen_action_t a = regen_session_on_start(&n->session, now_us, &s);
        if (a == REGEN_ACTION_NONE) {
            regen_session_keep_alive(&n->session, now_us); /* a repeat: the bench is there */
        }
        act(n, now_us, a, out);
    } else if (m.command == REGEN_PLANT_SESSION_COMMAND_END_CHOICE ||
               m.command == REGEN_PLANT_SESSION_COMMAND_ABORT_CHOICE) {
        act(n, now_us, regen_session_on_end(&n->session, m.session_id), out);
    } else {
        n->rejected_events++; /* outside the value table */
    }
}

/* Lockstep: the control step k (simulated time k x step), answered with EcuFast last. */
static void lockstep_step(regen_node_t *n, uint32_t k, regen_frames_t *out)
{
    n->run.next_step_us = (k + 1u) * n->run.step_us;
    control(n, k * n->run.step_us);
    emit(n, k, REGEN_OCTET(k), out);
}

static void on_step_frame(regen_node_t *n, uint32_t now_us, const regen_frame_t *f, regen_frames_t *out)
{
    struct regen_plant_step_t m;
    if (!event_ok(f, REGEN_PLANT_STEP_LENGTH) || regen_plant_step_unpack(&m, f->data, f->len) != 0) {
        n->rejected_events++;
        return;
    }
    (void)regen_session_on_plant_frame(&n->session, now_us);
    if (regen_session_on_tick(&n->session, m.step, regen_e2e_counter(f->data))) {
        lockstep_step(n, m.step, out);
        if (m.last_step && regen_session_on_run_over(&n->session) == REGEN_ACTION_END) {
            /* The answer is out; the Idle heartbeat follows one period later. */
            n->info_due = 0;
            n->next_info_us = now_us + INFO_PERIOD_US;
        }
    }
}

static void decode(regen_node_t *n, uint32_t now_us, const regen_frame_t *f, regen_frames_t *out)
{
    regen_inputs_t *i = &n->run.in;
    switch (f->id) {
    case REGEN_PLANT_FAST_FRAME_ID: {
        struct regen_plant_fast_t m;
        if (regen_plant_fast_unpack(&m, f->data, f->len) == 0) {
            i->motor_speed_rpm = (float)regen_plant_fast_motor_speed_decode(m.motor_speed);
            i->armature_current_a = (float)regen_plant_fast_armature_current_decode(m.armature_current);
            i->dc_link_voltage_v = (float)regen_plant_fast_dc_link_voltage_decode(m.dc_link_voltage);
            i->back_emf_v = (float)regen_plant_fast_back_emf_decode(m.back_emf);
        }
        break;
    }
    case REGEN_PLANT_CHASSIS_FRAME_ID: {
        struct regen_plant_chassis_t m;
        if (regen_plant_chassis_unpack(&m, f->data, f->len) == 0) {
            i->wheel_speed_front_radps = (float)regen_plant_chassis_wheel_speed_front_decode(m.wheel_speed_front);
            i->wheel_speed_rear_radps = (float)regen_plant_chassis_wheel_speed_rear_decode(m.wheel_speed_rear);
            i->long_accel_mps2 = (float)regen_plant_chassis_long_accel_decode(m.long_accel);
        }
        break;
    }
    case REGEN_PLANT_DRIVER_FRAME_ID: {
        struct regen_plant_driver_t m;
        if (regen_plant_driver_unpack(&m, f->data, f->len) == 0) {
            i->brake_pedal_pct = (float)regen_plant_driver_brake_pedal_decode(m.brake_pedal);
            i->accel_pedal_pct = (float)regen_plant_driver_accel_pedal_decode(m.accel_pedal);
        }
        break;
    }
    case REGEN_PLANT_BATTERY_FRAME_ID: {
        struct regen_plant_battery_t m;
        if (regen_plant_battery_unpack(&m, f->data, f->len) == 0) {
            i->soc = (float)regen_plant_battery_soc_decode(m.soc);
            i->pack_voltage_v = (float)regen_plant_battery_pack_voltage_decode(m.pack_voltage);
            i->pack_current_a = (float)regen_plant_battery_pack_current_decode(m.pack_current);
        }
        break;
    }
    case REGEN_PLANT_BMS_FRAME_ID: {
        struct regen_plant_bms_t m;
        if (regen_plant_bms_unpack(&m, f->data, f->len) == 0) {
            i->max_charge_current_a = (float)regen_plant_bms_max_charge_current_decode(m.max_charge_current);
            i->max_discharge_current_a = (float)regen_plant_bms_max_discharge_current_decode(m.max_discharge_current);
            i->pack_temperature_degc = (float)regen_plant_bms_pack_temperature_decode(m.pack_temperature);
        }
        break;
    }
    case REGEN_PLANT_STATUS_FRAME_ID: {
        struct regen_plant_status_t m;
        if (regen_plant_status_unpack(&m, f->data, f->len) == 0) {
            int over;
            /* A minor version only adds signals older readers ignore: the major must match. */
            n->run.version_mismatch = (uint8_t)(m.msg_set_major != REGEN_MSG_SET_MAJOR);
            n->run.plant_safe_state = m.plant_safe_state;
            /* Lockstep: the tick carrying LastStep ends the run (its answer is still due); real
             * time: the plant's Finished does. Aborted ends either. */
            over = m.run_state == REGEN_PLANT_STATUS_RUN_STATE_ABORTED_CHOICE ||
                   (m.run_state == REGEN_PLANT_STATUS_RUN_STATE_FINISHED_CHOICE && !n->session.current.lockstep);
            if (over) {
                act(n, now_us, regen_session_on_run_over(&n->session), out);
            }
        }
        break;
    }
    default:
        break;
    }
}

void regen_node_receive(regen_node_t *n, uint32_t now_us, const regen_frame_t *f, regen_frames_t *out)
{
    regen_run_t *r = &n->run;
    uint32_t stamp;
    out->count = 0;
    if (f->id == REGEN_PLANT_SESSION_FRAME_ID) {
        on_session_frame(n, now_us, f, out);
        return;
    }
    if (f->id == REGEN_PLANT_STEP_FRAME_ID) {
        on_step_frame(n, now_us, f, out);
        return;
    }
    if (!n->session.in_session) {
        return; /* outside a session the plant's frames change nothing */
    }
    if (is_plant_message(f->id) && regen_session_on_plant_frame(&n->session, now_us)) {
        /* A real-time run starts with the first measurement: its clock counts from here. */
        r->t0_us = now_us;
        r->next_step_us = now_us;
    }
    stamp = n->session.current.lockstep ? r->next_step_us : now_us - r->t0_us;
    if (regen_rx_usable(regen_sup_on_frame(&r->sup, stamp, f->id, f->data, f->len))) {
        decode(n, now_us, f, out);
    }
}

void regen_node_poll(regen_node_t *n, uint32_t now_us, regen_frames_t *out)
{
    regen_run_t *r = &n->run;
    regen_session_t *s = &n->session;
    out->count = 0;
    act(n, now_us, regen_session_poll(s, now_us), out);
    if (s->state == REGEN_SESSION_RUNNING) {
        if (!s->current.lockstep && reached(now_us, r->next_step_us)) {
            uint32_t step = r->steps, next = r->next_step_us + r->step_us;
            control(n, now_us - r->t0_us);
            emit(n, step, 0, out);
            /* One step per period on the run's grid; missed periods are skipped, not caught up. */
            if (reached(now_us, next)) {
                next += (now_us - next) / r->step_us * r->step_us + r->step_us;
            }
            r->next_step_us = next;
        }
        return;
    }
    if ((n->info_due || reached(now_us, n->next_info_us)) && out->count == 0) {
        uint32_t next = n->next_info_us + INFO_PERIOD_US;
        info_frame(n, out);
        if (n->info_due || reached(now_us, next)) {
            next = now_us + INFO_PERIOD_US;
        }
        n->info_due = 0;
        n->next_info_us = next;
    }
}

uint32_t regen_node_poll_in_us(const regen_node_t *n, uint32_t now_us)
{
    const regen_session_t *s = &n->session;
    uint32_t lost = s->in_session ? regen_session_lost_in_us(s, now_us) : 0xFFFFFFFFu;
    uint32_t info = n->info_due ? 0u : until(now_us, n->next_info_us);
    if (s->state == REGEN_SESSION_RUNNING) {
        uint32_t step = s->current.lockstep ? 0xFFFFFFFFu : until(now_us, n->run.next_step_us);
        return step < lost ? step : lost;
    }
    return info < lost ? info : lost;
}
