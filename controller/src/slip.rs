//! Slip protection: per axle, the wheel's deceleration over a window, the slip against the
//! vehicle's speed estimate, and an ABS-like friction scale that releases while the wheel slips
//! and re-applies once it grips; and the plausibility bound that keeps a forged or wild wheel
//! speed out of both.

use crate::params::SlipCal;

/// The fastest a wheel can run ahead of the vehicle's speed estimate, m/s per second: more than
/// the motor can accelerate a wheel (≈ 1.5 g at the tyre), so a value beyond it is not a
/// measurement. A CRC-8 lets one random frame in 256 through; this is what stops it.
pub(crate) const PLAUSIBLE_WHEEL_ACCEL_MPS2: f32 = 15.0;
/// Slack on the plausibility bound, m/s (quantisation, a wheel's working slip).
pub(crate) const PLAUSIBLE_WHEEL_MARGIN_MPS: f32 = 2.0;

/// An axle's brakes count as released by slip control at or below this friction scale.
pub(crate) const PLATEAU_RELEASED_SCALE: f32 = 0.25;
/// A released wheel that slips spins up faster than this towards the vehicle's speed, m/s²: on
/// ice (μ 0.1) the tyre still accelerates a wheel of the paper's car at about 25 m/s² at the rim.
pub(crate) const PLATEAU_SPIN_UP_MPS2: f32 = 2.0;
/// Released and not spinning up for this long, the wheels run at the vehicle's speed. It must
/// cover the friction actuator's lag (40 ms: a released brake is still partly on for about
/// 100 ms) and a slipping wheel's spin-up on ice (about a tenth of a second from a lock): at
/// 100 ms a wheel genuinely locked on ice was taken for the vehicle's speed (dry_to_ice locked
/// for 0.33 s). Short against the seconds the uncorrected estimate held the brakes off.
pub(crate) const PLATEAU_S: f32 = 0.3;

#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Axle {
    pub(crate) scale: f32,
    pub(crate) active: bool,
    /// Wheel speed at the start of the deceleration window and the time since.
    window_start_mps: Option<f32>,
    window_s: f32,
    decel_mps2: f32,
}

/// Wheel deceleration is judged over this window: the chassis message's period, and long enough
/// that the transient of a regen torque step (before tyre slip builds up) does not read as low
/// adhesion.
const DECEL_WINDOW_S: f32 = 0.01;

impl Axle {
    pub(crate) fn new() -> Self {
        Self { scale: 1.0, active: false, window_start_mps: None, window_s: 0.0, decel_mps2: 0.0 }
    }
}

impl Axle {
    /// Slip control lets go: full friction, not active.
    pub(crate) fn restore(&mut self) {
        self.scale = 1.0;
        self.active = false;
    }

    /// The wheel's deceleration over the last window, m/s² (negative: spinning up).
    pub(crate) fn decel_mps2(&self) -> f32 {
        self.decel_mps2
    }

    /// Slip judgement and ABS-like modulation for one axle: updates the friction scale and
    /// returns whether the wheel slips now.
    pub(crate) fn update(
        axle: &mut Axle,
        p: &SlipCal,
        wheel_mps: f32,
        speed_mps: f32,
        body_decel: f32,
        braking: bool,
        dt: f32,
    ) -> bool {
        axle.window_s += dt;
        match axle.window_start_mps {
            None => {
                axle.window_start_mps = Some(wheel_mps);
                axle.window_s = 0.0;
            }
            Some(start) if axle.window_s >= DECEL_WINDOW_S => {
                axle.decel_mps2 = (start - wheel_mps) / axle.window_s;
                axle.window_start_mps = Some(wheel_mps);
                axle.window_s = 0.0;
            }
            Some(_) => {}
        }
        let wheel_decel = axle.decel_mps2;
        if !braking || speed_mps < p.min_speed_mps {
            axle.active = false;
            axle.scale = 1.0;
            return false;
        }
        let slip = ((speed_mps - wheel_mps) / speed_mps).max(0.0);
        // Deceleration beyond the body's counts only once the wheel really slips: while braking
        // builds up, the wheel legitimately runs ahead of the body into its ~1–2 % working slip,
        // and a brake onset must not read as low adhesion (regression: every braking event lost
        // its first second of regen to a false detection).
        let slipping = slip > p.slip_on || (slip > 0.5 * p.slip_off && wheel_decel - body_decel > p.excess_decel_mps2);
        if slipping {
            axle.active = true;
            axle.scale = (axle.scale - p.release_per_s * dt).max(0.0);
        } else if axle.active && slip < p.slip_off {
            axle.scale = (axle.scale + p.reapply_per_s * dt).min(1.0);
            if axle.scale >= 1.0 {
                axle.active = false;
            }
        }
        slipping
    }
}
