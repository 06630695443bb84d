"""The regen-braking HIL bench from Python.

``regen_hil`` is the bench's Rust core (the scenario loader, the planner, the executor and the
evidence writer that ``hilbench run`` uses), built with PyO3. Everything a scenario file can say
is reachable from here (load it, parse its text, or build it from a dict), and a run made here
leaves the same evidence folder and verdicts as ``hilbench run`` with the same options.

Two ways to run:

* :func:`run` runs a scenario to its end and returns a :class:`Result`.
* :class:`Bench` opens a run and lets Python drive it: ``step(n)``, ``run_until(...)``, read
  the latest signals and counters, ``inject`` events and faults, and ``finish()``.

In lockstep a :class:`Bench` waits between the chunks Python asks for, so a stepped run computes
exactly what an unstepped one does. In real time the run never waits on Python: it runs on its
own thread, only ever tries the lock it shares with Python, and never takes the GIL.

Errors are exceptions: :class:`ScenarioError` for a scenario, an injection or a trigger that does
not load (every problem with its line and field, as the CLI prints them), :class:`RunError` for a
run that cannot be planned or started.
"""

from __future__ import annotations

import json
import math
import os
import types
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Union

from . import _native
from ._native import Error, RunError, Scenario, ScenarioError, columns, command_timeout_ms, shipped_scenarios

__all__ = [
    "Bench",
    "Error",
    "Result",
    "RunError",
    "Scenario",
    "ScenarioError",
    "columns",
    "command_timeout_ms",
    "from_dict",
    "load",
    "parse",
    "run",
    "shipped_scenarios",
    "to_toml",
]

__version__ = _native.VERSION

PathLike = Union[str, "os.PathLike[str]"]


def load(path: PathLike) -> Scenario:
    """What ``hilbench run PATH`` runs: the file if it exists, else the shipped scenario of that
    name (``"ece15"``)."""
    return Scenario.resolve(os.fspath(path))


def parse(text: str, file: str = "scenario.toml", dir: PathLike = ".") -> Scenario:
    """Validates scenario text; ``file`` names it in errors, ``dir`` resolves relative paths."""
    return Scenario.parse(text, file, os.fspath(dir))


def from_dict(scenario: Mapping[str, Any], file: str = "scenario.toml", dir: PathLike = ".") -> Scenario:
    """A scenario from a dict shaped like its TOML file (``{"driver": {...}, "event": [...]}``).

    The dict is written as TOML and loaded like a file, so it is checked by the same rules, and
    its errors name the fields; their lines are those of :func:`to_toml`'s text."""
    return parse(to_toml(scenario), file, dir)


# --- TOML from dicts --------------------------------------------------------------------------

def _key(k: str) -> str:
    if k and all(c.isalnum() or c in "_-" for c in k) and k.isascii():
        return k
    return json.dumps(k, ensure_ascii=False)


def _value(v: Any, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(int(v))
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ScenarioError(f"{where}: {v} is not a number a scenario can hold (expected a finite number)")
        return repr(float(v))
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, os.PathLike):
        return _string(os.fspath(v))
    if isinstance(v, Mapping):
        items = [f"{_key(k)} = {_value(x, f'{where}.{k}')}" for k, x in v.items() if x is not None]
        return "{ " + ", ".join(items) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x, f"{where}[{i}]") for i, x in enumerate(v)) + "]"
    if hasattr(v, "tolist"):  # numpy scalars and arrays
        return _value(v.tolist(), where)
    raise ScenarioError(f"{where}: a {type(v).__name__} cannot go into a scenario")


def _string(s: str) -> str:
    # JSON's escapes are TOML's, but for DEL, which TOML's basic strings do not take raw.
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def to_toml(table: Mapping[str, Any]) -> str:
    """TOML text for a dict: plain values, then sub-tables as ``[name]``, lists of dicts as
    ``[[name]]`` (what scenario files use)."""
    lines: List[str] = []

    def emit(t: Mapping[str, Any], prefix: str) -> None:
        subs = []
        for k, v in t.items():
            if not isinstance(k, str):
                raise ScenarioError(f"{prefix or 'scenario'}: key {k!r} is not a string")
            if v is None:  # not set: the default
                continue
            if isinstance(v, Mapping) and not (prefix and _inline(v)):
                subs.append(("table", k, v))
            elif isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v):
                subs.append(("array", k, v))
            else:
                lines.append(f"{_key(k)} = {_value(v, prefix + k)}")
        for kind, k, v in subs:
            name = f"{prefix}{_key(k)}"
            if kind == "table":
                lines.append(f"\n[{name}]")
                emit(v, name + ".")
            else:
                for item in v:
                    lines.append(f"\n[[{name}]]")
                    emit(item, name + ".")

    emit(table, "")
    return "\n".join(lines).lstrip("\n") + "\n"


def _inline(v: Mapping[str, Any]) -> bool:
    # Inside a table, a small dict of plain values reads best inline (`when = { ... }`).
    return all(not isinstance(x, (Mapping, list, tuple)) for x in v.values())


# --- results ----------------------------------------------------------------------------------

class Result:
    """What a finished run left: the summary as ``summary.json`` has it, the exit code, the
    verdicts, the signals and the evidence folder."""

    def __init__(self, done: "_native.Done") -> None:
        self._done = done
        self.summary: Dict[str, Any] = json.loads(done.summary_json)
        #: 0 completed and every verdict held, 1 a verdict failed, 2 it did not complete or its
        #: evidence could not be written, 130 SIGINT (as ``hilbench run`` exits).
        self.code: int = done.code
        #: The evidence folder (``None``: not recorded).
        self.out: Optional[Path] = Path(done.out) if done.out is not None else None
        #: Why the evidence could not be written, if it could not.
        self.write_error: Optional[str] = done.write_error

    @property
    def passed(self) -> bool:
        """Completed, every verdict held and the evidence written."""
        return self.code == 0

    @property
    def status(self) -> str:
        """completed, aborted, interrupted or output_failed."""
        return self.summary["status"]

    @property
    def verdicts(self) -> List[Dict[str, Any]]:
        """Every verdict: name, pass, measured, min, max, detail, source."""
        return self.summary["expectations"]

    @property
    def failed(self) -> List[Dict[str, Any]]:
        """The verdicts that did not hold."""
        return [v for v in self.verdicts if not v["pass"]]

    @property
    def metrics(self) -> Dict[str, Optional[float]]:
        """The run's metrics by name, as in ``summary.json``."""
        return self.summary.get("metrics") or {}

    @property
    def triggers(self) -> List[Dict[str, Any]]:
        """Triggers that fired and injections applied: t_s, what, why."""
        return self.summary.get("triggers", [])

    @property
    def signals(self) -> Dict[str, "Any"]:
        """``signals.csv``'s columns as numpy float64 arrays (moved, not copied row by row)."""
        return self._done.signals()

    def problems(self) -> List[str]:
        """Why the run did not pass, a line each, with the numbers."""
        lines = []
        if self.status != "completed":
            lines.append(f"the run did not complete ({self.status}): {self.summary.get('reason')}")
        if self.write_error:
            lines.append(f"its evidence could not be written: {self.write_error}")
        lines += [f"fail {v['name']}: {v['detail']}" for v in self.failed]
        return lines

    def assert_passed(self) -> None:
        """Raises AssertionError listing every failed verdict with its numbers."""
        if not self.passed:
            where = f" (evidence in {self.out})" if self.out else ""
            raise AssertionError(f"{self.summary['scenario']['name']}: exit {self.code}{where}\n  " + "\n  ".join(self.problems()))

    def __repr__(self) -> str:
        return f"Result({self.summary['scenario']['name']!r}, {self.status}, exit {self.code}, out={str(self.out) if self.out else None!r})"


def _options(
    mode: str = "lockstep",
    bus: str = "virtual",
    controller: str = "builtin",
    strategy: Optional[str] = None,
    rate_hz: Optional[float] = None,
    seed: Optional[int] = None,
    out: Optional[PathLike] = None,
    record: bool = True,
    frames: bool = True,
    bitrate_bps: Optional[int] = None,
    step_timeout_s: Optional[float] = None,
    log_epoch_s: Optional[float] = None,
    signals: bool = True,
) -> types.SimpleNamespace:
    if controller not in ("builtin", "external"):
        raise RunError(f"controller {controller!r}: expected builtin or external")
    return types.SimpleNamespace(
        mode=mode,
        bus=bus,
        external=controller == "external",
        strategy=strategy,
        rate_hz=None if rate_hz is None else float(rate_hz),
        seed=seed,
        out=None if out is None else os.fspath(out),
        record=record,
        frames=frames,
        bitrate_bps=bitrate_bps,
        step_timeout_s=step_timeout_s,
        log_epoch_s=log_epoch_s,
        signals=signals,
    )


def _scenario(s: Union[Scenario, PathLike, Mapping[str, Any]]) -> Scenario:
    if isinstance(s, Scenario):
        return s
    if isinstance(s, Mapping):
        return from_dict(s)
    return load(s)


def run(scenario: Union[Scenario, PathLike, Mapping[str, Any]], **options: Any) -> Result:
    """Runs a scenario to its end, as ``hilbench run`` does, and returns its :class:`Result`.

    Options, as ``hilbench run``'s: ``mode`` ("lockstep" or "realtime"), ``bus`` ("virtual",
    "socketcan:IFACE", "slcan:tcp:HOST:PORT"), ``controller`` ("builtin" or "external"),
    ``strategy``, ``rate_hz``, ``seed``, ``out`` (default ``out/NAME``), ``record`` (False: no
    evidence folder, the summary and signals in memory only), ``frames`` (False: no frames.log),
    ``bitrate_bps``, ``step_timeout_s``, ``log_epoch_s``, ``signals`` (False: keep no signals in
    memory, for day-long runs; signals.csv is still written). The GIL is released while it runs,
    and a Ctrl-C stops the run between two steps (its evidence says interrupted) and is raised."""
    return Result(_native.run(_scenario(scenario), _options(**options)))


Condition = Union[Mapping[str, Any], Callable[[Dict[str, float]], bool]]


class Bench:
    """A run under way, driven from Python; a context manager that finishes the run on exit
    (and stops it, not completed, if the block raised).

    ``Bench(scenario, **options)`` takes :func:`run`'s options; it returns once the run has
    reached its first step (with an external controller: once the board has joined its
    session), and raises :class:`RunError` if the run cannot start."""

    def __init__(self, scenario: Union[Scenario, PathLike, Mapping[str, Any]], **options: Any) -> None:
        self._scenario = _scenario(scenario)
        self._native = _native.Bench(self._scenario, _options(**options))
        self._columns = columns()
        self._result: Optional[Result] = None

    @property
    def scenario(self) -> Scenario:
        return self._scenario

    @property
    def steps_done(self) -> int:
        """Steps completed."""
        return self._native.steps_done

    @property
    def steps_total(self) -> int:
        """Steps the scenario lasts."""
        return self._native.steps_total

    @property
    def t_s(self) -> float:
        """Simulated time reached, s."""
        return self._native.steps_done * self._native.dt_s

    @property
    def finished(self) -> bool:
        """The run has ended (its last step, a stop, or a failure)."""
        return self._native.finished

    def step(self, n: int = 1) -> int:
        """Runs ``n`` more steps (lockstep) or waits for ``n`` to pass (real time); returns the
        steps completed (fewer than asked at the end of the run)."""
        if n < 0:
            raise ValueError(f"step({n}): expected a number of steps ≥ 0")
        return self._native.step(n)

    def run_until(self, condition: Condition, timeout_s: float, every: int = 1) -> bool:
        """Runs until ``condition`` holds, for at most ``timeout_s`` of simulated time; True if it
        held, False on the timeout or at the run's end.

        ``condition`` is either a trigger, as a scenario's ``when`` says it
        (``{"signal": "speed_kph", "below": 30, "for_ms": 20}``, ``{"controller_state":
        "Blended"}``): judged in Rust at every step, the run stops at the step it fires; or a
        callable given :attr:`latest` every ``every`` steps (in real time: as often as Python
        wakes, so a state shorter than that can be missed)."""
        if not (timeout_s >= 0 and math.isfinite(timeout_s)):
            raise ValueError(f"run_until: timeout_s {timeout_s}: expected a finite number of seconds ≥ 0")
        steps = round(timeout_s / self._native.dt_s)
        if isinstance(condition, Mapping):
            _, fired = self._native.run_until_trigger(_table(condition), steps)
            return fired
        if not callable(condition):
            raise TypeError("run_until: expected a trigger dict or a callable")
        if every < 1:
            raise ValueError(f"run_until: every = {every}: expected at least 1 step")
        end = self.steps_done + steps
        while True:
            latest = self.latest
            if latest is not None and condition(latest):
                return True
            if self.steps_done >= end or self.finished:
                return False
            before = self.steps_done
            self.step(min(every, end - before))
            if self.steps_done == before and self.finished:
                return False

    @property
    def latest(self) -> Optional[Dict[str, float]]:
        """The latest step's signals by ``signals.csv`` column name (``None`` before the first)."""
        got = self._native.latest()
        return None if got is None else dict(zip(self._columns, got[0]))

    @property
    def counters(self) -> Optional[Dict[str, Any]]:
        """Both supervisors' counters and the injector's after the latest step: plant_rx,
        controller_rx, injected, late_commands, overruns, latency_us."""
        got = self._native.latest()
        return None if got is None else json.loads(got[1])

    def inject(self, event: Optional[Mapping[str, Any]] = None, fault: Optional[Mapping[str, Any]] = None, toml: Optional[str] = None) -> None:
        """Injects a plant event and/or a bus fault, written as a scenario's ``[[event]]`` or
        ``[[fault]]`` (``event={"soc": 0.95}``, ``fault={"kind": "drop", "message": "EcuFast",
        "probability": 1.0, "for_s": 0.5}``), or ``toml`` holding such tables. They act at the
        next step, or when their ``when`` fires; a fault's ``for_s`` is its window's length. The
        evidence records them (``summary.json``'s ``triggers``)."""
        parts = []
        if event is not None:
            parts.append({"event": [dict(event)]})
        if fault is not None:
            parts.append({"fault": [dict(fault)]})
        text = "".join(to_toml(p) for p in parts) + (toml or "")
        self._native.inject(text)

    def clear_faults(self) -> None:
        """Closes every open fault window at the next step."""
        self._native.clear_faults()

    def finish(self, stop: bool = False) -> Result:
        """Runs to the end (``stop``: ends the run now, as SIGTERM would: not completed, exit 2)
        and returns the :class:`Result`; the evidence is complete by then. A second call returns
        the same result."""
        if self._result is None:
            self._result = Result(self._native.finish(stop))
        return self._result

    def __enter__(self) -> "Bench":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        self.finish(stop=exc_type is not None)

    def __repr__(self) -> str:
        return f"Bench({self._scenario.name!r}, step {self.steps_done} of {self.steps_total})"


def _table(t: Mapping[str, Any]) -> str:
    return "\n".join(f"{_key(k)} = {_value(v, k)}" for k, v in t.items() if v is not None) + "\n"
