"""pytest plugin for the regen-braking HIL bench (registered as ``regen_hil`` by the package's
entry point, so installing the package is enough).

Fixtures:

* ``bench``: a factory, ``bench(scenario, **options)``, that opens a :class:`regen_hil.Bench`
  writing its evidence into this test's folder, and finishes it after the test (stopped, not
  completed, if the test did not finish it itself).
* ``run_scenario``: a factory, ``run_scenario(scenario, **options)``, that runs a scenario to its
  end into this test's folder and returns its :class:`regen_hil.Result`.
* ``evidence_dir``: this test's evidence folder, kept after the run:
  ``--regen-hil-out`` (default ``out/pytest``) / the test's name.
* ``shipped_scenario``: parametrises a test over every scenario file in ``--regen-hil-scenarios``
  (default ``scenarios``; the shipped ones if that folder does not exist): one test each.

A failed verdict fails the test with every failed verdict and its numbers (``Result.assert_passed``),
and each test's evidence folder is recorded as a property, so ``pytest --junitxml`` carries it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Callable, Iterator, List

import pytest

import regen_hil


def pytest_addoption(parser: pytest.Parser) -> None:
    g = parser.getgroup("regen_hil", "regen-braking HIL bench")
    g.addoption("--regen-hil-out", default="out/pytest", help="where each test's evidence folder goes (default: out/pytest)")
    g.addoption(
        "--regen-hil-scenarios",
        default="scenarios",
        help="the folder whose scenario files shipped_scenario runs (default: scenarios; the shipped ones if it does not exist)",
    )
    g.addoption("--regen-hil-mode", default=None, help="run shipped_scenario tests in this mode (lockstep or realtime)")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "regen_hil: a test of the regen-braking HIL bench")


def _scenario_files(config: pytest.Config) -> List[Any]:
    folder = Path(config.getoption("--regen-hil-scenarios"))
    if folder.is_dir():
        return sorted(folder.glob("*.toml"))
    return list(regen_hil.shipped_scenarios())


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "shipped_scenario" in metafunc.fixturenames:
        files = _scenario_files(metafunc.config)
        ids = [Path(str(f)).stem for f in files]
        metafunc.parametrize("shipped_scenario", files, ids=ids, indirect=True)


@pytest.fixture
def shipped_scenario(request: pytest.FixtureRequest) -> regen_hil.Scenario:
    """One scenario of ``--regen-hil-scenarios`` (see the module's doc)."""
    return regen_hil.load(request.param)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._")[:120] or "test"


@pytest.fixture
def evidence_dir(request: pytest.FixtureRequest) -> Path:
    """This test's evidence folder (created by the run; kept after it). It is a property of the
    test's report (in ``--junitxml`` with ``junit_family = xunit1``) and printed in its captured
    output (shown with a failure)."""
    root = Path(request.config.getoption("--regen-hil-out"))
    d = root / _safe(request.node.nodeid.replace("::", "-").replace("/", "-"))
    request.node.user_properties.append(("regen_hil_evidence", str(d)))
    print(f"regen_hil evidence: {d}")
    return d


@pytest.fixture
def run_scenario(evidence_dir: Path, request: pytest.FixtureRequest) -> Callable[..., regen_hil.Result]:
    """``run_scenario(scenario, **options)``: runs to the end into this test's folder."""
    count = [0]
    mode = request.config.getoption("--regen-hil-mode")

    def go(scenario: Any, **options: Any) -> regen_hil.Result:
        count[0] += 1
        options.setdefault("out", evidence_dir if count[0] == 1 else evidence_dir / f"run{count[0]}")
        if mode:
            options.setdefault("mode", mode)
        return regen_hil.run(scenario, **options)

    return go


@pytest.fixture
def bench(evidence_dir: Path) -> Iterator[Callable[..., regen_hil.Bench]]:
    """``bench(scenario, **options)``: a :class:`regen_hil.Bench` writing into this test's folder,
    finished after the test."""
    opened: List[regen_hil.Bench] = []

    def open_bench(scenario: Any, **options: Any) -> regen_hil.Bench:
        options.setdefault("out", evidence_dir if not opened else evidence_dir / f"run{len(opened) + 1}")
        b = regen_hil.Bench(scenario, **options)
        opened.append(b)
        return b

    yield open_bench
    for b in opened:
        b.finish(stop=not b.finished)

