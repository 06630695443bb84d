"""EcuFast lost while the controller blends regen and friction braking: the plant must take its
safe state within the contract's timeout.

The fault starts on the controller's own state, decoded from EcuStatus (a trigger: the window
opens at the first step the controller reports Blended).
"""

import numpy as np

import regen_hil

STOP = {
    "name": "ecufast_lost_in_blended",
    "driver": {"braking": {"initial_speed_kph": 60, "z": 0.3, "cruise_s": 1.0}},
    "run": {"duration_s": 6},
    # The plant's safe state is what this test expects, not a failure.
    "expect": [{"name": "the plant took its safe state", "metric": "plant_safe_state", "min": 1}],
}


def test_plant_safe_state_within_the_contract_after_ecufast_is_lost_in_blended(bench):
    b = bench(STOP)
    b.inject(fault={"kind": "drop", "message": "EcuFast", "probability": 1.0, "when": {"controller_state": "Blended"}})
    result = b.finish()
    result.assert_passed()

    (opened,) = result.triggers
    assert opened["what"] == "fault (injected) drop EcuFast opens" and opened["why"] == "controller in Blended"
    s = result.signals
    safe = (s["plant_safe_state"] > 0.5) & (s["t_s"] >= opened["t_s"])
    assert safe.any(), "the plant never took its safe state"
    t_safe = float(s["t_s"][np.argmax(safe)])
    # signals.csv is sampled every 10 ms: the state is seen up to a sample late.
    budget_s = regen_hil.command_timeout_ms() / 1000 + 0.001 + 0.01
    assert t_safe - opened["t_s"] <= budget_s, f"safe state {1000 * (t_safe - opened['t_s']):.0f} ms after EcuFast stopped"
    assert s["controller_state"][s["t_s"] < opened["t_s"]].max() >= 4, "the controller was blending before"
