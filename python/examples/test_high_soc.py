"""SOC raised to 0.95 in the middle of regen braking: the BMS's charge limit falls, and the
controller must follow it within the time the contract allows.

The limit reaches the controller in PlantBms, every 10 ms, and the controller's current loop
then brings the armature current down; this test allows 30 ms for both and, from then on, no
charge current above the limit.
"""

import regen_hil

STOP = {
    "name": "soc_jump_mid_braking",
    "driver": {"braking": {"initial_speed_kph": 60, "z": 0.3, "cruise_s": 1.0}},
    "initial": {"soc": 0.6},
    "run": {"duration_s": 8},
    # The bench's own hardware limit allows 20 ms over the charge limit, for a limit that moves
    # with the pack; a step of 0.35 in SOC at once is harsher, and this test's tolerance is 30 ms.
    "expect": [
        {"name": "charge limit followed within 30 ms of the SOC step", "metric": "charge_limit_exceeded_s", "max": 0.03},
        {"name": "DC link back within its limit within 30 ms", "metric": "overvoltage_s", "max": 0.03},
    ],
}

TOLERANCE_S = 0.03


def test_charge_current_respects_the_bms_limit_after_soc_jumps_to_095(bench):
    b = bench(STOP)
    assert b.run_until({"signal": "armature_current_a", "below": -100, "for_ms": 20}, timeout_s=5), "regen braking"
    before = b.latest
    b.inject(event={"soc": 0.95})
    result = b.finish()
    result.assert_passed()

    s = result.signals
    t_jump = result.triggers[0]["t_s"]
    charge_a = -s["pack_current_a"]
    limit_a = s["max_charge_current_a"]
    assert limit_a[s["t_s"] > t_jump + 0.015].max() < before["max_charge_current_a"] / 2, "the BMS limit fell"
    settled = s["t_s"] >= t_jump + TOLERANCE_S
    over = charge_a[settled] - limit_a[settled]
    assert over.max() <= 0.5, f"charge current {over.max():.2f} A over the BMS limit after {TOLERANCE_S * 1000:.0f} ms"
    assert result.metrics["soc.end"] > 0.95, "regen went on charging the pack, within its limit"
