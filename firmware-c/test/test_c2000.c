/*
 * The C2000 board layer (c2000/regen_c2000.c) against the recording fake of C2000Ware's driverlib
 * (test/c2000_fake/): the calls it makes to set the DCAN up, what its interrupt reads and clears,
 * what the background sends in which object, and how bus health reaches EcuStatus and EcuInfo.
 */
#include <string.h>

#include "check.h"
#include "e2e.h"
#include "frames.h"
#include "regen_c2000.h"
#include "regen_meta.h"

static regen_c2000_t board;

static uint32_t rx_object(uint16_t id)
{
    switch (id) {
    case REGEN_PLANT_FAST_FRAME_ID: return 5;
    case REGEN_PLANT_STEP_FRAME_ID: return 6;
    case REGEN_PLANT_SESSION_FRAME_ID: return 7;
    case REGEN_PLANT_CHASSIS_FRAME_ID: return 8;
    case REGEN_PLANT_DRIVER_FRAME_ID: return 9;
    case REGEN_PLANT_BATTERY_FRAME_ID: return 10;
    case REGEN_PLANT_BMS_FRAME_ID: return 11;
    case REGEN_PLANT_STATUS_FRAME_ID: return 12;
    default: return 0;
    }
}

/* The frame arrives on the bus into its receive object, as a DCAN stores it (one octet per
 * 16-bit element). */
static void deliver(const regen_frame_t *f, uint16_t dlc)
{
    uint16_t d[8];
    uint16_t i;
    for (i = 0; i < 8u; i++) {
        d[i] = i < f->len ? (uint16_t)f->data[i] : 0u;
    }
    CHECK(fake_can_deliver(rx_object(f->id), dlc, d));
}

/* What the bus took: objects in the order they left, and their frames. */
static uint32_t objs[8];
static uint16_t lens[8];
static uint16_t datas[8][8];

static void as_frame(uint32_t k, uint16_t id, regen_frame_t *f)
{
    uint16_t i;
    f->id = id;
    f->len = (uint8_t)lens[k];
    for (i = 0; i < 8u; i++) {
        f->data[i] = REGEN_OCTET(datas[k][i]);
    }
}

static void bit_timing(void)
{
    regen_c2000_bit_timing_t t;
    /* TMS320F28379D: SYSCLK 200 MHz -> 20 tq of 50 ns, prescaler 10, sample point 75 %. */
    CHECK(regen_c2000_bit_timing(200000000ul, 1000000ul, &t));
    CHECK(t.tq_per_bit == 20 && t.brp == 10 && t.sample_point_permille == 750);
    CHECK(t.prescaler == 9 && t.prescaler_extension == 0 && t.tseg1 == 13 && t.tseg2 == 4 && t.sjw == 3);
    /* TMS320F280039C: 120 MHz -> prescaler 6. */
    CHECK(regen_c2000_bit_timing(120000000ul, 1000000ul, &t) && t.brp == 6 && t.tq_per_bit == 20);
    /* A 150 MHz part: 15 tq, prescaler 10, sample point 80 %. */
    CHECK(regen_c2000_bit_timing(150000000ul, 1000000ul, &t) && t.tq_per_bit == 15 && t.brp == 10);
    CHECK(t.sample_point_permille == 800 && t.sjw == 2);
    /* 7 MHz has no exact 1 Mbit/s: refused, and init touches nothing. */
    CHECK(!regen_c2000_bit_timing(7000000ul, 1000000ul, &t));
    fake_can_reset();
    CHECK(!regen_c2000_init(&board, CANA_BASE, 7000000ul, &REGEN_CAL_DEFAULT));
    CHECK(fake_can.log_len == 0);
}

static void init_calls(void)
{
    static const uint32_t want[12][4] = {
        /* object, id, type, length */
        {1, REGEN_ECU_BRAKE_FRAME_ID, CAN_MSG_OBJ_TYPE_TX, REGEN_ECU_BRAKE_LENGTH},
        {2, REGEN_ECU_STATUS_FRAME_ID, CAN_MSG_OBJ_TYPE_TX, REGEN_ECU_STATUS_LENGTH},
        {3, REGEN_ECU_FAST_FRAME_ID, CAN_MSG_OBJ_TYPE_TX, REGEN_ECU_FAST_LENGTH},
        {4, REGEN_ECU_INFO_FRAME_ID, CAN_MSG_OBJ_TYPE_TX, REGEN_ECU_INFO_LENGTH},
        {5, REGEN_PLANT_FAST_FRAME_ID, CAN_MSG_OBJ_TYPE_RX, REGEN_PLANT_FAST_LENGTH},
        {6, REGEN_PLANT_STEP_FRAME_ID, CAN_MSG_OBJ_TYPE_RX, REGEN_PLANT_STEP_LENGTH},
        {7, REGEN_PLANT_SESSION_FRAME_ID, CAN_MSG_OBJ_TYPE_RX, REGEN_PLANT_SESSION_LENGTH},
        {8, REGEN_PLANT_CHASSIS_FRAME_ID, CAN_MSG_OBJ_TYPE_RX, REGEN_PLANT_CHASSIS_LENGTH},
        {9, REGEN_PLANT_DRIVER_FRAME_ID, CAN_MSG_OBJ_TYPE_RX, REGEN_PLANT_DRIVER_LENGTH},
        {10, REGEN_PLANT_BATTERY_FRAME_ID, CAN_MSG_OBJ_TYPE_RX, REGEN_PLANT_BATTERY_LENGTH},
        {11, REGEN_PLANT_BMS_FRAME_ID, CAN_MSG_OBJ_TYPE_RX, REGEN_PLANT_BMS_LENGTH},
        {12, REGEN_PLANT_STATUS_FRAME_ID, CAN_MSG_OBJ_TYPE_RX, REGEN_PLANT_STATUS_LENGTH},
    };
    const fake_record_t *r = fake_can.log;
    uint32_t i;
    fake_can_reset();
    CHECK(regen_c2000_init(&board, CANA_BASE, 200000000ul, &REGEN_CAL_DEFAULT));
    CHECK(fake_can.log_len == 19 && fake_can.started);
    CHECK(r[0].call == FAKE_INIT_MODULE && r[0].base == CANA_BASE);
    CHECK(r[1].call == FAKE_SET_BIT_TIMING && r[1].arg[0] == 9 && r[1].arg[1] == 0 && r[1].arg[2] == 13 &&
          r[1].arg[3] == 4 && r[1].arg[4] == 3);
    for (i = 0; i < 12; i++) {
        const fake_record_t *s = &r[2 + i];
        uint32_t flags = want[i][2] == CAN_MSG_OBJ_TYPE_RX ? CAN_MSG_OBJ_RX_INT_ENABLE : CAN_MSG_OBJ_NO_FLAGS;
        CHECK(s->call == FAKE_SETUP_OBJECT && s->arg[0] == want[i][0] && s->arg[1] == want[i][1]);
        CHECK(s->arg[2] == want[i][2] && s->arg[3] == 0 && s->arg[4] == flags && s->arg[5] == want[i][3]);
        CHECK(fake_can.obj[want[i][0]].frame == CAN_MSG_FRAME_STD);
    }
    CHECK(r[14].call == FAKE_ENABLE_INTERRUPT && r[14].arg[0] == (CAN_INT_IE0 | CAN_INT_ERROR | CAN_INT_STATUS));
    CHECK(r[15].call == FAKE_ENABLE_GLOBAL_INTERRUPT && r[15].arg[0] == CAN_GLOBAL_INT_CANINT0);
    CHECK(r[16].call == FAKE_SET_AUTO_BUS_ON_TIME && r[16].arg[0] == 2000000ul);
    CHECK(r[17].call == FAKE_ENABLE_AUTO_BUS_ON && r[18].call == FAKE_START_MODULE);
}

static void session_through_the_module(void)
{
    regen_frame_t f, p[6], got;
    struct regen_ecu_fast_t fm;
    uint32_t n, i;
    fake_can_reset();
    (void)regen_c2000_init(&board, CANA_BASE, 200000000ul, &REGEN_CAL_DEFAULT);
    /* Power-up: the first poll sends EcuInfo Idle in object 4. */
    regen_c2000_poll(&board, 0);
    n = fake_can_transmit(objs, lens, datas, 8);
    CHECK(n == 1 && objs[0] == REGEN_C2000_OBJ_ECU_INFO && lens[0] == 8);
    fake_can_clear_log();
    /* A Start arrives: the interrupt reads object 7, clears it, then finds nothing more. */
    start_frame(&f, 1, 1, 1000);
    deliver(&f, f.len);
    regen_c2000_isr(&board);
    CHECK(fake_can.log_len == 5);
    CHECK(fake_can.log[0].call == FAKE_GET_INTERRUPT_CAUSE && fake_can.log[0].arg[0] == 7);
    CHECK(fake_can.log[1].call == FAKE_READ_MESSAGE && fake_can.log[1].arg[0] == 7);
    CHECK(fake_can.log[2].call == FAKE_CLEAR_INTERRUPT_STATUS && fake_can.log[2].arg[0] == 7);
    CHECK(fake_can.log[3].call == FAKE_GET_INTERRUPT_CAUSE && fake_can.log[3].arg[0] == 0);
    CHECK(fake_can.log[4].call == FAKE_CLEAR_GLOBAL_INTERRUPT_STATUS && fake_can.log[4].arg[0] == CAN_GLOBAL_INT_CANINT0);
    /* The ISR did not touch the node; the poll does, and answers Ready in object 4. */
    CHECK(regen_node_session_state(&board.node) == REGEN_SESSION_IDLE && regen_c2000_poll_in_us(&board, 5) == 0);
    regen_c2000_poll(&board, 5);
    CHECK(regen_node_session_state(&board.node) == REGEN_SESSION_READY);
    n = fake_can_transmit(objs, lens, datas, 8);
    CHECK(n == 1 && objs[0] == REGEN_C2000_OBJ_ECU_INFO);
    as_frame(0, REGEN_ECU_INFO_FRAME_ID, &got);
    CHECK(regen_e2e_crc_ok(got.id, got.data, got.len));
    CHECK(info_of(&got).session_state == REGEN_ECU_INFO_SESSION_STATE_READY_CHOICE && info_of(&got).session_echo == 1);
    /* Step 0: six measurements and the tick, all pending at once; one interrupt takes them all. */
    plant_frames(p, 0, 1, REGEN_MSG_SET_MAJOR);
    for (i = 0; i < 6; i++) {
        deliver(&p[i], p[i].len);
    }
    step_frame(&f, 0, 0, 0);
    deliver(&f, f.len);
    regen_c2000_isr(&board);
    CHECK(fake_can_calls(FAKE_READ_MESSAGE) == 8 && board.rx_frames == 8 && board.head - board.tail == 7);
    regen_c2000_poll(&board, 10);
    /* EcuBrake (1), EcuStatus (2), EcuFast (3): the module sends lowest object first, so EcuFast
     * leaves last, as lockstep requires. */
    n = fake_can_transmit(objs, lens, datas, 8);
    CHECK(n == 3 && objs[0] == 1 && objs[1] == 2 && objs[2] == 3);
    as_frame(2, REGEN_ECU_FAST_FRAME_ID, &got);
    CHECK(regen_e2e_crc_ok(got.id, got.data, got.len) && regen_e2e_counter(got.data) == 0);
    CHECK(regen_ecu_fast_unpack(&fm, got.data, got.len) == 0 && fm.step_echo == 0);
    CHECK(board.node.run.sup.counters.ok == 6 && board.tx_replaced == 0);
    /* A PlantFast whose DLC is 7, and one whose DLC field says 12: both wrong lengths. */
    plant_frames(p, 1, 1, REGEN_MSG_SET_MAJOR);
    deliver(&p[0], 7);
    regen_c2000_isr(&board);
    regen_c2000_poll(&board, 20);
    deliver(&p[0], 12);
    regen_c2000_isr(&board);
    regen_c2000_poll(&board, 30);
    CHECK(board.node.run.sup.counters.wrong_length == 2);
}

static void bus_health(void)
{
    regen_frame_t got;
    struct regen_ecu_info_t m;
    uint32_t n;
    fake_can_reset();
    (void)regen_c2000_init(&board, CANA_BASE, 200000000ul, &REGEN_CAL_DEFAULT);
    /* Error counters: TEC 100 is the warning level. */
    fake_can.tec = 100;
    fake_can.rec = 5;
    regen_c2000_poll(&board, 0);
    n = fake_can_transmit(objs, lens, datas, 8);
    as_frame(0, REGEN_ECU_INFO_FRAME_ID, &got);
    m = info_of(&got);
    CHECK(n == 1 && m.tx_error_count == 100 && m.rx_error_count == 5);
    CHECK(m.can_bus_state == REGEN_ECU_INFO_CAN_BUS_STATE_ERROR_WARNING_CHOICE);
    /* The DCAN's REC stops at 127 and says passive with its RP flag. */
    fake_can.tec = 0;
    fake_can.rec = 127;
    fake_can.receive_passive = true;
    regen_c2000_poll(&board, 20000);
    (void)fake_can_transmit(objs, lens, datas, 8);
    as_frame(0, REGEN_ECU_INFO_FRAME_ID, &got);
    CHECK(info_of(&got).can_bus_state == REGEN_ECU_INFO_CAN_BUS_STATE_ERROR_PASSIVE_CHOICE);
    /* Bus-off comes with a status interrupt; reading the status register clears it. */
    fake_can.receive_passive = false;
    fake_can.rec = 0;
    fake_can_status(CAN_STATUS_BUS_OFF | CAN_STATUS_EWARN | CAN_STATUS_EPASS);
    regen_c2000_isr(&board);
    CHECK(board.bus_off == 1 && board.status_irqs == 1 && !fake_can.status_pending);
    regen_c2000_poll(&board, 40000);
    (void)fake_can_transmit(objs, lens, datas, 8);
    as_frame(0, REGEN_ECU_INFO_FRAME_ID, &got);
    CHECK(info_of(&got).can_bus_state == REGEN_ECU_INFO_CAN_BUS_STATE_BUS_OFF_CHOICE);
    /* The module recovers (auto bus-on): the next status interrupt says so. */
    fake_can_status(0);
    regen_c2000_isr(&board);
    regen_c2000_poll(&board, 60000);
    (void)fake_can_transmit(objs, lens, datas, 8);
    as_frame(0, REGEN_ECU_INFO_FRAME_ID, &got);
    CHECK(board.bus_off == 0 && info_of(&got).can_bus_state == REGEN_ECU_INFO_CAN_BUS_STATE_ERROR_ACTIVE_CHOICE);
}

static void overload(void)
{
    regen_frame_t f;
    uint32_t i;
    fake_can_reset();
    (void)regen_c2000_init(&board, CANA_BASE, 200000000ul, &REGEN_CAL_DEFAULT);
    /* Nobody takes the frames off the bus: the next EcuInfo replaces the waiting one. */
    regen_c2000_poll(&board, 0);
    regen_c2000_poll(&board, 20000);
    CHECK(board.tx_frames == 2 && board.tx_replaced == 1);
    CHECK(fake_can_transmit(objs, lens, datas, 8) == 1);
    /* The background does not come round: 16 frames fit the ring, the 17th is counted lost. */
    start_frame(&f, 1, 1, 1000);
    for (i = 0; i < REGEN_C2000_RING + 1u; i++) {
        deliver(&f, f.len);
        regen_c2000_isr(&board);
    }
    CHECK(board.rx_frames == REGEN_C2000_RING + 1u && board.rx_ring_full == 1);
    regen_c2000_poll(&board, 30000);
    CHECK(board.head == board.tail && regen_node_session_state(&board.node) == REGEN_SESSION_READY);
    /* An interrupt from an object that should raise none is cleared and counted. */
    fake_can.obj[REGEN_C2000_OBJ_ECU_FAST].int_pending = 1;
    regen_c2000_isr(&board);
    CHECK(board.spurious_irqs == 1 && !fake_can.obj[REGEN_C2000_OBJ_ECU_FAST].int_pending);
}

void test_c2000(void)
{
    bit_timing();
    init_calls();
    session_through_the_module();
    bus_health();
    overload();
}
