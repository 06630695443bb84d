//! The current loop: a PID on the boost duty with conditional-integration anti-windup.
//!
//! The paper's PID "adjusts the PWM duty to hold the brake current"; the duty feeds the boost
//! converter whose steady state, i = (E − D'·V) / R', gives a feed-forward duty for a commanded
//! current. The PID corrects what the feed-forward gets wrong (resistances, EMF estimate, the
//! pack's voltage rise). While the output is saturated the integrator only moves towards
//! un-saturating, so a long saturation (too little EMF at low speed) leaves no windup behind.

/// Gains and limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains {
    /// Proportional gain, output per unit error.
    pub kp: f32,
    /// Integral gain, output per unit error-second.
    pub ki: f32,
    /// Derivative gain, output per unit error-per-second (on the measurement).
    pub kd: f32,
    /// Output lower limit.
    pub out_min: f32,
    /// Output upper limit.
    pub out_max: f32,
}

/// PID state.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pid {
    integral: f32,
    last_measurement: Option<f32>,
}

impl Pid {
    /// Clears the state (e.g. when regen stops).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// One update: `feed_forward` + PID(setpoint − measurement), clamped to the limits.
    pub fn update(&mut self, g: &PidGains, setpoint: f32, measurement: f32, feed_forward: f32, dt: f32) -> f32 {
        let err = setpoint - measurement;
        let deriv = match self.last_measurement {
            Some(last) if dt > 0.0 => -(measurement - last) / dt,
            _ => 0.0,
        };
        self.last_measurement = Some(measurement);
        let unsat = feed_forward + g.kp * err + g.ki * (self.integral + err * dt) + g.kd * deriv;
        let out = unsat.clamp(g.out_min, g.out_max);
        // Integrate only if that does not push further into saturation.
        let pushing_up = unsat > g.out_max && err > 0.0;
        let pushing_down = unsat < g.out_min && err < 0.0;
        if !(pushing_up || pushing_down) {
            self.integral += err * dt;
        }
        if out.is_finite() { out } else { g.out_min }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// First-order current model: τ·di/dt = K·u − i (K = 1000 A per unit duty, τ = 3 ms, like the
    /// boost stage at 74 V with R' ≈ 0.07 Ω and 2L = 200 µH).
    fn plant(i: f32, u: f32, dt: f32) -> f32 {
        i + dt / 0.003 * (1000.0 * u - i)
    }

    const G: PidGains = PidGains { kp: 3e-4, ki: 0.1, kd: 0.0, out_min: 0.0, out_max: 0.95 };

    #[test]
    fn tracks_a_current_step_within_100_ms_without_overshoot_beyond_5_percent() {
        let mut pid = Pid::default();
        let (mut i, dt) = (0.0f32, 1e-3f32);
        let mut settled_at = None;
        let mut peak = 0.0f32;
        for k in 0..1000 {
            let u = pid.update(&G, 200.0, i, 0.0, dt);
            i = plant(i, u, dt);
            peak = peak.max(i);
            if (i - 200.0).abs() > 4.0 {
                settled_at = None;
            } else if settled_at.is_none() {
                settled_at = Some(k);
            }
        }
        let t = settled_at.expect("settles") as f32 * dt;
        assert!(t < 0.1, "settling time to ±2 %: {t} s");
        assert!(peak < 210.0, "overshoot: peak {peak} A");
    }

    #[test]
    fn no_windup_after_a_long_saturation() {
        let mut pid = Pid::default();
        let (mut i, dt) = (0.0f32, 1e-3f32);
        // Ask for far more than the plant can give (950 A at full duty) for 5 s.
        for _ in 0..5000 {
            let u = pid.update(&G, 5000.0, i, 0.0, dt);
            i = plant(i, u, dt);
        }
        assert!((i - 950.0).abs() < 1.0);
        // Then a reachable setpoint: the output must leave saturation at once, not after
        // unwinding 5 s of integrated error.
        let u = pid.update(&G, 100.0, i, 0.0, dt);
        assert!(u < 0.95, "output still saturated: {u}");
        for _ in 0..200 {
            let u = pid.update(&G, 100.0, i, 0.0, dt);
            i = plant(i, u, dt);
        }
        assert!((i - 100.0).abs() < 5.0, "recovered to {i} A within 0.2 s");
    }

    #[test]
    fn feed_forward_alone_holds_a_well_modelled_plant() {
        let mut pid = Pid::default();
        let mut i = 0.0f32;
        for _ in 0..100 {
            let u = pid.update(&G, 300.0, i, 0.3, 1e-3);
            i = plant(i, u, 1e-3);
        }
        assert!((i - 300.0).abs() < 1.0);
    }
}
