/* Frames a bench would send, and checks of what the node answers, for the tests. */
#ifndef REGEN_TEST_FRAMES_H
#define REGEN_TEST_FRAMES_H
#include "node.h"
#include "regen.h"

/* Protects f (id, len) with counter. */
void frame_of(regen_frame_t *f, uint16_t id, uint8_t len, uint8_t counter);
void session_frame(regen_frame_t *f, uint8_t command, uint8_t lockstep, uint8_t id, uint16_t step_us,
                   uint8_t protocol_major, uint8_t msg_set_major, uint8_t counter);
/* A Start of this board's versions. */
void start_frame(regen_frame_t *f, uint8_t id, uint8_t lockstep, uint16_t step_us);
void step_frame(regen_frame_t *f, uint32_t k, uint8_t last, uint8_t counter);
/* A braking vehicle at 20 m/s, pedal 30 %: PlantFast, Chassis, Driver, Battery, Bms, Status. */
void plant_frames(regen_frame_t f[6], uint8_t c, uint8_t run_state, uint8_t major);
struct regen_ecu_info_t info_of(const regen_frame_t *f);
/* `o` is one EcuInfo in this state with this echo and the board's versions. */
int is_info(const regen_frames_t *o, uint8_t state, uint8_t echo);
#endif
