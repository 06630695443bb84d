#include "law.h"

#define PI_F 3.14159265f

const regen_cal_t REGEN_CAL_DEFAULT = {
    /* vehicle */ 1325.0f, 0.3f, 0.5f, 2.6f, 1.3f, 9.81f,
    /* motor: K_e = 520.88 N.m / 600 A */ 1.0f, 0.868133f, 0.02f,
    /* limits */ 322.7f, 520.88f, 40000.0f, 600.0f, 0.95f,
    /* regen */ 5.0f, 10.0f, 0.95f, 3000.0f, 1.0f,
    /* current loop, on the boost stage's ~1000 A per unit duty */ 3e-4f, 0.1f,
    /* slip */ 0.15f, 0.06f, 8.0f, 2.0f, 1.0f, 1.0f,
    /* pedal */ 0.5f,
};

static float clampf(float x, float lo, float hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

static float maxf(float a, float b)
{
    return a > b ? a : b;
}

static float minf(float a, float b)
{
    return a < b ? a : b;
}

static float absf(float a)
{
    return a < 0.0f ? -a : a;
}

/* NaN or infinity (a frame that decoded to nonsense) reads as `fallback`. */
static float finite_or(float x, float fallback)
{
    return (x == x && x - x == 0.0f) ? x : fallback;
}

void regen_law_init(regen_law_t *s)
{
    s->speed_mps = 0.0f;
    s->i_cmd_a = 0.0f;
    s->integ = 0.0f;
    s->scale_front = 1.0f;
    s->scale_rear = 1.0f;
    s->holdoff_s = 0.0f;
    s->started = 0;
    s->slip_front = 0;
    s->slip_rear = 0;
}

/* Friction release while an axle slips, re-application once it has recovered. */
static float slip_scale(float scale, uint8_t *active, float slip, const regen_cal_t *c, float dt)
{
    if (slip > c->slip_on) {
        *active = 1;
    } else if (slip < c->slip_off) {
        *active = 0;
    }
    return clampf(*active ? scale - c->release_per_s * dt : scale + c->reapply_per_s * dt, 0.0f, 1.0f);
}

void regen_law_step(regen_law_t *s, const regen_cal_t *c, const regen_inputs_t *in, float dt, regen_outputs_t *o)
{
    const float r = c->wheel_radius_m;
    const float k1 = r / (c->ke_vs_per_rad * c->gear_ratio); /* armature A per newton at the wheel */
    int stale = in->motor == REGEN_IN_STALE || in->chassis == REGEN_IN_STALE || in->driver == REGEN_IN_STALE ||
                in->battery == REGEN_IN_STALE || in->bms == REGEN_IN_STALE;
    int invalid = in->motor == REGEN_IN_INVALID || in->chassis == REGEN_IN_INVALID ||
                  in->driver == REGEN_IN_INVALID || in->battery == REGEN_IN_INVALID || in->bms == REGEN_IN_INVALID;
    int safe = stale || invalid;
    float pedal = clampf(finite_or(in->brake_pedal_pct, 0.0f), 0.0f, 100.0f);
    float accel_pedal = clampf(finite_or(in->accel_pedal_pct, 0.0f), 0.0f, 100.0f);
    int braking = pedal > c->brake_deadband_pct;
    float z = pedal / 100.0f;
    float weight = c->mass_kg * c->gravity_mps2;
    float a = c->wheelbase_m - c->cg_to_rear_axle_m;
    float front_n = z * weight * (c->cg_to_rear_axle_m + z * c->cg_height_m) / c->wheelbase_m;
    float rear_n = maxf(z * weight * (a - z * c->cg_height_m) / c->wheelbase_m, 0.0f);
    float v_front = finite_or(in->wheel_speed_front_radps, 0.0f) * r;
    float v_rear = finite_or(in->wheel_speed_rear_radps, 0.0f) * r;
    float omega_m = absf(finite_or(in->motor_speed_rpm, 0.0f)) * PI_F / 30.0f;
    float i_meas = maxf(-finite_or(in->armature_current_a, 0.0f), 0.0f);
    float v_dc = maxf(finite_or(in->dc_link_voltage_v, 0.0f), 1.0f);
    float regen_n = 0.0f, i_target, achieved_n;
    regen_outputs_t zero = {REGEN_MODE_OFF, 0, 0, 0, 0, 0, 0, 0, REGEN_STATE_STANDBY, 0, 0, 0};

    *o = zero;
    o->fault_bits = (uint8_t)((stale ? REGEN_FAULT_STALE : 0u) | (invalid ? REGEN_FAULT_INVALID : 0u));
    if (safe) {
        /* The hydraulic backup: friction on the pedal's split, nothing electrical. */
        regen_law_init(s);
        o->friction_torque_front_nm = front_n * r;
        o->friction_torque_rear_nm = rear_n * r;
        o->state = REGEN_STATE_SAFE;
        return;
    }

    /* Speed: the faster wheel while braking (the slower one may slip), falling no faster than
     * the accelerometer allows, so that two locked wheels still read as moving. */
    {
        float measured = braking ? maxf(v_front, v_rear) : v_rear;
        float floor = s->speed_mps - (absf(finite_or(in->long_accel_mps2, 0.0f)) + 2.0f) * dt;
        s->speed_mps = maxf(s->started ? maxf(measured, floor) : measured, 0.0f);
        s->started = 1;
    }
    if (braking && s->speed_mps > c->slip_min_speed_mps) {
        s->scale_front = slip_scale(s->scale_front, &s->slip_front, (s->speed_mps - v_front) / s->speed_mps, c, dt);
        s->scale_rear = slip_scale(s->scale_rear, &s->slip_rear, (s->speed_mps - v_rear) / s->speed_mps, c, dt);
    } else {
        s->slip_front = s->slip_rear = 0;
        s->scale_front = s->scale_rear = 1.0f;
    }
    s->holdoff_s = s->slip_front ? c->regen_holdoff_s : maxf(s->holdoff_s - dt, 0.0f);
    o->slip_front = s->slip_front;
    o->slip_rear = s->slip_rear;
    o->fault_bits |= (uint8_t)((s->slip_front ? REGEN_FAULT_SLIP_FRONT : 0u) | (s->slip_rear ? REGEN_FAULT_SLIP_REAR : 0u));

    /* Regen: the front axle's demand, within the motor, the inverter, the BMS and the fade. */
    if (braking && s->holdoff_s <= 0.0f) {
        float kph = s->speed_mps * 3.6f;
        float fade = clampf((kph - c->fade_zero_kph) / (c->fade_full_kph - c->fade_zero_kph), 0.0f, 1.0f);
        float emf = c->ke_vs_per_rad * omega_m;
        float i_bms = c->bms_margin * maxf(finite_or(in->max_charge_current_a, 0.0f), 0.0f) *
                      maxf(finite_or(in->pack_voltage_v, 0.0f), 0.0f) / maxf(emf, 1.0f);
        regen_n = minf(front_n, c->max_regen_torque_nm * c->gear_ratio / r) * fade;
        if (regen_n * k1 > i_bms) {
            regen_n = i_bms / k1;
            o->fault_bits |= REGEN_FAULT_BMS_LIMIT;
        }
    }
    i_target = minf(regen_n * k1, c->max_current_a);
    if (i_target < c->min_current_a) {
        i_target = 0.0f;
    }
    s->i_cmd_a = i_target > s->i_cmd_a ? minf(i_target, s->i_cmd_a + c->current_slew_a_per_s * dt) : i_target;
    if (s->i_cmd_a > 0.0f) {
        float emf = c->ke_vs_per_rad * omega_m;
        float dp = clampf((emf - c->loop_resistance_ohm * s->i_cmd_a) / v_dc, 1.0f - c->max_duty, 1.0f);
        float err = s->i_cmd_a - i_meas;
        float duty = (1.0f - dp) + c->kp_per_a * err + s->integ;
        if (duty > 0.0f && duty < c->max_duty) {
            s->integ += c->ki_per_as * err * dt; /* no wind-up against a limit */
        }
        o->mode = REGEN_MODE_REGEN;
        o->boost_duty = clampf(duty, 0.0f, c->max_duty);
        o->regen_current_cmd_a = s->i_cmd_a;
    } else {
        s->integ = 0.0f;
    }
    o->regen_force_n = regen_n;

    /* Drive: the accelerator asks for a share of the peak torque, within power and the BMS. */
    if (!braking && accel_pedal > 0.0f) {
        float t = accel_pedal / 100.0f * c->max_drive_torque_nm;
        if (omega_m > 1.0f) {
            float p_bms = maxf(finite_or(in->pack_voltage_v, 0.0f), 0.0f) *
                          maxf(finite_or(in->max_discharge_current_a, 0.0f), 0.0f);
            t = minf(minf(t, c->max_power_w / omega_m), p_bms / omega_m);
        }
        o->mode = REGEN_MODE_DRIVE;
        o->drive_torque_nm = maxf(t, 0.0f);
    }

    /* Blending: friction makes up what the measured current delivers short of the demand. */
    achieved_n = o->mode == REGEN_MODE_REGEN ? i_meas / k1 : 0.0f;
    if (braking) {
        o->friction_torque_front_nm = maxf(front_n - achieved_n, 0.0f) * s->scale_front * r;
        o->friction_torque_rear_nm = rear_n * s->scale_rear * r;
        o->regen_share = front_n + rear_n > 0.0f ? achieved_n / (front_n + rear_n) : 0.0f;
    }
    if (o->mode == REGEN_MODE_DRIVE) {
        o->state = REGEN_STATE_DRIVE;
    } else if (braking && o->mode == REGEN_MODE_REGEN && o->friction_torque_front_nm <= 0.0f &&
               o->friction_torque_rear_nm <= 0.0f) {
        o->state = REGEN_STATE_REGEN;
    } else if (braking) {
        o->state = REGEN_STATE_BLENDED;
    } else {
        o->state = REGEN_STATE_STANDBY;
    }
}
