/*
 * A simple regenerative-braking and drive control law, independent of CAN: decoded inputs in,
 * commands out, every quantity in SI units (or percent where the DBC says so), in float.
 *
 * It is a template to replace, not the paper's controller (that one is the Rust `controller`
 * crate): the brake pedal asks for a deceleration (100 % = 1 g); the demand is split between
 * the axles on the ideal (I-curve) distribution; the front axle's share is asked of the motor
 * first, within every limit the board knows -- the motor's peak regenerative torque, the
 * inverter's current limit, the BMS's charge current, a fade below 10 km/h -- and the friction
 * brakes make up what the measured current does not deliver. The boost duty is a feed-forward
 * from the averaged boost stage, (1 - D) * V_dc = E - R * I, plus a PI loop on the measured
 * current. A wheel that slips more than 15 % has its friction released and regen cut. With any
 * input stale or invalid the law stops regen and follows the pedal on friction alone.
 *
 * float only: a C28x with FPU32 and a Cortex-M4F have single-precision FPUs, and under C2000's
 * EABI `double` is 64 bits in software, so nothing here uses double (-Wdouble-promotion holds it).
 */
#ifndef REGEN_LAW_H
#define REGEN_LAW_H

#include "regen_types.h"

/* What the law believes about the vehicle (docs/board-contract.md lists the plant's values). */
typedef struct {
    float mass_kg, wheel_radius_m, cg_height_m, wheelbase_m, cg_to_rear_axle_m, gravity_mps2;
    float gear_ratio, ke_vs_per_rad, loop_resistance_ohm;
    float max_regen_torque_nm, max_drive_torque_nm, max_power_w, max_current_a, max_duty;
    float fade_zero_kph, fade_full_kph, bms_margin, current_slew_a_per_s, min_current_a;
    float kp_per_a, ki_per_as;
    float slip_on, slip_off, release_per_s, reapply_per_s, regen_holdoff_s, slip_min_speed_mps;
    float brake_deadband_pct;
} regen_cal_t;

/* The plant's default vehicle (the paper's), as the board contract states it. */
extern const regen_cal_t REGEN_CAL_DEFAULT;

/* Input health, per source message. */
typedef enum { REGEN_IN_OK = 0, REGEN_IN_STALE, REGEN_IN_INVALID } regen_health_t;

typedef struct {
    float motor_speed_rpm, armature_current_a, dc_link_voltage_v, back_emf_v;
    float wheel_speed_front_radps, wheel_speed_rear_radps, long_accel_mps2;
    float brake_pedal_pct, accel_pedal_pct;
    float soc, pack_voltage_v, pack_current_a;
    float max_charge_current_a, max_discharge_current_a, pack_temperature_degc;
    regen_health_t motor, chassis, driver, battery, bms;
} regen_inputs_t;

typedef enum { REGEN_MODE_OFF = 0, REGEN_MODE_DRIVE = 1, REGEN_MODE_REGEN = 2 } regen_mode_t;

/* ControllerState values of EcuStatus. */
typedef enum {
    REGEN_STATE_INIT = 0,
    REGEN_STATE_STANDBY,
    REGEN_STATE_DRIVE,
    REGEN_STATE_REGEN,
    REGEN_STATE_BLENDED,
    REGEN_STATE_SAFE,
    REGEN_STATE_FAULT
} regen_state_t;

/* FaultBits of EcuStatus. */
#define REGEN_FAULT_STALE 0x01u
#define REGEN_FAULT_INVALID 0x02u
#define REGEN_FAULT_SLIP_FRONT 0x04u
#define REGEN_FAULT_SLIP_REAR 0x08u
#define REGEN_FAULT_BMS_LIMIT 0x10u
#define REGEN_FAULT_TRACKING 0x20u
#define REGEN_FAULT_VERSION 0x40u

typedef struct {
    regen_mode_t mode;
    float boost_duty, regen_current_cmd_a, drive_torque_nm;
    float friction_torque_front_nm, friction_torque_rear_nm;
    uint8_t slip_front, slip_rear;
    regen_state_t state;
    uint8_t fault_bits;
    float regen_share, regen_force_n;
} regen_outputs_t;

typedef struct {
    float speed_mps, i_cmd_a, integ, scale_front, scale_rear, holdoff_s;
    uint8_t started, slip_front, slip_rear;
} regen_law_t;

void regen_law_init(regen_law_t *s);

/* One control step of dt_s seconds. */
void regen_law_step(regen_law_t *s, const regen_cal_t *c, const regen_inputs_t *in, float dt_s, regen_outputs_t *out);

#endif
