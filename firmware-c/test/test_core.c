/*
 * Tests of the C template's core, run on the host by `make test`:
 * - the CRC-8 SAE J1850 check values and the E2E protection of a known frame;
 * - the receive supervisor's Profile 1 classes, the same sequence the Rust supervisor's test uses;
 * - the rounding finding: cantools' generated encoders truncate, so encode(decode(raw)) != raw for
 *   many raw values; the template's encoder round-trips every raw value of every ECU signal;
 * - the node's lockstep step: EcuBrake, EcuStatus, then EcuFast echoing the step, all protected;
 * - with a bench recording (frames.log, candump -L) as argument: every frame of the message set
 *   in it passes the C E2E check, and every plant frame passes the C supervisor in order.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "e2e.h"
#include "node.h"
#include "regen.h"
#include "regen_meta.h"
#include "supervisor.h"

static int failures;

#define CHECK(cond)                                                              \
    do {                                                                         \
        if (!(cond)) {                                                           \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
            failures++;                                                          \
        }                                                                        \
    } while (0)

static void crc_vectors(void)
{
    const uint8_t zeros[4] = {0, 0, 0, 0};
    /* A PlantFast frame (id 0x80), counter 3, as the Rust codec protects it: the CRC covers the
     * id's two bytes and bytes 1..7. */
    uint8_t frame[8] = {0, 0x10, 0x34, 0x12, 0, 0, 0, 0};
    CHECK(regen_crc8_sae_j1850((const uint8_t *)"123456789", 9) == 0x4B);
    CHECK(regen_crc8_sae_j1850(NULL, 0) == 0x00);
    CHECK(regen_crc8_sae_j1850(zeros, 4) == 0x59);
    regen_e2e_protect(0x80, frame, 8, 3);
    CHECK(frame[1] == 0x13);
    CHECK(regen_e2e_counter(frame) == 3);
    {
        uint8_t ref[10] = {0x80, 0x00};
        memcpy(ref + 2, frame + 1, 7);
        CHECK(frame[0] == regen_crc8_sae_j1850(ref, 9));
    }
    CHECK(regen_e2e_next_counter(14) == 0 && regen_e2e_next_counter(0) == 1);
}

static void fast(uint8_t counter, uint8_t *out)
{
    memset(out, 0, 8);
    out[1] = 0x10; /* HallSector 1 */
    regen_e2e_protect(REGEN_PLANT_FAST_FRAME_ID, out, 8, counter);
}

static void supervisor_classes(void)
{
    regen_supervisor_t s;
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
        for (raw = MACRO##_RAW_MIN; raw <= MACRO##_RAW_MAX; raw++) {                                           \
            double v = PREFIX##_decode((uint16_t)raw);                                                         \
            int sat = 0;                                                                                       \
            truncated += (long)PREFIX##_encode(v) != raw;                                                      \
            wrong += regen_encode_raw(v, MACRO##_SCALE, MACRO##_OFFSET, MACRO##_RAW_MIN, MACRO##_RAW_MAX, &sat) \
                     != raw || sat;                                                                            \
        }                                                                                                      \
        printf("  %-22s cantools' encoder loses %5ld of %5ld raw values, the template's %ld\n", NAME,          \
               truncated, (long)(MACRO##_RAW_MAX - MACRO##_RAW_MIN + 1), wrong);                               \
        CHECK(wrong == 0);                                                                                     \
        all_truncated += truncated;                                                                            \
    } while (0)

static void rounding(void)
{
    long all_truncated = 0;
    int sat = 0;
    printf("rounding (encode(decode(raw)) == raw?):\n");
    ROUND_TRIP("EcuFast.BoostDuty", regen_ecu_fast_boost_duty, REGEN_ECU_FAST_BOOST_DUTY);
    ROUND_TRIP("EcuFast.RegenCurrentCmd", regen_ecu_fast_regen_current_cmd, REGEN_ECU_FAST_REGEN_CURRENT_CMD);
    ROUND_TRIP("EcuBrake.FrictionTorqueFront", regen_ecu_brake_friction_torque_front, REGEN_ECU_BRAKE_FRICTION_TORQUE_FRONT);
    ROUND_TRIP("EcuStatus.FuzzyRatio", regen_ecu_status_fuzzy_ratio, REGEN_ECU_STATUS_FUZZY_RATIO);
    /* The finding the template handles: truncation is real and common. */
    CHECK(all_truncated > 0);
    CHECK(regen_ecu_fast_boost_duty_encode(0.3) == 2999);
    CHECK(regen_encode_raw(0.3, REGEN_ECU_FAST_BOOST_DUTY_SCALE, 0.0, 0, 10000, &sat) == 3000 && !sat);
    /* Signed values round half away from zero, ranges saturate and say so, NaN is not a value. */
    CHECK(regen_encode_raw(-1.26, 0.5, 0.0, -2000, 2000, &sat) == -3 && !sat);
    CHECK(regen_encode_raw(9000.0, 0.1, 0.0, 0, 60000, &sat) == 60000 && sat);
    sat = 0;
    CHECK(regen_encode_raw(0.0 / 0.0, 0.1, 0.0, 0, 60000, &sat) == 0 && sat);
}

static void plant_frame(uint16_t id, uint8_t len, uint8_t counter, regen_frame_t *f)
{
    memset(f, 0, sizeof *f);
    f->id = id;
    f->len = len;
    if (id == REGEN_PLANT_FAST_FRAME_ID) {
        f->data[1] = 0x10;
    }
    if (id == REGEN_PLANT_STATUS_FRAME_ID) {
        f->data[2] = REGEN_MSG_SET_MAJOR;
        f->data[3] = REGEN_MSG_SET_MINOR;
    }
    regen_e2e_protect(id, f->data, len, counter);
}

static void node_lockstep(void)
{
    static const struct { uint16_t id; uint8_t len; } plant[] = {
        {REGEN_PLANT_FAST_FRAME_ID, REGEN_PLANT_FAST_LENGTH},       {REGEN_PLANT_CHASSIS_FRAME_ID, REGEN_PLANT_CHASSIS_LENGTH},
        {REGEN_PLANT_DRIVER_FRAME_ID, REGEN_PLANT_DRIVER_LENGTH},   {REGEN_PLANT_BATTERY_FRAME_ID, REGEN_PLANT_BATTERY_LENGTH},
        {REGEN_PLANT_BMS_FRAME_ID, REGEN_PLANT_BMS_LENGTH},         {REGEN_PLANT_STATUS_FRAME_ID, REGEN_PLANT_STATUS_LENGTH},
    };
    regen_node_t n;
    regen_frames_t out;
    regen_frame_t f, hb;
    uint32_t k = 99;
    size_t i;
    regen_node_init(&n, &REGEN_CAL_DEFAULT, 1000);
    regen_node_heartbeat(&n, &hb);
    CHECK(hb.id == REGEN_ECU_STATUS_FRAME_ID && hb.data[0] == regen_e2e_crc(hb.id, hb.data, hb.len));
    CHECK((hb.data[1] >> 4) == REGEN_STATE_INIT && hb.data[7] == REGEN_MSG_SET_MAJOR);
    for (i = 0; i < sizeof plant / sizeof plant[0]; i++) {
        plant_frame(plant[i].id, plant[i].len, 0, &f);
        CHECK(regen_node_on_frame(&n, 300000, &f, &k) == 0);
    }
    memset(&f, 0, sizeof f);
    f.id = REGEN_PLANT_STEP_FRAME_ID;
    f.len = REGEN_PLANT_STEP_LENGTH;
    f.data[2] = 0x2C; /* step 300 */
    f.data[3] = 0x01;
    regen_e2e_protect(f.id, f.data, f.len, 0);
    CHECK(regen_node_on_frame(&n, 300000, &f, &k) == 1 && k == 300);
    regen_node_lockstep_step(&n, k, &out);
    CHECK(out.count == 3);
    CHECK(out.frame[0].id == REGEN_ECU_BRAKE_FRAME_ID && out.frame[1].id == REGEN_ECU_STATUS_FRAME_ID);
    CHECK(out.frame[2].id == REGEN_ECU_FAST_FRAME_ID && out.frame[2].data[7] == (300 & 0xFF));
    for (i = 0; i < out.count; i++) {
        const regen_frame_t *o = &out.frame[i];
        CHECK(o->data[0] == regen_e2e_crc(o->id, o->data, o->len));
    }
    CHECK((out.frame[1].data[3] & 0x07) == REGEN_ECU_STATUS_STRATEGY_EXTERNAL_CHOICE);
    CHECK(n.last.state == REGEN_STATE_STANDBY && n.last.fault_bits == 0);
    CHECK(regen_node_lockstep_clock_us(&n) == 301000u);
    /* A corrupted tick is not a step. */
    f.data[2] ^= 1;
    CHECK(regen_node_on_frame(&n, 0, &f, &k) == 0);
}

/* Every regen.dbc frame of a candump -L log passes the C E2E check; plant frames pass the C
 * supervisor in their order. Returns the number of frames checked. */
static long recording(const char *path)
{
    regen_node_t n;
    char line[256];
    long checked = 0, supervised = 0;
    FILE *fp = fopen(path, "r");
    if (fp == NULL) {
        perror(path);
        failures++;
        return 0;
    }
    regen_node_init(&n, &REGEN_CAL_DEFAULT, 1000);
    while (fgets(line, sizeof line, fp)) {
        double t;
        char iface[32], frame[64];
        unsigned id;
        regen_frame_t f;
        char *hash;
        size_t i, hex;
        if (sscanf(line, "(%lf) %31s %63s", &t, iface, frame) != 3 || (hash = strchr(frame, '#')) == NULL) {
            continue;
        }
        *hash = 0;
        id = (unsigned)strtoul(frame, NULL, 16);
        hex = strlen(hash + 1);
        if (id > 0x7FF || hex % 2 || hex > 16) {
            continue;
        }
        f.id = (uint16_t)id;
        f.len = (uint8_t)(hex / 2);
        for (i = 0; i < f.len; i++) {
            char b[3] = {hash[1 + 2 * i], hash[2 + 2 * i], 0};
            f.data[i] = (uint8_t)strtoul(b, NULL, 16);
        }
        if (id != 0x80 && id != 0x81 && !(id >= 0x90 && id <= 0x93) && id != 0xA0 && id != 0x100 && id != 0x110 && id != 0x120) {
            continue;
        }
        CHECK(f.data[0] == regen_e2e_crc(f.id, f.data, f.len));
        checked++;
        if (id < 0x100 && id != 0x81) {
            regen_rx_verdict_t v = regen_sup_on_frame(&n.sup, (uint32_t)(t * 1e6), f.id, f.data, f.len);
            CHECK(v == REGEN_RX_OK);
            supervised++;
        }
    }
    fclose(fp);
    printf("recording %s: %ld frames pass the C E2E check, %ld plant frames the C supervisor\n", path, checked,
           supervised);
    CHECK(checked > 0 && supervised > 0);
    return checked;
}

int main(int argc, char **argv)
{
    int i;
    crc_vectors();
    supervisor_classes();
    rounding();
    node_lockstep();
    for (i = 1; i < argc; i++) {
        recording(argv[i]);
    }
    if (failures) {
        fprintf(stderr, "test_core: %d check(s) failed\n", failures);
        return 1;
    }
    printf("test_core: all checks passed\n");
    return 0;
}
