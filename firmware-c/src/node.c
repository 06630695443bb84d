#include "node.h"

#include <string.h>

#include "e2e.h"
#include "regen.h"
#include "regen_meta.h"

int64_t regen_encode_raw(double value, double scale, double offset, int64_t raw_min, int64_t raw_max, int *saturated)
{
    double x = (value - offset) / scale;
    int64_t raw;
    if (!(x == x)) {
        x = (0.0 - offset) / scale;
        *saturated = 1;
    }
    if (x <= (double)raw_min) {
        *saturated |= x < (double)raw_min - 0.5;
        return raw_min;
    }
    if (x >= (double)raw_max) {
        *saturated |= x > (double)raw_max + 0.5;
        return raw_max;
    }
    /* Half away from zero, as the DBC codec does; no libm needed. */
    raw = x >= 0.0 ? (int64_t)(x + 0.5) : -(int64_t)(-x + 0.5);
    return raw;
}

/* One signal through regen_encode_raw with its DBC scale, offset and range; *sat set on clamping. */
#define ENCODE(sat, value, MSG_SIG) \
    regen_encode_raw((double)(value), MSG_SIG##_SCALE, MSG_SIG##_OFFSET, MSG_SIG##_RAW_MIN, MSG_SIG##_RAW_MAX, (sat))

void regen_node_init(regen_node_t *n, const regen_cal_t *cal, uint32_t step_us)
{
    memset(n, 0, sizeof *n);
    n->cal = *cal;
    n->step_us = step_us ? step_us : 1000u;
    regen_law_init(&n->law);
    regen_sup_init(&n->sup);
    regen_sup_add(&n->sup, REGEN_PLANT_FAST_FRAME_ID, REGEN_PLANT_FAST_LENGTH, REGEN_PLANT_FAST_CYCLE_MS);
    regen_sup_add(&n->sup, REGEN_PLANT_CHASSIS_FRAME_ID, REGEN_PLANT_CHASSIS_LENGTH, REGEN_PLANT_CHASSIS_CYCLE_MS);
    regen_sup_add(&n->sup, REGEN_PLANT_DRIVER_FRAME_ID, REGEN_PLANT_DRIVER_LENGTH, REGEN_PLANT_DRIVER_CYCLE_MS);
    regen_sup_add(&n->sup, REGEN_PLANT_BATTERY_FRAME_ID, REGEN_PLANT_BATTERY_LENGTH, REGEN_PLANT_BATTERY_CYCLE_MS);
    regen_sup_add(&n->sup, REGEN_PLANT_BMS_FRAME_ID, REGEN_PLANT_BMS_LENGTH, REGEN_PLANT_BMS_CYCLE_MS);
    regen_sup_add(&n->sup, REGEN_PLANT_STATUS_FRAME_ID, REGEN_PLANT_STATUS_LENGTH, REGEN_PLANT_STATUS_CYCLE_MS);
}

static int plant_step_ok(const regen_frame_t *f, uint32_t *step)
{
    struct regen_plant_step_t m;
    if (f->len != REGEN_PLANT_STEP_LENGTH || f->data[0] != regen_e2e_crc(f->id, f->data, f->len) ||
        regen_e2e_counter(f->data) > REGEN_E2E_COUNTER_MAX ||
        regen_plant_step_unpack(&m, f->data, f->len) != 0) {
        return 0;
    }
    *step = m.step;
    return 1;
}

int regen_node_on_frame(regen_node_t *n, uint32_t now_us, const regen_frame_t *f, uint32_t *step)
{
    regen_inputs_t *i = &n->in;
    if (f->id == REGEN_PLANT_STEP_FRAME_ID) {
        return plant_step_ok(f, step);
    }
    if (!regen_rx_usable(regen_sup_on_frame(&n->sup, now_us, f->id, f->data, f->len))) {
        return 0;
    }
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
            /* A minor version only adds signals older readers ignore: the major must match. */
            n->version_mismatch = m.msg_set_major != REGEN_MSG_SET_MAJOR;
            n->plant_safe_state = m.plant_safe_state;
        }
        break;
    }
    default:
        break;
    }
    return 0;
}

static regen_health_t health(regen_validity_t v)
{
    return v == REGEN_V_VALID ? REGEN_IN_OK : (v == REGEN_V_INVALID ? REGEN_IN_INVALID : REGEN_IN_STALE);
}

static void run(regen_node_t *n, uint32_t now_us)
{
    regen_sup_poll(&n->sup, now_us);
    n->in.motor = health(regen_sup_validity(&n->sup, REGEN_PLANT_FAST_FRAME_ID));
    n->in.chassis = health(regen_sup_validity(&n->sup, REGEN_PLANT_CHASSIS_FRAME_ID));
    n->in.driver = health(regen_sup_validity(&n->sup, REGEN_PLANT_DRIVER_FRAME_ID));
    n->in.battery = health(regen_sup_validity(&n->sup, REGEN_PLANT_BATTERY_FRAME_ID));
    n->in.bms = health(regen_sup_validity(&n->sup, REGEN_PLANT_BMS_FRAME_ID));
    regen_law_step(&n->law, &n->cal, &n->in, (float)n->step_us * 1e-6f, &n->last);
    if (n->version_mismatch) {
        n->last.fault_bits |= REGEN_FAULT_VERSION;
    }
    n->steps++;
}

static void finish(regen_frame_t *f, uint16_t id, uint8_t len, uint8_t *counter)
{
    f->id = id;
    f->len = len;
    regen_e2e_protect(id, f->data, len, *counter);
    *counter = regen_e2e_next_counter(*counter);
}

static void fast_frame(regen_node_t *n, const regen_outputs_t *o, uint8_t echo, regen_frame_t *f)
{
    struct regen_ecu_fast_t m;
    int s = 0;
    memset(&m, 0, sizeof m);
    m.mode = (uint8_t)o->mode;
    m.boost_duty = (uint16_t)ENCODE(&s, o->boost_duty, REGEN_ECU_FAST_BOOST_DUTY);
    m.regen_current_cmd = (uint16_t)ENCODE(&s, o->regen_current_cmd_a, REGEN_ECU_FAST_REGEN_CURRENT_CMD);
    m.drive_torque_req = (int16_t)ENCODE(&s, o->drive_torque_nm, REGEN_ECU_FAST_DRIVE_TORQUE_REQ);
    m.step_echo = echo;
    memset(f->data, 0, sizeof f->data);
    (void)regen_ecu_fast_pack(f->data, &m, REGEN_ECU_FAST_LENGTH);
    finish(f, REGEN_ECU_FAST_FRAME_ID, REGEN_ECU_FAST_LENGTH, &n->counter_fast);
    n->encode_saturated += (uint32_t)s;
}

static void brake_frame(regen_node_t *n, const regen_outputs_t *o, regen_frame_t *f)
{
    struct regen_ecu_brake_t m;
    int s = 0;
    memset(&m, 0, sizeof m);
    m.slip_ctrl_front = o->slip_front;
    m.slip_ctrl_rear = o->slip_rear;
    m.friction_torque_front =
        (uint16_t)ENCODE(&s, o->friction_torque_front_nm, REGEN_ECU_BRAKE_FRICTION_TORQUE_FRONT);
    m.friction_torque_rear = (uint16_t)ENCODE(&s, o->friction_torque_rear_nm, REGEN_ECU_BRAKE_FRICTION_TORQUE_REAR);
    memset(f->data, 0, sizeof f->data);
    (void)regen_ecu_brake_pack(f->data, &m, REGEN_ECU_BRAKE_LENGTH);
    finish(f, REGEN_ECU_BRAKE_FRAME_ID, REGEN_ECU_BRAKE_LENGTH, &n->counter_brake);
    n->encode_saturated += (uint32_t)s;
}

static void status_frame(regen_node_t *n, const regen_outputs_t *o, regen_frame_t *f)
{
    struct regen_ecu_status_t m;
    int s = 0;
    memset(&m, 0, sizeof m);
    m.controller_state = (uint8_t)o->state;
    m.fault_bits = o->fault_bits;
    m.strategy = REGEN_ECU_STATUS_STRATEGY_EXTERNAL_CHOICE;
    m.fuzzy_ratio = (uint16_t)ENCODE(&s, o->regen_share, REGEN_ECU_STATUS_FUZZY_RATIO);
    m.regen_force = (uint16_t)ENCODE(&s, o->regen_force_n, REGEN_ECU_STATUS_REGEN_FORCE);
    m.msg_set_major = REGEN_MSG_SET_MAJOR;
    memset(f->data, 0, sizeof f->data);
    (void)regen_ecu_status_pack(f->data, &m, REGEN_ECU_STATUS_LENGTH);
    finish(f, REGEN_ECU_STATUS_FRAME_ID, REGEN_ECU_STATUS_LENGTH, &n->counter_status);
    n->encode_saturated += (uint32_t)s;
}

static void emit(regen_node_t *n, uint32_t step, uint8_t echo, regen_frames_t *out)
{
    uint32_t brake_every = REGEN_ECU_BRAKE_CYCLE_MS * 1000u / n->step_us;
    uint32_t status_every = REGEN_ECU_STATUS_CYCLE_MS * 1000u / n->step_us;
    out->count = 0;
    if (step % (brake_every ? brake_every : 1u) == 0) {
        brake_frame(n, &n->last, &out->frame[out->count++]);
    }
    if (step % (status_every ? status_every : 1u) == 0) {
        status_frame(n, &n->last, &out->frame[out->count++]);
    }
    fast_frame(n, &n->last, echo, &out->frame[out->count++]);
}

uint32_t regen_node_lockstep_clock_us(const regen_node_t *n)
{
    return n->next_step_us;
}

void regen_node_lockstep_step(regen_node_t *n, uint32_t k, regen_frames_t *out)
{
    n->next_step_us = (k + 1u) * n->step_us;
    run(n, k * n->step_us);
    emit(n, k, (uint8_t)(k & 0xFFu), out);
}

void regen_node_tick(regen_node_t *n, uint32_t now_us, regen_frames_t *out)
{
    uint32_t step = n->steps;
    run(n, now_us);
    emit(n, step, 0, out);
}

void regen_node_heartbeat(regen_node_t *n, regen_frame_t *out)
{
    regen_outputs_t o;
    memset(&o, 0, sizeof o);
    o.state = REGEN_STATE_INIT;
    status_frame(n, &o, out);
}
