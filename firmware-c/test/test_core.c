/*
 * Tests of the C template's core, run by `make test` on every build of it (the host, the host
 * with a 16-bit uint8_t, under sanitizers, the float path, and avr-gcc's 16-bit int / 32-bit
 * double under simavr):
 * - the CRC-8 SAE J1850 check values and the E2E protection of a known frame, with payload
 *   elements wider than an octet;
 * - the receive supervisor's Profile 1 classes, the same sequence the Rust supervisor's test uses;
 * - the rounding finding: cantools' generated encoders truncate, so encode(decode(raw)) != raw for
 *   many raw values; the template's encoder round-trips every raw value of every ECU signal;
 * - the session protocol (session.c, and the node around it): EcuInfo every 20 ms outside a
 *   session, Start / Ready / Refused, a lockstep run with its duplicate and out-of-sequence ticks,
 *   LastStep, End and Abort, the bench lost, a real-time run on its step length, run state reset
 *   on every Start (a second session gives the first one's frames byte for byte), bus health;
 * - the C2000 board layer against a recording fake of driverlib (test_c2000.c);
 * - with a bench recording (frames.log, candump -L) as argument (on the avr build, on the
 *   simulator's input): every frame of the message set in it passes the C E2E check, and every
 *   cyclic plant frame passes the C supervisor in order.
 */
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "e2e.h"
#include "frames.h"
#include "node.h"
#include "regen.h"
#include "regen_meta.h"
#include "session.h"
#include "supervisor.h"

#ifdef __AVR__
#include "avr_io.h"
#endif

int failures;
long checks;

/* One node for the tests that need one (the avr build has 8 KB of RAM). */
static regen_node_t node_a, node_b;
/* A digest of frames (FNV-1a over id, length, payload): run 1 and run 3 compared without keeping them. */
static uint32_t digest(uint32_t h, const regen_frame_t *f)
{
    uint8_t i;
    h = (h ^ f->id) * 16777619u;
    h = (h ^ f->len) * 16777619u;
    for (i = 0; i < f->len; i++) {
        h = (h ^ ((unsigned)f->data[i] & 0xFFu)) * 16777619u;
    }
    return h;
}


static void crc_vectors(void)
{
    /* Element by element, not a char string: where uint8_t is 16 bits a string literal is not
     * an array of uint8_t. */
    static const uint8_t check[9] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    const uint8_t zeros[4] = {0, 0, 0, 0};
    /* A PlantFast frame (id 0x80), counter 3, as the Rust codec protects it: the CRC covers the
     * id's two bytes and bytes 1..7, AUTOSAR E2E Profile 1 (the `autosar-e2e` package gives
     * ad 13 34 12 00 00 00 00 for it). */
    uint8_t frame[8] = {0, 0x10, 0x34, 0x12, 0, 0, 0, 0};
    uint8_t ref[10] = {0x80, 0x00};
    size_t i;
    CHECK(regen_crc8_sae_j1850(check, 9) == 0x4B);
    CHECK(regen_crc8_sae_j1850(NULL, 0) == 0x00);
    CHECK(regen_crc8_sae_j1850(zeros, 4) == 0x59);
    regen_e2e_protect(0x80, frame, 8, 3);
    CHECK(frame[1] == 0x13);
    CHECK(regen_e2e_counter(frame) == 3);
    for (i = 0; i < 7; i++) {
        ref[2 + i] = frame[1 + i];
    }
    CHECK(frame[0] == 0xAD);
    (void)ref;
    CHECK(regen_e2e_crc_ok(0x80, frame, 8));
    CHECK(regen_e2e_next_counter(14) == 0 && regen_e2e_next_counter(0) == 1);
    /* The worked example of docs/board-contract.md: EcuFast, counter 3 -> 36 23 68 10 58 02 00 07. */
    {
        uint8_t ecu_fast[8] = {0, 0x20, 0x68, 0x10, 0x58, 0x02, 0x00, 0x07};
        regen_e2e_protect(0x100, ecu_fast, 8, 3);
        CHECK(ecu_fast[0] == 0x36 && ecu_fast[1] == 0x23);
    }
#if defined(REGEN_U8X16)
    /* Elements wider than an octet (the C28x's uint8_t): the high bits of a payload element do
     * not change the CRC, and a CRC element with high bits set is never a match. */
    {
        uint8_t dirty[8];
        for (i = 0; i < 8; i++) {
            dirty[i] = frame[i];
        }
        dirty[4] = (uint8_t)(dirty[4] | 0x0100u);
        CHECK(regen_e2e_crc(0x80, dirty, 8) == frame[0]);
        CHECK(regen_e2e_crc_ok(0x80, dirty, 8));
        dirty[0] = (uint8_t)(dirty[0] | 0x0100u);
        CHECK(!regen_e2e_crc_ok(0x80, dirty, 8));
        CHECK(sizeof(uint8_t) == 2);
    }
#endif
}

static void fast(uint8_t counter, uint8_t *out)
{
    memset(out, 0, 8 * sizeof out[0]);
    out[1] = 0x10; /* HallSector 1 */
    regen_e2e_protect(REGEN_PLANT_FAST_FRAME_ID, out, 8, counter);
}

static void supervisor_classes(void)
{
    static regen_supervisor_t s;
    uint8_t f[8];
    regen_sup_init(&s);
    regen_sup_add(&s, REGEN_PLANT_FAST_FRAME_ID, 8, 1);
    fast(0, f); CHECK(regen_sup_on_frame(&s, 0, REGEN_PLANT_FAST_FRAME_ID, f, 8) == REGEN_RX_OK);
    fast(1, f); CHECK(regen_sup_on_frame(&s, 1000, REGEN_PLANT_FAST_FRAME_ID, f, 8) == REGEN_RX_OK);
    CHECK(regen_sup_on_frame(&s, 2000, REGEN_PLANT_FAST_FRAME_ID, f, 8) == REGEN_RX_REPEATED);
    fast(3, f); CHECK(regen_sup_on_frame(&s, 3000, REGEN_PLANT_FAST_FRAME_ID, f, 8) == REGEN_RX_OK_SOME_LOST);
    fast(9, f); CHECK(regen_sup_on_frame(&s, 4000, REGEN_PLANT_FAST_FRAME_ID, f, 8) == REGEN_RX_WRONG_SEQUENCE);
    fast(10, f); CHECK(regen_sup_on_frame(&s, 5000, REGEN_PLANT_FAST_FRAME_ID, f, 8) == REGEN_RX_OK);
    fast(0, f); CHECK(regen_sup_on_frame(&s, 6000, REGEN_PLANT_FAST_FRAME_ID, f, 8) == REGEN_RX_WRONG_SEQUENCE);
    fast(1, f); f[4] ^= 0x10; CHECK(regen_sup_on_frame(&s, 7000, REGEN_PLANT_FAST_FRAME_ID, f, 8) == REGEN_RX_WRONG_CRC);
    fast(1, f); CHECK(regen_sup_on_frame(&s, 8000, REGEN_PLANT_FAST_FRAME_ID, f, 7) == REGEN_RX_WRONG_LENGTH);
    CHECK(regen_sup_on_frame(&s, 9000, 0x7AB, f, 1) == REGEN_RX_UNKNOWN_ID);
    CHECK(s.counters.ok == 3 && s.counters.repeated == 1 && s.counters.ok_some_lost == 1);
    CHECK(s.counters.lost_frames == 1 && s.counters.wrong_sequence == 2 && s.counters.wrong_crc == 1);
    CHECK(s.counters.wrong_length == 1 && s.counters.unknown_id == 1);
    /* Wrong sequence, wrong CRC, wrong length: three bad frames in a row, invalid; it takes two
     * good ones to be valid again (the last good counter was 0, from the wrong-sequence frame). */
    CHECK(regen_sup_validity(&s, REGEN_PLANT_FAST_FRAME_ID) == REGEN_V_INVALID);
    fast(1, f); regen_sup_on_frame(&s, 10000, REGEN_PLANT_FAST_FRAME_ID, f, 8);
    CHECK(regen_sup_validity(&s, REGEN_PLANT_FAST_FRAME_ID) == REGEN_V_INVALID);
    fast(2, f); regen_sup_on_frame(&s, 11000, REGEN_PLANT_FAST_FRAME_ID, f, 8);
    CHECK(regen_sup_validity(&s, REGEN_PLANT_FAST_FRAME_ID) == REGEN_V_VALID);
    /* Two corrupt frames are tolerated, the third makes it invalid. */
    fast(3, f); f[2] ^= 1;
    regen_sup_on_frame(&s, 12000, REGEN_PLANT_FAST_FRAME_ID, f, 8);
    regen_sup_on_frame(&s, 13000, REGEN_PLANT_FAST_FRAME_ID, f, 8);
    CHECK(regen_sup_validity(&s, REGEN_PLANT_FAST_FRAME_ID) == REGEN_V_VALID);
    regen_sup_on_frame(&s, 14000, REGEN_PLANT_FAST_FRAME_ID, f, 8);
    CHECK(regen_sup_validity(&s, REGEN_PLANT_FAST_FRAME_ID) == REGEN_V_INVALID);
    fast(3, f); regen_sup_on_frame(&s, 15000, REGEN_PLANT_FAST_FRAME_ID, f, 8);
    fast(4, f); regen_sup_on_frame(&s, 16000, REGEN_PLANT_FAST_FRAME_ID, f, 8);
    CHECK(regen_sup_validity(&s, REGEN_PLANT_FAST_FRAME_ID) == REGEN_V_VALID);
    /* 10 cycles of 1 ms after the last usable frame: still valid; a microsecond more: timeout. */
    regen_sup_poll(&s, 26000);
    CHECK(regen_sup_validity(&s, REGEN_PLANT_FAST_FRAME_ID) == REGEN_V_VALID);
    regen_sup_poll(&s, 26001);
    CHECK(regen_sup_validity(&s, REGEN_PLANT_FAST_FRAME_ID) == REGEN_V_TIMEOUT && s.counters.timeouts == 1);
}

/* For one unsigned ECU signal: how many raw values cantools' encoder does not give back from
 * their own decoded value, and whether the template's encoder gives back every one. */
#define ROUND_TRIP(NAME, PREFIX, MACRO)                                                                        \
    do {                                                                                                       \
        long raw, truncated = 0, wrong = 0;                                                                    \
        for (raw = (long)MACRO##_RAW_MIN; raw <= (long)MACRO##_RAW_MAX; raw++) {                               \
            regen_real_t v = PREFIX##_decode((uint16_t)raw);                                                   \
            int rt_sat = 0;                                                                                    \
            truncated += (long)PREFIX##_encode(v) != raw;                                                      \
            wrong += (long)regen_encode_raw(v, REGEN_REAL(MACRO##_SCALE), REGEN_REAL(MACRO##_OFFSET),          \
                                            (regen_raw_t)MACRO##_RAW_MIN, (regen_raw_t)MACRO##_RAW_MAX, &rt_sat)\
                         != raw ||                                                                             \
                     rt_sat;                                                                                   \
        }                                                                                                      \
        TPRINTF("  %-29s cantools' encoder loses %5ld of %5ld raw values, the template's %ld\n", NAME,        \
                truncated, (long)(MACRO##_RAW_MAX - MACRO##_RAW_MIN + 1), wrong);                              \
        CHECK(wrong == 0);                                                                                     \
        all_truncated += truncated;                                                                            \
    } while (0)

static void rounding(void)
{
    long all_truncated = 0;
    int sat = 0;
    volatile regen_real_t zero = REGEN_REAL(0.0);
    TPRINTF("rounding (encode(decode(raw)) == raw?), %u-bit %s:\n", (unsigned)(sizeof(regen_real_t) * 8u),
            sizeof(regen_real_t) == sizeof(float) ? "float" : "double");
    ROUND_TRIP("EcuFast.BoostDuty", regen_ecu_fast_boost_duty, REGEN_ECU_FAST_BOOST_DUTY);
    ROUND_TRIP("EcuFast.RegenCurrentCmd", regen_ecu_fast_regen_current_cmd, REGEN_ECU_FAST_REGEN_CURRENT_CMD);
    ROUND_TRIP("EcuFast.DriveTorqueReq", regen_ecu_fast_drive_torque_req, REGEN_ECU_FAST_DRIVE_TORQUE_REQ);
    ROUND_TRIP("EcuBrake.FrictionTorqueFront", regen_ecu_brake_friction_torque_front, REGEN_ECU_BRAKE_FRICTION_TORQUE_FRONT);
    ROUND_TRIP("EcuStatus.FuzzyRatio", regen_ecu_status_fuzzy_ratio, REGEN_ECU_STATUS_FUZZY_RATIO);
    ROUND_TRIP("EcuStatus.RegenForce", regen_ecu_status_regen_force, REGEN_ECU_STATUS_REGEN_FORCE);
    /* The finding the template handles: truncation is real and common, with either width. */
    CHECK(all_truncated > 0);
    /* cantools' encoder is a truncating division: 0.3 / 0.0001 lands below 3000 in binary64. */
    {
        volatile regen_real_t v = REGEN_REAL(0.3), scale = REGEN_REAL(REGEN_ECU_FAST_BOOST_DUTY_SCALE);
        CHECK(regen_ecu_fast_boost_duty_encode(v) == (uint16_t)(long)(v / scale));
        if (sizeof(regen_real_t) == 8) {
            CHECK(regen_ecu_fast_boost_duty_encode(v) == 2999);
        }
    }
    CHECK(regen_encode_raw(REGEN_REAL(0.3), REGEN_REAL(REGEN_ECU_FAST_BOOST_DUTY_SCALE), REGEN_REAL(0.0), 0, 10000,
                           &sat) == 3000 &&
          !sat);
    /* Signed values round half away from zero, ranges saturate and say so, NaN is not a value. */
    CHECK(regen_encode_raw(REGEN_REAL(-1.26), REGEN_REAL(0.5), REGEN_REAL(0.0), -2000, 2000, &sat) == -3 && !sat);
    CHECK(regen_encode_raw(REGEN_REAL(9000.0), REGEN_REAL(0.1), REGEN_REAL(0.0), 0, 60000, &sat) == 60000 && sat);
    sat = 0;
    CHECK(regen_encode_raw(zero / zero, REGEN_REAL(0.1), REGEN_REAL(0.0), 0, 60000, &sat) == 0 && sat);
    sat = 0;
    CHECK(regen_encode_raw(REGEN_REAL(-1e30), REGEN_REAL(0.1), REGEN_REAL(0.0), 0, 60000, &sat) == 0 && sat);
}

/* cantools' pack clears its payload first, whatever was in it (u8x16_cantools.h gives that
 * memset its C28x meaning on the proxy build). */
static void pack_into_a_dirty_buffer(void)
{
    struct regen_ecu_brake_t m;
    uint8_t clean[8], dirty[8];
    size_t i;
    memset(&m, 0, sizeof m);
    m.friction_torque_front = 12345;
    m.friction_torque_rear = 321;
    m.slip_ctrl_rear = 1;
    memset(clean, 0, sizeof clean);
    for (i = 0; i < 8; i++) {
        dirty[i] = 0xFF;
    }
    CHECK(regen_ecu_brake_pack(clean, &m, REGEN_ECU_BRAKE_LENGTH) == REGEN_ECU_BRAKE_LENGTH);
    CHECK(regen_ecu_brake_pack(dirty, &m, REGEN_ECU_BRAKE_LENGTH) == REGEN_ECU_BRAKE_LENGTH);
    for (i = 0; i < REGEN_ECU_BRAKE_LENGTH; i++) {
        CHECK(dirty[i] == clean[i]);
        CHECK(((unsigned)clean[i] & ~0xFFu) == 0u);
    }
    CHECK(clean[2] == (12345 & 0xFF) && clean[3] == (12345 >> 8) && clean[1] == 0x20);
}

/* Feeds a lockstep step k: the plant's measurements (each message on its cycle, counters
 * following the plant's), then the tick; the node's answer lands in `out`. */
static void lockstep_step(regen_node_t *n, uint32_t now_us, uint32_t k, uint8_t last, regen_frames_t *out)
{
    regen_frame_t f[6], t;
    regen_frames_t none;
    int i;
    plant_frames(f, (uint8_t)(k % 15u), 1, REGEN_MSG_SET_MAJOR);
    for (i = 0; i < 6; i++) {
        int due = i == 0 || (i < 5 && k % 10u == 0) || (i == 5 && k % 100u == 0);
        if (due) {
            if (i > 0) {
                /* A 10 ms (100 ms) message's counter counts its own frames. */
                frame_of(&f[i], f[i].id, f[i].len, (uint8_t)((i < 5 ? k / 10u : k / 100u) % 15u));
            }
            regen_node_receive(n, now_us, &f[i], &none);
            CHECK(none.count == 0);
        }
    }
    step_frame(&t, k, last, (uint8_t)(k % 15u));
    regen_node_receive(n, now_us, &t, out);
}

static void idle_heartbeats(void)
{
    regen_frames_t o;
    regen_frame_t f[6];
    uint32_t t0 = 4000000000u; /* near the clock's wrap, on purpose */
    regen_node_init(&node_a, &REGEN_CAL_DEFAULT);
    CHECK(regen_node_session_state(&node_a) == REGEN_SESSION_IDLE);
    CHECK(regen_node_poll_in_us(&node_a, t0) == 0);
    regen_node_poll(&node_a, t0, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_IDLE_CHOICE, 0));
    CHECK((o.frame[0].data[1] & 0x0Fu) == 0); /* EcuInfo's counter starts at 0 */
    CHECK(regen_node_poll_in_us(&node_a, t0) == 20000u);
    regen_node_poll(&node_a, t0 + 19999u, &o);
    CHECK(o.count == 0);
    regen_node_poll(&node_a, t0 + 20000u, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_IDLE_CHOICE, 0) && (o.frame[0].data[1] & 0x0Fu) == 1);
    /* Past the wrap of the 32-bit microsecond clock, still every 20 ms. */
    regen_node_poll(&node_a, t0 + 300000000u, &o);
    CHECK(o.count == 1);
    regen_node_poll(&node_a, t0 + 300019999u, &o);
    CHECK(o.count == 0);
    regen_node_poll(&node_a, t0 + 300020000u, &o);
    CHECK(o.count == 1);
    /* Outside a session the plant's frames change nothing and are not answered. */
    plant_frames(f, 0, 1, REGEN_MSG_SET_MAJOR);
    regen_node_receive(&node_a, t0, &f[2], &o);
    CHECK(o.count == 0 && node_a.run.sup.counters.ok == 0);
}

static void lockstep_session(void)
{
    regen_frames_t o;
    regen_frame_t f;
    uint32_t now = 1000, k;
    struct regen_ecu_fast_t fm;
    regen_node_init(&node_a, &REGEN_CAL_DEFAULT);
    regen_node_poll(&node_a, now, &o); /* the power-up EcuInfo */
    start_frame(&f, 1, 1, 1000);
    regen_node_receive(&node_a, now, &f, &o);
    CHECK(regen_node_session_state(&node_a) == REGEN_SESSION_READY);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_READY_CHOICE, 1)); /* at once */
    /* The bench repeats its Start until it hears Ready: ignored, not answered again. */
    start_frame(&f, 1, 1, 1000);
    regen_node_receive(&node_a, now + 5000u, &f, &o);
    CHECK(o.count == 0);
    regen_node_poll(&node_a, now + 20000u, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_READY_CHOICE, 1));
    now += 25000u;
    /* Step 1 before step 0 is out of sequence: not run, not answered. */
    lockstep_step(&node_a, now, 1, 0, &o);
    CHECK(o.count == 0 && node_a.session.counters.out_of_sequence_steps == 1);
    CHECK(regen_node_session_state(&node_a) == REGEN_SESSION_READY);
    /* Step 0: EcuBrake, EcuStatus, EcuFast last with StepEcho 0, every counter at 0. */
    step_frame(&f, 0, 0, 7);
    regen_node_receive(&node_a, now, &f, &o);
    CHECK(regen_node_session_state(&node_a) == REGEN_SESSION_RUNNING);
    CHECK(o.count == 3);
    CHECK(o.frame[0].id == REGEN_ECU_BRAKE_FRAME_ID && o.frame[1].id == REGEN_ECU_STATUS_FRAME_ID);
    CHECK(o.frame[2].id == REGEN_ECU_FAST_FRAME_ID && o.frame[2].data[7] == 0);
    for (k = 0; k < o.count; k++) {
        CHECK(regen_e2e_crc_ok(o.frame[k].id, o.frame[k].data, o.frame[k].len));
        CHECK(regen_e2e_counter(o.frame[k].data) == 0);
    }
    CHECK((o.frame[1].data[3] & 0x07u) == REGEN_ECU_STATUS_STRATEGY_EXTERNAL_CHOICE);
    /* The same tick again (its counter repeats): a double reception, not run again. */
    regen_node_receive(&node_a, now, &f, &o);
    CHECK(o.count == 0 && node_a.session.counters.repeated_steps == 1 && node_a.run.steps == 1);
    /* Running: no EcuInfo, whatever the time. */
    regen_node_poll(&node_a, now + 100000u, &o);
    CHECK(o.count == 0);
    /* Steps 1..299 with the plant's frames: EcuFast every step echoing it, EcuBrake every 10th,
     * EcuStatus every 20th; the inputs are valid, so the law brakes (not its safe state). */
    for (k = 1; k < 300; k++) {
        lockstep_step(&node_a, now + k * 10u, k, 0, &o);
        CHECK(o.count == 1u + (k % 10u == 0) + (k % 20u == 0));
        CHECK(o.frame[o.count - 1u].id == REGEN_ECU_FAST_FRAME_ID && o.frame[o.count - 1u].data[7] == REGEN_OCTET(k));
    }
    CHECK(node_a.run.sup.counters.ok > 0 && node_a.run.sup.counters.wrong_sequence == 0 && node_a.run.sup.counters.wrong_crc == 0);
    CHECK(node_a.run.last.state != REGEN_STATE_SAFE && node_a.run.last.fault_bits == 0);
    CHECK(regen_ecu_fast_unpack(&fm, o.frame[o.count - 1u].data, REGEN_ECU_FAST_LENGTH) == 0);
    CHECK(fm.mode == REGEN_ECU_FAST_MODE_REGEN_CHOICE && fm.regen_current_cmd > 0);
    /* A tick with a bad CRC is no tick. */
    step_frame(&f, 300, 0, 0);
    f.data[2] ^= 1u;
    regen_node_receive(&node_a, now, &f, &o);
    CHECK(o.count == 0 && node_a.rejected_events == 1);
    /* The last step is answered, then the board is Idle; its first heartbeat 20 ms later. */
    lockstep_step(&node_a, now + 5000u, 300, 1, &o);
    CHECK(o.count == 3 && o.frame[2].id == REGEN_ECU_FAST_FRAME_ID);
    CHECK(regen_node_session_state(&node_a) == REGEN_SESSION_IDLE);
    regen_node_poll(&node_a, now + 5000u + 19999u, &o);
    CHECK(o.count == 0);
    regen_node_poll(&node_a, now + 25000u, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_IDLE_CHOICE, 1));
    /* A tick now, outside a session, is not run. */
    lockstep_step(&node_a, now + 26000u, 301, 0, &o);
    CHECK(o.count == 0 && node_a.session.counters.steps_outside_session == 1);
}

/* Runs session `id` of `steps` lockstep steps on n (the last with LastStep if `last`); returns
 * the digest of every answer (the frames.log of the run) and their number in *frames. */
static uint32_t run_session(regen_node_t *n, uint8_t id, uint32_t steps, int last, uint32_t *frames)
{
    regen_frames_t o;
    regen_frame_t f;
    uint32_t k, i, h = 2166136261u;
    *frames = 0;
    start_frame(&f, id, 1, 1000);
    regen_node_receive(n, 0, &f, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_READY_CHOICE, id));
    for (k = 0; k < steps; k++) {
        lockstep_step(n, k, k, (uint8_t)(last && k + 1u == steps), &o);
        for (i = 0; i < o.count; i++) {
            h = digest(h, &o.frame[i]);
            ++*frames;
        }
    }
    return h;
}

static void sessions_reset_run_state(void)
{
    regen_node_t *used = &node_a, *fresh = &node_b;
    regen_frames_t o;
    regen_frame_t f;
    uint32_t a, b, c, na, nb, nc;
    regen_node_init(used, &REGEN_CAL_DEFAULT);
    regen_node_init(fresh, &REGEN_CAL_DEFAULT);
    /* Session 1 on a fresh board; then on the same board a session that ends in the middle
     * (Abort), then session 3 like the first: run 3 gives run 1's frames byte for byte. */
    a = run_session(used, 1, 150, 1, &na);
    b = run_session(used, 2, 77, 0, &nb);
    CHECK(regen_node_session_state(used) == REGEN_SESSION_RUNNING);
    session_frame(&f, REGEN_PLANT_SESSION_COMMAND_ABORT_CHOICE, 1, 2, 1000, REGEN_PROTOCOL_MAJOR, REGEN_MSG_SET_MAJOR, 0);
    regen_node_receive(used, 0, &f, &o);
    CHECK(nb > 0 && b != a && regen_node_session_state(used) == REGEN_SESSION_IDLE);
    c = run_session(used, 3, 150, 1, &nc);
    CHECK(na == nc && na > 150u && a == c);
    /* And the run state right after a Start is the power-up one, field for field. */
    start_frame(&f, 4, 1, 1000);
    regen_node_receive(used, 0, &f, &o);
    start_frame(&f, 4, 1, 1000);
    regen_node_receive(fresh, 0, &f, &o);
    CHECK(memcmp(&used->run, &fresh->run, sizeof used->run) == 0);
    /* ... and as the parts' own initialisers make them, not only as the node's reset does. */
    {
        regen_law_t law;
        uint8_t i;
        memset(&law, 0, sizeof law);
        regen_law_init(&law);
        CHECK(memcmp(&used->run.law, &law, sizeof law) == 0);
        CHECK(used->run.steps == 0 && used->run.step_us == 1000u && used->run.sup.len == 6u);
        CHECK(used->run.counter_fast == 0 && used->run.counter_brake == 0 && used->run.counter_status == 0);
        CHECK(used->run.sup.counters.ok == 0 && used->run.sup.counters.timeouts == 0);
        for (i = 0; i < used->run.sup.len; i++) {
            CHECK(used->run.sup.slots[i].validity == REGEN_V_NEVER_RECEIVED && used->run.sup.slots[i].last_counter == -1);
        }
    }
    /* The totals keep what the runs' own counters no longer hold. */
    CHECK(regen_node_rx_totals(used).ok > used->run.sup.counters.ok && used->steps_total == 150u + 77u + 150u);
}

static void refusals(void)
{
    regen_frames_t o;
    regen_frame_t f;
    regen_node_init(&node_a, &REGEN_CAL_DEFAULT);
    session_frame(&f, REGEN_PLANT_SESSION_COMMAND_START_CHOICE, 1, 3, 1000, 1, REGEN_MSG_SET_MAJOR, 0);
    regen_node_receive(&node_a, 0, &f, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_REFUSED_CHOICE, 3));
    CHECK(node_a.session.last_refusal == REGEN_REFUSAL_PROTOCOL);
    regen_node_poll(&node_a, 20000, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_REFUSED_CHOICE, 3)); /* and every 20 ms */
    session_frame(&f, REGEN_PLANT_SESSION_COMMAND_START_CHOICE, 1, 4, 1000, REGEN_PROTOCOL_MAJOR, 1, 1);
    regen_node_receive(&node_a, 30000, &f, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_REFUSED_CHOICE, 4) && node_a.session.last_refusal == REGEN_REFUSAL_MESSAGE_SET);
    session_frame(&f, REGEN_PLANT_SESSION_COMMAND_START_CHOICE, 1, 5, 3000, REGEN_PROTOCOL_MAJOR, REGEN_MSG_SET_MAJOR, 2);
    regen_node_receive(&node_a, 40000, &f, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_REFUSED_CHOICE, 5) && node_a.session.last_refusal == REGEN_REFUSAL_STEP_LENGTH);
    /* A minor version of either is no reason to refuse; the next Start is tried again. */
    session_frame(&f, REGEN_PLANT_SESSION_COMMAND_START_CHOICE, 1, 6, 2000, REGEN_PROTOCOL_MAJOR, REGEN_MSG_SET_MAJOR, 3);
    f.data[5] = (uint8_t)(f.data[5] | 0x70u); /* ProtocolMinor 7 */
    regen_e2e_protect(f.id, f.data, f.len, 3);
    regen_node_receive(&node_a, 50000, &f, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_READY_CHOICE, 6) && node_a.run.step_us == 2000u);
    CHECK(node_a.session.counters.refused == 3 && node_a.session.counters.sessions == 1);
    /* End and Abort of another session are ignored; a Start with a new id replaces the session
     * (the bench restarted); End of the current one is Idle at once. */
    session_frame(&f, REGEN_PLANT_SESSION_COMMAND_END_CHOICE, 1, 9, 1000, REGEN_PROTOCOL_MAJOR, REGEN_MSG_SET_MAJOR, 4);
    regen_node_receive(&node_a, 60000, &f, &o);
    CHECK(o.count == 0 && regen_node_session_state(&node_a) == REGEN_SESSION_READY);
    start_frame(&f, 7, 1, 1000);
    regen_node_receive(&node_a, 61000, &f, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_READY_CHOICE, 7) && node_a.run.step_us == 1000u);
    session_frame(&f, REGEN_PLANT_SESSION_COMMAND_END_CHOICE, 1, 7, 1000, REGEN_PROTOCOL_MAJOR, REGEN_MSG_SET_MAJOR, 5);
    regen_node_receive(&node_a, 62000, &f, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_IDLE_CHOICE, 7));
    /* A PlantSession with a bad CRC, or a Command outside the value table, does nothing. */
    start_frame(&f, 8, 1, 1000);
    f.data[0] ^= 0x01u;
    regen_node_receive(&node_a, 63000, &f, &o);
    CHECK(o.count == 0 && regen_node_session_state(&node_a) == REGEN_SESSION_IDLE);
    session_frame(&f, 3, 1, 8, 1000, REGEN_PROTOCOL_MAJOR, REGEN_MSG_SET_MAJOR, 6);
    regen_node_receive(&node_a, 64000, &f, &o);
    CHECK(o.count == 0 && node_a.rejected_events == 2);
}

static void bench_lost(void)
{
    regen_frames_t o;
    regen_frame_t f;
    regen_node_init(&node_a, &REGEN_CAL_DEFAULT);
    start_frame(&f, 1, 1, 1000);
    regen_node_receive(&node_a, 100, &f, &o);
    lockstep_step(&node_a, 200, 0, 0, &o);
    CHECK(o.count == 3);
    /* Lockstep waits 5 s for the bench: exactly 5 s of silence is not yet lost. */
    CHECK(regen_node_poll_in_us(&node_a, 200) == REGEN_BENCH_LOST_LOCKSTEP_US + 1u);
    regen_node_poll(&node_a, 200 + REGEN_BENCH_LOST_LOCKSTEP_US, &o);
    CHECK(o.count == 0 && regen_node_session_state(&node_a) == REGEN_SESSION_RUNNING);
    regen_node_poll(&node_a, 201 + REGEN_BENCH_LOST_LOCKSTEP_US, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_IDLE_CHOICE, 1) && node_a.session.counters.bench_lost == 1);
    /* Real time waits 1 s; the bench repeating its Start is the bench being there. */
    start_frame(&f, 2, 0, 1000);
    regen_node_receive(&node_a, 9000000, &f, &o);
    regen_node_receive(&node_a, 10000000, &f, &o);
    CHECK(o.count == 0);
    regen_node_poll(&node_a, 10000000 + REGEN_BENCH_LOST_REALTIME_US, &o);
    CHECK(regen_node_session_state(&node_a) == REGEN_SESSION_READY);
    regen_node_poll(&node_a, 10000001 + REGEN_BENCH_LOST_REALTIME_US, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_IDLE_CHOICE, 2) && node_a.session.counters.bench_lost == 2);
}

static void realtime_session(void)
{
    regen_frames_t o;
    regen_frame_t f[6], s;
    uint32_t t0 = 50000, k, fast_frames = 0, brakes = 0, statuses = 0;
    struct regen_ecu_fast_t fm;
    int i;
    regen_node_init(&node_a, &REGEN_CAL_DEFAULT);
    start_frame(&s, 1, 0, 4000);
    regen_node_receive(&node_a, 1000, &s, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_READY_CHOICE, 1) && node_a.run.step_us == 4000u);
    regen_node_poll(&node_a, 21000, &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_READY_CHOICE, 1));
    /* The first measurement starts the run on the board's clock. */
    plant_frames(f, 0, 1, REGEN_MSG_SET_MAJOR);
    for (i = 0; i < 6; i++) {
        regen_node_receive(&node_a, t0, &f[i], &o);
        CHECK(o.count == 0);
    }
    CHECK(regen_node_session_state(&node_a) == REGEN_SESSION_RUNNING && regen_node_poll_in_us(&node_a, t0) == 0);
    regen_node_poll(&node_a, t0, &o);
    CHECK(o.count == 3 && o.frame[2].id == REGEN_ECU_FAST_FRAME_ID && o.frame[2].data[7] == 0);
    /* StepLength is the control period: the current command rises by slew x 4 ms in one step. */
    CHECK(regen_ecu_fast_unpack(&fm, o.frame[2].data, REGEN_ECU_FAST_LENGTH) == 0);
    CHECK(fm.regen_current_cmd == (uint16_t)(REGEN_CAL_DEFAULT.current_slew_a_per_s * 0.004f / 0.2f + 0.5f));
    CHECK(regen_node_poll_in_us(&node_a, t0 + 1000u) == 3000u);
    regen_node_poll(&node_a, t0 + 3999u, &o);
    CHECK(o.count == 0);
    /* 1 s of steps: every 4 ms, EcuBrake every 2nd (10 ms / 4 ms), EcuStatus every 5th. */
    for (k = 1; k < 250; k++) {
        uint32_t now = t0 + k * 4000u;
        if (k % 3u == 0) {
            plant_frames(f, (uint8_t)(k % 15u), 1, REGEN_MSG_SET_MAJOR);
            regen_node_receive(&node_a, now - 10u, &f[0], &o);
        }
        regen_node_poll(&node_a, now, &o);
        CHECK(o.count >= 1 && o.frame[o.count - 1u].id == REGEN_ECU_FAST_FRAME_ID);
        for (i = 0; i < o.count; i++) {
            fast_frames += o.frame[i].id == REGEN_ECU_FAST_FRAME_ID;
            brakes += o.frame[i].id == REGEN_ECU_BRAKE_FRAME_ID;
            statuses += o.frame[i].id == REGEN_ECU_STATUS_FRAME_ID;
        }
    }
    CHECK(fast_frames == 249 && brakes == 124 && statuses == 49 && node_a.run.steps == 250);
    /* A late poll runs one step and skips the missed periods (no burst). */
    regen_node_poll(&node_a, t0 + (uint32_t)250u * 4000u + 9000u, &o);
    CHECK(node_a.run.steps == 251 && regen_node_poll_in_us(&node_a, t0 + (uint32_t)250u * 4000u + 9000u) == 3000u);
    /* PlantStatus Finished ends a real-time run (Idle at once). */
    plant_frames(f, 1, REGEN_PLANT_STATUS_RUN_STATE_FINISHED_CHOICE, REGEN_MSG_SET_MAJOR);
    regen_node_receive(&node_a, t0 + 1100000u, &f[5], &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_IDLE_CHOICE, 1));
    /* In lockstep Finished is not the end (LastStep is), Aborted is. */
    start_frame(&s, 2, 1, 1000);
    regen_node_receive(&node_a, t0 + 1200000u, &s, &o);
    lockstep_step(&node_a, t0 + 1200001u, 0, 0, &o);
    plant_frames(f, 1, REGEN_PLANT_STATUS_RUN_STATE_FINISHED_CHOICE, REGEN_MSG_SET_MAJOR);
    regen_node_receive(&node_a, t0 + 1200002u, &f[5], &o);
    CHECK(o.count == 0 && regen_node_session_state(&node_a) == REGEN_SESSION_RUNNING);
    plant_frames(f, 2, REGEN_PLANT_STATUS_RUN_STATE_ABORTED_CHOICE, REGEN_MSG_SET_MAJOR);
    regen_node_receive(&node_a, t0 + 1200003u, &f[5], &o);
    CHECK(is_info(&o, REGEN_ECU_INFO_SESSION_STATE_IDLE_CHOICE, 2));
}

static void bus_health_and_versions(void)
{
    regen_frames_t o;
    regen_frame_t f[6], s;
    regen_bus_health_t h;
    struct regen_ecu_status_t st;
    struct regen_ecu_info_t info;
    CHECK(regen_can_state_of(0, 0, 0) == REGEN_CAN_ERROR_ACTIVE);
    CHECK(regen_can_state_of(95, 0, 0) == REGEN_CAN_ERROR_ACTIVE && regen_can_state_of(0, 96, 0) == REGEN_CAN_ERROR_WARNING);
    CHECK(regen_can_state_of(128, 0, 0) == REGEN_CAN_ERROR_PASSIVE && regen_can_state_of(0, 0, 1) == REGEN_CAN_BUS_OFF);
    regen_node_init(&node_a, &REGEN_CAL_DEFAULT);
    h.state = REGEN_CAN_ERROR_WARNING;
    h.tec = 100;
    h.rec = 7;
    regen_node_set_bus_health(&node_a, &h);
    regen_node_poll(&node_a, 0, &o);
    info = info_of(&o.frame[0]);
    CHECK(info.can_bus_state == REGEN_ECU_INFO_CAN_BUS_STATE_ERROR_WARNING_CHOICE && info.tx_error_count == 100 &&
          info.rx_error_count == 7);
    start_frame(&s, 1, 1, 1000);
    regen_node_receive(&node_a, 0, &s, &o);
    /* A plant of another message-set major: FaultBits bit 6 in the run's EcuStatus. (Step 0's
     * own PlantStatus below repeats this one's counter, so it is not used and the bit stays.) */
    plant_frames(f, 0, 1, (uint8_t)(REGEN_MSG_SET_MAJOR + 1u));
    regen_node_receive(&node_a, 0, &f[5], &o);
    h.state = REGEN_CAN_ERROR_PASSIVE;
    regen_node_set_bus_health(&node_a, &h);
    lockstep_step(&node_a, 1, 0, 0, &o);
    CHECK(o.count == 3 && regen_ecu_status_unpack(&st, o.frame[1].data, REGEN_ECU_STATUS_LENGTH) == 0);
    CHECK(st.can_bus_state == REGEN_ECU_STATUS_CAN_BUS_STATE_ERROR_PASSIVE_CHOICE);
    CHECK((st.fault_bits & REGEN_FAULT_VERSION) != 0 && st.msg_set_major == REGEN_MSG_SET_MAJOR);
    CHECK(st.strategy == REGEN_ECU_STATUS_STRATEGY_EXTERNAL_CHOICE);
}

/* Parses "(SECONDS.MICROS)" exactly, in integers: a 32-bit double (avr) has 24 bits of
 * mantissa, and 1.77e9 s in it is 128 s coarse. Returns 0 when the line has no timestamp. */
static int parse_stamp(const char *line, unsigned long *sec, unsigned long *us)
{
    char *end;
    int digits = 0;
    if (line[0] != '(') {
        return 0;
    }
    *sec = strtoul(line + 1, &end, 10);
    *us = 0;
    if (*end == '.') {
        end++;
        while (*end >= '0' && *end <= '9' && digits < 6) {
            *us = *us * 10ul + (unsigned long)(*end - '0');
            end++;
            digits++;
        }
        while (digits++ < 6) {
            *us *= 10ul;
        }
    }
    return 1;
}

/* Every regen.dbc frame of a candump -L log passes the C E2E check; cyclic plant frames pass the
 * C supervisor in their order. Returns the number of frames checked. */
static long recording(FILE *fp, const char *name)
{
    static regen_supervisor_t sup;
    static char line[160];
    long checked = 0, supervised = 0;
    unsigned long sec0 = 0, us0 = 0;
    int first = 1;
    regen_sup_init(&sup);
    regen_sup_add(&sup, REGEN_PLANT_FAST_FRAME_ID, REGEN_PLANT_FAST_LENGTH, REGEN_PLANT_FAST_CYCLE_MS);
    regen_sup_add(&sup, REGEN_PLANT_CHASSIS_FRAME_ID, REGEN_PLANT_CHASSIS_LENGTH, REGEN_PLANT_CHASSIS_CYCLE_MS);
    regen_sup_add(&sup, REGEN_PLANT_DRIVER_FRAME_ID, REGEN_PLANT_DRIVER_LENGTH, REGEN_PLANT_DRIVER_CYCLE_MS);
    regen_sup_add(&sup, REGEN_PLANT_BATTERY_FRAME_ID, REGEN_PLANT_BATTERY_LENGTH, REGEN_PLANT_BATTERY_CYCLE_MS);
    regen_sup_add(&sup, REGEN_PLANT_BMS_FRAME_ID, REGEN_PLANT_BMS_LENGTH, REGEN_PLANT_BMS_CYCLE_MS);
    regen_sup_add(&sup, REGEN_PLANT_STATUS_FRAME_ID, REGEN_PLANT_STATUS_LENGTH, REGEN_PLANT_STATUS_CYCLE_MS);
    while (fgets(line, sizeof line, fp)) {
        unsigned long sec = 0, us = 0, id;
        char *p, *hash;
        regen_frame_t f;
        size_t i, hex;
        uint32_t t_us;
        if (!parse_stamp(line, &sec, &us) || (p = strchr(line, ')')) == NULL || (p = strchr(p + 2, ' ')) == NULL ||
            (hash = strchr(p, '#')) == NULL) {
            continue;
        }
        id = strtoul(p + 1, NULL, 16);
        hex = strcspn(hash + 1, " \r\n");
        if (id > 0x7FFul || hex % 2u || hex > 16u) {
            continue;
        }
        f.id = (uint16_t)id;
        f.len = (uint8_t)(hex / 2u);
        for (i = 0; i < f.len; i++) {
            char b[3];
            b[0] = hash[1 + 2 * i];
            b[1] = hash[2 + 2 * i];
            b[2] = 0;
            f.data[i] = (uint8_t)strtoul(b, NULL, 16);
        }
        if (!(id >= 0x80ul && id <= 0x82ul) && !(id >= 0x90ul && id <= 0x93ul) && id != 0xA0ul && id != 0x100ul &&
            id != 0x110ul && id != 0x120ul && id != 0x121ul) {
            continue;
        }
        CHECK(regen_e2e_crc_ok(f.id, f.data, f.len));
        checked++;
        if (first) {
            sec0 = sec;
            us0 = us;
            first = 0;
        }
        /* Microseconds since the first frame, in unsigned arithmetic that wraps like a board's
         * clock (the old (uint32_t)(t * 1e6) of a 1.77e9 s stamp was undefined behaviour). */
        t_us = (uint32_t)((sec - sec0) * 1000000ul + us - us0);
        if (id < 0x100ul && id != 0x81ul && id != 0x82ul) {
            regen_rx_verdict_t v = regen_sup_on_frame(&sup, t_us, f.id, f.data, f.len);
            CHECK(v == REGEN_RX_OK);
            supervised++;
        }
    }
    TPRINTF("recording %s: %ld frames pass the C E2E check, %ld plant frames the C supervisor\n", name, checked,
            supervised);
    CHECK(checked > 0 && supervised > 0);
    return checked;
}

int main(int argc, char **argv)
{
    int i;
#ifdef __AVR__
    regen_avr_io_init();
#endif
    crc_vectors();
    supervisor_classes();
    rounding();
    pack_into_a_dirty_buffer();
    idle_heartbeats();
    lockstep_session();
    sessions_reset_run_state();
    refusals();
    bench_lost();
    realtime_session();
    bus_health_and_versions();
    test_c2000();
#ifdef __AVR__
    (void)argc;
    (void)argv;
    (void)i;
    if (regen_avr_has_input()) {
        recording(stdin, "(simulator input)");
    }
#else
    for (i = 1; i < argc; i++) {
        FILE *fp = fopen(argv[i], "r");
        if (fp == NULL) {
            perror(argv[i]);
            failures++;
            continue;
        }
        recording(fp, argv[i]);
        fclose(fp);
    }
#endif
    if (failures) {
        TPRINTF("test_core: %d of %ld checks failed\n", failures, checks);
    } else {
        TPRINTF("test_core: all %ld checks passed (uint8_t %u bits, int %u bits, regen_real_t %u bits)\n", checks,
                (unsigned)(sizeof(uint8_t) * 8u), (unsigned)(sizeof(int) * 8u), (unsigned)(sizeof(regen_real_t) * 8u));
    }
#ifdef __AVR__
    regen_avr_exit(failures ? 1 : 0);
#endif
    return failures ? 1 : 0;
}
