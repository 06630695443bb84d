/* Frames a bench would send, packed with cantools' code and protected like the bench's. */
#include "frames.h"

#include <string.h>

#include "check.h"
#include "e2e.h"
#include "regen_meta.h"
#include "session.h"


void frame_of(regen_frame_t *f, uint16_t id, uint8_t len, uint8_t counter)
{
    f->id = id;
    f->len = len;
    regen_e2e_protect(id, f->data, len, counter);
}

void session_frame(regen_frame_t *f, uint8_t command, uint8_t lockstep, uint8_t id, uint16_t step_us,
                          uint8_t protocol_major, uint8_t msg_set_major, uint8_t counter)
{
    struct regen_plant_session_t m;
    memset(&m, 0, sizeof m);
    m.command = command;
    m.session_mode = lockstep;
    m.session_id = id;
    m.step_length = step_us;
    m.protocol_major = protocol_major;
    m.protocol_minor = 0;
    m.msg_set_major = msg_set_major;
    m.msg_set_minor = REGEN_MSG_SET_MINOR;
    memset(f->data, 0, sizeof f->data);
    (void)regen_plant_session_pack(f->data, &m, REGEN_PLANT_SESSION_LENGTH);
    frame_of(f, REGEN_PLANT_SESSION_FRAME_ID, REGEN_PLANT_SESSION_LENGTH, counter);
}

void start_frame(regen_frame_t *f, uint8_t id, uint8_t lockstep, uint16_t step_us)
{
    session_frame(f, REGEN_PLANT_SESSION_COMMAND_START_CHOICE, lockstep, id, step_us, REGEN_PROTOCOL_MAJOR,
                  REGEN_MSG_SET_MAJOR, 0);
}

void step_frame(regen_frame_t *f, uint32_t k, uint8_t last, uint8_t counter)
{
    struct regen_plant_step_t m;
    memset(&m, 0, sizeof m);
    m.step = k;
    m.last_step = last;
    memset(f->data, 0, sizeof f->data);
    (void)regen_plant_step_pack(f->data, &m, REGEN_PLANT_STEP_LENGTH);
    frame_of(f, REGEN_PLANT_STEP_FRAME_ID, REGEN_PLANT_STEP_LENGTH, counter);
}

/* A braking vehicle at 20 m/s, pedal 30 %: every plant measurement, with counter `c`. */
void plant_frames(regen_frame_t f[6], uint8_t c, uint8_t run_state, uint8_t major)
{
    struct regen_plant_fast_t fa;
    struct regen_plant_chassis_t ch;
    struct regen_plant_driver_t dr;
    struct regen_plant_battery_t ba;
    struct regen_plant_bms_t bm;
    struct regen_plant_status_t st;
    int i;
    memset(&fa, 0, sizeof fa);
    memset(&ch, 0, sizeof ch);
    memset(&dr, 0, sizeof dr);
    memset(&ba, 0, sizeof ba);
    memset(&bm, 0, sizeof bm);
    memset(&st, 0, sizeof st);
    for (i = 0; i < 6; i++) {
        memset(f[i].data, 0, sizeof f[i].data);
    }
    fa.hall_sector = 1;
    fa.motor_speed = 637;  /* rpm: 20 m/s on a 0.3 m wheel */
    fa.armature_current = 0;
    fa.dc_link_voltage = 720; /* 72 V */
    fa.back_emf = 579;
    (void)regen_plant_fast_pack(f[0].data, &fa, REGEN_PLANT_FAST_LENGTH);
    frame_of(&f[0], REGEN_PLANT_FAST_FRAME_ID, REGEN_PLANT_FAST_LENGTH, c);
    ch.wheel_speed_front = 6667; /* 66.67 rad/s */
    ch.wheel_speed_rear = 6667;
    ch.long_accel = -2000;
    (void)regen_plant_chassis_pack(f[1].data, &ch, REGEN_PLANT_CHASSIS_LENGTH);
    frame_of(&f[1], REGEN_PLANT_CHASSIS_FRAME_ID, REGEN_PLANT_CHASSIS_LENGTH, c);
    dr.brake_pedal = 300; /* 30 % */
    (void)regen_plant_driver_pack(f[2].data, &dr, REGEN_PLANT_DRIVER_LENGTH);
    frame_of(&f[2], REGEN_PLANT_DRIVER_FRAME_ID, REGEN_PLANT_DRIVER_LENGTH, c);
    ba.soc = 6000;
    ba.pack_voltage = 7200;
    (void)regen_plant_battery_pack(f[3].data, &ba, REGEN_PLANT_BATTERY_LENGTH);
    frame_of(&f[3], REGEN_PLANT_BATTERY_FRAME_ID, REGEN_PLANT_BATTERY_LENGTH, c);
    bm.max_charge_current = 5000; /* 500 A */
    bm.max_discharge_current = 5000;
    bm.pack_temperature = 650;
    (void)regen_plant_bms_pack(f[4].data, &bm, REGEN_PLANT_BMS_LENGTH);
    frame_of(&f[4], REGEN_PLANT_BMS_FRAME_ID, REGEN_PLANT_BMS_LENGTH, c);
    st.plant_mode = 1;
    st.run_state = run_state;
    st.msg_set_major = major;
    st.msg_set_minor = REGEN_MSG_SET_MINOR;
    (void)regen_plant_status_pack(f[5].data, &st, REGEN_PLANT_STATUS_LENGTH);
    frame_of(&f[5], REGEN_PLANT_STATUS_FRAME_ID, REGEN_PLANT_STATUS_LENGTH, c);
}

struct regen_ecu_info_t info_of(const regen_frame_t *f)
{
    struct regen_ecu_info_t m;
    memset(&m, 0, sizeof m);
    CHECK(f->id == REGEN_ECU_INFO_FRAME_ID && f->len == REGEN_ECU_INFO_LENGTH);
    CHECK(regen_e2e_crc_ok(f->id, f->data, f->len));
    CHECK(regen_ecu_info_unpack(&m, f->data, f->len) == 0);
    return m;
}

int is_info(const regen_frames_t *o, uint8_t state, uint8_t echo)
{
    struct regen_ecu_info_t m;
    if (o->count != 1 || o->frame[0].id != REGEN_ECU_INFO_FRAME_ID) {
        return 0;
    }
    m = info_of(&o->frame[0]);
    return m.session_state == state && m.session_echo == echo && m.protocol_major == REGEN_PROTOCOL_MAJOR &&
           m.protocol_minor == REGEN_PROTOCOL_MINOR && m.msg_set_major == REGEN_MSG_SET_MAJOR &&
           m.msg_set_minor == REGEN_MSG_SET_MINOR;
}

