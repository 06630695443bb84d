"""The pytest plugin: one test per shipped scenario, each with its evidence folder, and a failed
verdict as an assertion message with its numbers."""

from pathlib import Path

import pytest

import regen_hil


def test_every_shipped_scenario_passes(shipped_scenario, run_scenario, evidence_dir):
    result = run_scenario(shipped_scenario, frames=False)
    result.assert_passed()
    assert result.out == evidence_dir and (evidence_dir / "summary.json").exists()


def test_a_failed_verdict_fails_with_its_numbers(run_scenario):
    scn = regen_hil.from_dict(
        {
            "name": "fails",
            "driver": {"braking": {"initial_speed_kph": 60, "z": 0.3}},
            "expect": [{"name": "an impossible stop", "metric": "stopping_distance_m", "max": 1.0}],
        }
    )
    result = run_scenario(scn)
    assert result.code == 1 and not result.passed
    with pytest.raises(AssertionError) as e:
        result.assert_passed()
    msg = str(e.value)
    assert "fail an impossible stop: stopping_distance_m = " in msg and "(max 1)" in msg, msg
    assert "exit 1" in msg and str(result.out) in msg
