/*
 * What one control step of the C template costs, double path against float path (REGEN_FLOAT).
 * A lockstep session of STEPS steps of a braking stop (25 m/s down to rest, the pedal pressed
 * after 0.1 s, regen fading out below 10 km/h, the law's every branch on the way), fed as the
 * bench feeds a board: each step's plant frames on their cycles, then the PlantStep, whose answer
 * (the control step and the encoding of EcuBrake, EcuStatus, EcuFast) is "the step".
 *
 * - On the host it is run under callgrind (bench/bench.mk): instructions per step from two runs
 *   of different lengths, so start-up cancels.
 * - On a Cortex-M4F (single-precision FPU: double in software, as on a C28x with FPU32 under
 *   EABI) it runs on QEMU's netduinoplus2 under -icount: SysTick, on the 168 MHz processor clock,
 *   counts each step and each frame's receive; a calibration loop of known length converts ticks
 *   to instructions. Instructions, not cycles: QEMU models no pipeline, no flash wait states.
 */
#include <string.h>

#include "e2e.h"
#include "node.h"
#include "regen.h"
#include "regen_meta.h"
#include "session.h"

#ifndef STEPS
#define STEPS 3000u
#endif

static regen_node_t node;

static void protect(regen_frame_t *f, uint16_t id, uint8_t len, uint8_t counter)
{
    f->id = id;
    f->len = len;
    regen_e2e_protect(id, f->data, len, counter);
}

/* Step k's plant frames into f[]; returns how many. */
static int plant(uint32_t k, regen_frame_t *f)
{
    int n = 0;
    /* Physical values, as raw integers (no floating point in the harness itself). */
    int32_t v_cmps = 2500 - (int32_t)(k > 100u ? (k - 100u) * 25u / 30u : 0u); /* ~8.3 m/s^2 after 0.1 s */
    uint16_t pedal = (uint16_t)(k > 100u ? 300u : 0u);
    if (v_cmps < 0) {
        v_cmps = 0;
    }
    {
        struct regen_plant_fast_t m;
        memset(&m, 0, sizeof m);
        memset(f[n].data, 0, sizeof f[n].data);
        m.hall_sector = (uint8_t)(1u + k % 6u);
        m.motor_speed = (int16_t)(v_cmps * 30 / 94);             /* rpm: v / 0.3 m * 30 / pi */
        m.armature_current = (int16_t)(k > 110u ? -400 : 0);    /* -200 A: regenerating */
        m.dc_link_voltage = 740;
        m.back_emf = (uint16_t)(v_cmps * 29 / 100);
        (void)regen_plant_fast_pack(f[n].data, &m, REGEN_PLANT_FAST_LENGTH);
        protect(&f[n++], REGEN_PLANT_FAST_FRAME_ID, REGEN_PLANT_FAST_LENGTH, (uint8_t)(k % 15u));
    }
    if (k % 10u == 0) {
        uint8_t c = (uint8_t)(k / 10u % 15u);
        struct regen_plant_chassis_t ch;
        struct regen_plant_driver_t dr;
        struct regen_plant_battery_t ba;
        struct regen_plant_bms_t bm;
        memset(&ch, 0, sizeof ch);
        memset(&dr, 0, sizeof dr);
        memset(&ba, 0, sizeof ba);
        memset(&bm, 0, sizeof bm);
        ch.wheel_speed_front = (int16_t)(v_cmps * 100 / 30);
        ch.wheel_speed_rear = (int16_t)(v_cmps * 100 / 30);
        ch.long_accel = (int16_t)(k > 100u ? -8300 : 0);
        memset(f[n].data, 0, sizeof f[n].data);
        (void)regen_plant_chassis_pack(f[n].data, &ch, REGEN_PLANT_CHASSIS_LENGTH);
        protect(&f[n++], REGEN_PLANT_CHASSIS_FRAME_ID, REGEN_PLANT_CHASSIS_LENGTH, c);
        dr.brake_pedal = pedal;
        memset(f[n].data, 0, sizeof f[n].data);
        (void)regen_plant_driver_pack(f[n].data, &dr, REGEN_PLANT_DRIVER_LENGTH);
        protect(&f[n++], REGEN_PLANT_DRIVER_FRAME_ID, REGEN_PLANT_DRIVER_LENGTH, c);
        ba.soc = 6000;
        ba.pack_voltage = 7400;
        ba.pack_current = (int16_t)(k > 110u ? -4000 : 0);
        memset(f[n].data, 0, sizeof f[n].data);
        (void)regen_plant_battery_pack(f[n].data, &ba, REGEN_PLANT_BATTERY_LENGTH);
        protect(&f[n++], REGEN_PLANT_BATTERY_FRAME_ID, REGEN_PLANT_BATTERY_LENGTH, c);
        bm.max_charge_current = 3000;
        bm.max_discharge_current = 5000;
        bm.pack_temperature = 650;
        memset(f[n].data, 0, sizeof f[n].data);
        (void)regen_plant_bms_pack(f[n].data, &bm, REGEN_PLANT_BMS_LENGTH);
        protect(&f[n++], REGEN_PLANT_BMS_FRAME_ID, REGEN_PLANT_BMS_LENGTH, c);
    }
    if (k % 100u == 0) {
        struct regen_plant_status_t st;
        memset(&st, 0, sizeof st);
        st.plant_mode = 1;
        st.run_state = 1;
        st.msg_set_major = REGEN_MSG_SET_MAJOR;
        st.msg_set_minor = REGEN_MSG_SET_MINOR;
        st.sim_time = k;
        memset(f[n].data, 0, sizeof f[n].data);
        (void)regen_plant_status_pack(f[n].data, &st, REGEN_PLANT_STATUS_LENGTH);
        protect(&f[n++], REGEN_PLANT_STATUS_FRAME_ID, REGEN_PLANT_STATUS_LENGTH, (uint8_t)(k / 100u % 15u));
    }
    return n;
}

static void tick(uint32_t k, regen_frame_t *f)
{
    struct regen_plant_step_t m;
    memset(&m, 0, sizeof m);
    memset(f->data, 0, sizeof f->data);
    m.step = k;
    (void)regen_plant_step_pack(f->data, &m, REGEN_PLANT_STEP_LENGTH);
    protect(f, REGEN_PLANT_STEP_FRAME_ID, REGEN_PLANT_STEP_LENGTH, (uint8_t)(k % 15u));
}

static void start(void)
{
    struct regen_plant_session_t m;
    regen_frame_t f;
    regen_frames_t out;
    memset(&m, 0, sizeof m);
    memset(f.data, 0, sizeof f.data);
    m.command = REGEN_PLANT_SESSION_COMMAND_START_CHOICE;
    m.session_mode = REGEN_PLANT_SESSION_SESSION_MODE_LOCKSTEP_CHOICE;
    m.session_id = 1;
    m.step_length = 1000;
    m.protocol_major = REGEN_PROTOCOL_MAJOR;
    m.msg_set_major = REGEN_MSG_SET_MAJOR;
    m.msg_set_minor = REGEN_MSG_SET_MINOR;
    (void)regen_plant_session_pack(f.data, &m, REGEN_PLANT_SESSION_LENGTH);
    protect(&f, REGEN_PLANT_SESSION_FRAME_ID, REGEN_PLANT_SESSION_LENGTH, 0);
    regen_node_init(&node, &REGEN_CAL_DEFAULT);
    regen_node_receive(&node, 0, &f, &out);
}

/* ---- timing: nothing on the host (callgrind counts), SysTick on the Cortex-M ---- */
#ifdef __arm__
#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
static uint32_t now_ticks(void)
{
    return SYST_CVR; /* counts down, 24 bits */
}
static uint32_t elapsed(uint32_t from, uint32_t to)
{
    return (from - to) & 0xFFFFFFu;
}
#else
static uint32_t now_ticks(void)
{
    return 0;
}
static uint32_t elapsed(uint32_t from, uint32_t to)
{
    return from - to;
}
#endif

typedef struct {
    uint32_t n, max;
    uint64_t sum;
} stat_t;

static void add(stat_t *s, uint32_t v)
{
    s->n++;
    s->sum += v;
    if (v > s->max) {
        s->max = v;
    }
}

static stat_t step_cost, frame_cost;
static uint32_t answered, regen_steps;

static void run(uint32_t steps)
{
    uint32_t k;
    start();
    for (k = 0; k < steps; k++) {
        regen_frame_t f[6], t;
        regen_frames_t out;
        int i, n = plant(k, f);
        uint32_t t0, t1;
        for (i = 0; i < n; i++) {
            t0 = now_ticks();
            regen_node_receive(&node, k * 1000u, &f[i], &out);
            t1 = now_ticks();
            add(&frame_cost, elapsed(t0, t1));
        }
        tick(k, &t);
        t0 = now_ticks();
        regen_node_receive(&node, k * 1000u, &t, &out);
        t1 = now_ticks();
        add(&step_cost, elapsed(t0, t1));
        answered += out.count;
        regen_steps += node.run.last.mode == REGEN_MODE_REGEN;
    }
}

#ifdef __arm__
/* ARM semihosting (QEMU -semihosting): write a string, exit. */
static int semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}
static void put(const char *s)
{
    (void)semihost(0x04, s);
}
static void put_u(uint64_t v)
{
    char b[24];
    int i = 23;
    b[i] = 0;
    do {
        b[--i] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v && i > 0);
    put(&b[i]);
}
/* The two parts the paths differ in, one signal at a time, as the node calls them: the template's
 * encoder on a float from the law, and a cantools decoder (loop overhead included). */
static const float law_values[8] = {0.42f, 120.5f, 0.0f, 873.25f, 3.3f, 5999.9f, 0.001f, 250.0f};
static volatile regen_raw_t raw_sink;
static volatile regen_real_t real_sink;
static uint32_t encode_ticks(uint32_t n)
{
    uint32_t i, t0 = now_ticks();
    for (i = 0; i < n; i++) {
        int sat = 0;
        raw_sink = regen_encode_raw(REGEN_REAL(law_values[i & 7u]), REGEN_REAL(0.1), REGEN_REAL(0.0), 0, 60000, &sat);
    }
    return elapsed(t0, now_ticks());
}
static uint32_t decode_ticks(uint32_t n)
{
    uint32_t i, t0 = now_ticks();
    for (i = 0; i < n; i++) {
        real_sink = regen_plant_battery_pack_voltage_decode((uint16_t)(i & 0x3FFFu));
    }
    return elapsed(t0, now_ticks());
}
static uint32_t empty_ticks(uint32_t n)
{
    uint32_t i, t0 = now_ticks();
    for (i = 0; i < n; i++) {
        raw_sink = (regen_raw_t)i;
    }
    return elapsed(t0, now_ticks());
}

/* A loop of exactly 2 instructions an iteration (subs, bne), for ticks per instruction. */
static uint32_t calibrate(uint32_t iterations)
{
    uint32_t t0 = now_ticks(), t1;
    register uint32_t r = iterations;
    __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(r));
    t1 = now_ticks();
    return elapsed(t0, t1);
}
int main(void)
{
    static const uint32_t iters = 1000000u; /* 2 M instructions: under SysTick's 24-bit wrap */
    uint32_t cal, enc, dec, emp;
    SYST_RVR = 0xFFFFFFu;
    SYST_CVR = 0;
    SYST_CSR = 5u; /* processor clock, no interrupt */
    cal = calibrate(iters);
    enc = encode_ticks(1000u);
    dec = decode_ticks(1000u);
    emp = empty_ticks(1000u);
    run(STEPS);
    put(sizeof(regen_real_t) == sizeof(float) ? "float" : "double");
    put(" path on a Cortex-M4F (QEMU -icount): calibration ");
    put_u(cal);
    put(" ticks for 2000000 instructions; ");
    put_u(step_cost.n);
    put(" steps, ticks per step mean ");
    put_u(step_cost.sum / step_cost.n);
    put(" max ");
    put_u(step_cost.max);
    put("; per received plant frame mean ");
    put_u(frame_cost.sum / frame_cost.n);
    put(" max ");
    put_u(frame_cost.max);
    put("; instructions = ticks x 2000000 / calibration; ");
    put_u(regen_steps);
    put(" steps in regen; 1000 encodes ");
    put_u(enc);
    put(" ticks, 1000 decodes ");
    put_u(dec);
    put(" ticks, 1000 empty iterations ");
    put_u(emp);
    put(" ticks\n");
    for (;;) {
        /* SYS_EXIT; on AArch32 r1 holds the reason itself: ADP_Stopped_ApplicationExit. */
        (void)semihost(0x18, (const void *)0x20026u);
    }
}
#else
#include <stdio.h>
#include <stdlib.h>
int main(int argc, char **argv)
{
    uint32_t steps = argc > 1 ? (uint32_t)strtoul(argv[1], NULL, 10) : STEPS;
    run(steps);
    printf("%u steps, %u frames answered, %u steps in regen\n", (unsigned)steps, (unsigned)answered,
           (unsigned)regen_steps);
    return answered >= steps ? 0 : 1;
}
#endif
