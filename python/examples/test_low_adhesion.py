"""Ice at the peak of regen braking: the wheels may lock briefly, never for long, and the car
stops.

Copy this: it finds the peak of regen braking in a dry reference run, then runs the same stop
with an ice patch that starts when regen braking reaches 95 % of that peak (a trigger, judged in
the bench at every step, so the patch comes at the same step every run).
"""

import numpy as np

import regen_hil

STOP = {
    "name": "ice_at_peak_regen",
    "driver": {"braking": {"initial_speed_kph": 60, "z": 0.3, "cruise_s": 1.0}},
    "run": {"duration_s": 12},
}


def test_slip_stays_bounded_after_ice_at_peak_regen(bench, run_scenario):
    dry = run_scenario(STOP)
    dry.assert_passed()
    peak_n = float(dry.signals["regen_force_n"].max())

    b = bench(STOP)
    b.inject(event={"when": {"signal": "regen_force_n", "above": 0.95 * peak_n}, "surface": "ice"})
    result = b.finish()

    result.assert_passed()  # the hardware limits and the contract hold on ice too
    (fired,) = result.triggers
    assert fired["what"] == "event (injected) applied"
    s = result.signals
    after = (s["t_s"] > fired["t_s"]) & (s["speed_kph"] > 7.2)  # slip is judged above 2 m/s
    assert after.any(), "the ice came after the car had slowed below 2 m/s: nothing to judge"
    assert s["surface_mu"][after].max() < 0.2, "the ice patch is in the signals"
    # Bounded: no wheel locked for more than 0.3 s in a row, and 90 % of the time on ice both
    # wheels within 0.3 of slip.
    assert result.metrics["max_front_lock_s"] <= 0.3
    assert result.metrics["max_rear_lock_s"] <= 0.3
    for wheel in ("front_slip", "rear_slip"):
        p90 = float(np.percentile(np.abs(s[wheel][after]), 90))
        assert p90 <= 0.3, f"{wheel}: 90th percentile |slip| {p90:.3f} on ice"
    assert result.metrics["speed_end_kph"] < 0.5, "the car stops on ice"
