"""atdrive: automatic-transmission driveline simulation, from Python.

The package is a thin layer over the C library (libatdrive) through its extension module
``atdrive._atdrive``: the scenarios are the library's, read and validated by the library's
code, and the runs are the library's runs, bit for bit those of ``atdrive run``.

    >>> import atdrive
    >>> s = atdrive.load("scenarios/fig07_accel_lockup.cfg")
    >>> s.set("vehicle.mass_kg", 1600.0)
    >>> r = s.run()
    >>> r.rows["vehicle_speed_m_s"][-1]
    >>> r.frame()                       # a pandas DataFrame, columns as in the CSV header

See docs/python.md.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _atdrive

__all__ = [
    "Error", "ParseError", "UnknownKeyError", "TypeError_", "MissingError", "RangeError",
    "InvalidError", "SolverError", "ModelError", "Interrupted", "IOError_",
    "Scenario", "Result", "Event", "Cycle", "CycleResult", "BatchResult", "FixedStepper",
    "load", "converter_map", "batch", "cycle", "cycles_dir", "scenarios_dir",
    "library_version", "MODE_COLUMNS", "to_config",
]

library_version: str = _atdrive.library_version

#: The discrete-state columns whose changes make a run's event list (as `atdrive run` logs).
MODE_COLUMNS = ("stator_held", "flow_mode", "lockup_state", "turbine_held", "gear",
                "selector", "fuel_cut")

# ---- errors ----------------------------------------------------------------------------------

# The library's messages are text on its context (atd_ctx_message); it has no structured form
# of file, line, key, value and range. They are parsed from the message, which has one shape
# throughout the readers: "FILE:LINE: KEY = VALUE: ...; allowed RANGE".
_LOC = re.compile(r"^(?P<file>[^:\n]+?):(?P<line>\d+): (?P<rest>.*)$", re.S)
_FILE = re.compile(r"^(?P<file>[^:\s\n]+\.(?:cfg|csv|txt)|<dict>[^:]*): (?P<rest>.*)$", re.S)
_KEY = re.compile(r"^(?:variant \d+: )?(?P<key>[A-Za-z_][\w.]*(?:\[\d+\])?(?:\.[\w]+)*) = "
                  r"(?P<value>[^:;]+?)(?::|;| \()")
_RANGE = re.compile(r"allowed (?:range )?(?P<range>[\[(][^\]\)]*[\])](?: ?[^\s;,]+)?)")
_UNKNOWN = re.compile(r"unknown (?:key|parameter) '(?P<key>[^']+)'")


class Error(Exception):
    """A failure of the library: its status and its message (the text `atdrive` prints after
    "atdrive: "). Attributes parsed from the message where it names them: file, line, key,
    value, range (None otherwise); status (the library's code, negative), status_name
    ("ATD_ERR_RANGE"); rows: the rows a failed run delivered before it stopped (or None)."""

    def __init__(self, message: str, status: int = -9, rows: Optional[np.ndarray] = None):
        super().__init__(message)
        self.message = message
        self.status = status
        self.status_name = _atdrive.status_name(status)[0]
        self.rows = rows
        self.file: Optional[str] = None
        self.line: Optional[int] = None
        self.key: Optional[str] = None
        self.value: Optional[str] = None
        self.range: Optional[str] = None
        rest = message
        m = _LOC.match(message)
        if m:
            self.file, self.line, rest = m.group("file"), int(m.group("line")), m.group("rest")
        else:
            m = _FILE.match(message)
            if m:
                self.file, rest = m.group("file"), m.group("rest")
        m = _KEY.match(rest)
        if m:
            self.key, self.value = m.group("key"), m.group("value").strip()
        else:
            m = _UNKNOWN.search(rest)
            if m:
                self.key = m.group("key")
        m = _RANGE.search(rest)
        if m:
            self.range = m.group("range")

    def __str__(self) -> str:
        return self.message


class IOError_(Error):
    """A file cannot be read or written (ATD_ERR_IO)."""


class ParseError(Error):
    """Syntax error in an input file (ATD_ERR_PARSE)."""


class UnknownKeyError(Error, KeyError):
    """Unknown key or parameter name (ATD_ERR_UNKNOWN_KEY); the message has a "did you mean"."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self.message


class TypeError_(Error):
    """A value of the wrong type (ATD_ERR_TYPE)."""


class MissingError(Error):
    """A required value is missing (ATD_ERR_MISSING)."""


class RangeError(Error, ValueError):
    """A value out of its allowed range, or not finite (ATD_ERR_RANGE, ATD_ERR_NONFINITE)."""


class InvalidError(Error, ValueError):
    """An invalid argument or scenario rule broken (ATD_ERR_INVALID)."""


class SolverError(Error):
    """The ODE solver failed, or too many events at one instant (ATD_ERR_SOLVER, _EVENTS)."""


class ModelError(Error):
    """Model evaluation failed or no steady state (ATD_ERR_MODEL, _NO_STEADY_STATE)."""


class Interrupted(Error, KeyboardInterrupt):
    """A run stopped by Ctrl-C (SIGINT) or its cancel flag (ATD_ERR_INTERRUPTED). A
    KeyboardInterrupt too; .rows holds the rows delivered before the stop."""


_BY_STATUS = {-1: Error, -2: IOError_, -3: ParseError, -4: UnknownKeyError, -5: TypeError_,
              -6: MissingError, -7: RangeError, -8: RangeError, -9: InvalidError,
              -10: SolverError, -11: ModelError, -12: ModelError, -14: Interrupted,
              -15: SolverError}


def _error(status: int, message: str, rows: Optional[np.ndarray] = None) -> Error:
    return _BY_STATUS.get(status, Error)(message, status, rows)


def _call(fn, *args, **kw):
    """Calls into the extension, turning its LibError into the Error subclass."""
    try:
        return fn(*args, **kw)
    except _atdrive.LibError as e:
        status, message = e.args
        raise _error(status, message) from None


# ---- scenarios from dictionaries -------------------------------------------------------------

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")


def _cfg_scalar(v: Any, real: bool = False) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return repr(float(v)) if real else str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if math.isnan(f) or math.isinf(f):
            # libconfig has no literal for these; the reader then reports the key's type.
            return '"%r"' % f
        return repr(f)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    raise TypeError("value %r of type %s has no form in a scenario file" % (v, type(v).__name__))


def _cfg_value(v: Any, indent: str) -> str:
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, Mapping):
        inner = indent + "  "
        lines = ["{"]
        for k, x in v.items():
            if not isinstance(k, str) or not _NAME.match(k):
                raise TypeError("key %r: a name of letters, digits, '_' and '-' is needed" % (k,))
            lines.append("%s%s = %s;" % (inner, k, _cfg_value(x, inner)))
        lines.append(indent + "}")
        return "\n".join(lines)
    if isinstance(v, (list, tuple)):
        if any(isinstance(x, (Mapping, list, tuple, np.ndarray)) for x in v):
            inner = indent + "  "
            return "(\n" + ",\n".join(inner + _cfg_value(x, inner) for x in v) + "\n" + indent + ")"
        # An array of numbers holds one type in libconfig: ints among reals are written as reals.
        real = any(isinstance(x, (float, np.floating)) for x in v)
        return "[" + ", ".join(_cfg_scalar(x, real) for x in v) + "]"
    return _cfg_scalar(v)


def to_config(d: Mapping[str, Any]) -> str:
    """The scenario-file text of a dictionary (the keys and units of docs/file-formats.md),
    one setting per line: what Scenario.from_dict hands to the library's reader."""
    lines = []
    for k, v in d.items():
        if not isinstance(k, str) or not _NAME.match(k):
            raise TypeError("key %r: a name of letters, digits, '_' and '-' is needed" % (k,))
        lines.append("%s = %s;" % (k, _cfg_value(v, "")))
    return "\n".join(lines) + "\n"


# ---- results ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Event:
    """A change of a discrete state between two consecutive rows: at time t [s], column
    changed from old to new (the lines of `atdrive run`'s event log, unfolded)."""
    t: float
    column: str
    old: float
    new: float


class Result:
    """The outcome of a run.

    rows: NumPy structured array, one record per output row (every output as float64 under
        its name with the unit suffix, as in the CSV header, and event_kind: 0 sample, 1
        before an event, 2 after it). The array owns the buffer the library wrote the rows
        into: nothing was copied.
    stats, audit: the solver counters and the energy audit (dicts).
    t_end_s, wall_s: time reached and the wall-clock time of the integration.
    """

    def __init__(self, rows: np.ndarray, info: Mapping[str, Any], outputs: Sequence[Tuple]):
        self.rows = rows
        self.stats: Dict[str, int] = info["stats"]
        self.audit: Dict[str, float] = info["audit"]
        self.t_end_s: float = info["t_end_s"]
        self.wall_s: float = info["wall_s"]
        self.outputs = list(outputs)
        self._events: Optional[List[Event]] = None
        #: A run with rows=False: the library's final row (first 64 outputs); else None.
        self.final_row: Optional[List[float]] = info.get("final_row")

    @property
    def columns(self) -> List[str]:
        """The output names (with unit suffixes), in row order, without event_kind."""
        return [n for n in self.rows.dtype.names if n != "event_kind"]

    @property
    def units(self) -> Dict[str, str]:
        return {o[0]: o[1] for o in self.outputs}

    @property
    def final(self) -> Dict[str, float]:
        """The last row as a dict (of a run with rows=False: the library's final row, the
        first 64 outputs)."""
        if len(self.rows) == 0:
            fr = getattr(self, "final_row", None)
            return dict(zip(self.columns, fr)) if fr is not None else {}
        last = self.rows[-1]
        return {n: float(last[n]) for n in self.columns}

    @property
    def events(self) -> List[Event]:
        """Changes of the discrete states (MODE_COLUMNS) between consecutive rows."""
        if self._events is None:
            ev: List[Event] = []
            t = self.rows["time_s"] if len(self.rows) else np.empty(0)
            for c in MODE_COLUMNS:
                if c not in self.rows.dtype.names or len(self.rows) < 2:
                    continue
                v = self.rows[c]
                for i in np.nonzero(v[1:] != v[:-1])[0]:
                    ev.append(Event(float(t[i + 1]), c, float(v[i]), float(v[i + 1])))
            ev.sort(key=lambda e: e.t)
            self._events = ev
        return self._events

    def frame(self, event_kind: bool = False):
        """The rows as a pandas DataFrame, the columns named as in the CSV header of
        `atdrive run` (unit-suffixed); event_kind adds the row kind."""
        import pandas as pd
        cols = self.columns + (["event_kind"] if event_kind else [])
        return pd.DataFrame({c: self.rows[c] for c in cols}, columns=cols)

    def __len__(self) -> int:
        return len(self.rows)

    def __repr__(self) -> str:
        return "<atdrive.Result %d rows x %d outputs, t_end %.6g s>" % (
            len(self.rows), len(self.columns), self.t_end_s)


class Scenario(_atdrive.Scenario):
    """A scenario: what to simulate, its inputs, the component parameters, solver settings.

    Scenario(kind="driveline"|"rig"): every default (the paper's car or converter rig);
    atdrive.load(path) / Scenario.load(path): a scenario file; Scenario.from_dict(d): a
    dictionary with the keys and units of the files. All three are validated by the library
    with its messages (atdrive.Error and subclasses).
    """

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> "Scenario":
        """Loads and validates a scenario file (atd_scenario_load)."""
        return _call(cls._load, os.fspath(path))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], base_dir: Union[str, os.PathLike, None] = None
                  ) -> "Scenario":
        """A scenario from a dictionary shaped as a scenario file (nested dicts for groups,
        lists for arrays; the file's keys with their units). The library's reader reads it
        (atd_scenario_load_text) with the same rules and messages as a file, the file being
        named "<dict>" in them (the line is that of to_config(d)). Parameter-file references
        resolve against base_dir (default: the working directory). Without a "name" the
        scenario is called "scenario" (a file's would be its stem)."""
        name = "<dict>" if base_dir is None else os.path.join(os.fspath(base_dir), "<dict>")
        if "name" not in d:
            # A file's name defaults to its stem; a dictionary has none.
            d = {"name": "scenario", **d}
        return _call(cls._from_text, name, to_config(d))

    def get(self, name: str) -> float:
        """A parameter by its name ("vehicle.mass_kg", "gearbox.ratios[1]"), in its unit."""
        return _call(super().get, name)

    def set(self, name: str, value: float) -> "Scenario":
        """Sets a parameter by its name, in its unit; range-checked (RangeError) and the name
        checked (UnknownKeyError with a "did you mean"). Returns the scenario."""
        _call(super().set, name, float(value))
        return self

    def load_params(self, path: Union[str, os.PathLike]) -> "Scenario":
        """Loads every component group of a parameter file over this scenario's values."""
        _call(super().load_params, os.fspath(path))
        return self

    def validate(self) -> None:
        """Checks every rule of the description (atd_scenario_validate)."""
        _call(super().validate)

    def copy(self) -> "Scenario":
        return _call(super().copy)

    def parameters(self) -> List[Tuple[str, str, str, float, float, float]]:
        """[(name, unit, description, min, max, value)] of every parameter settable by name."""
        return _call(self._parameters)

    def run(self, solver: Optional[str] = None, *, fixed_step: Optional[float] = None,
            fixed_events: Optional[str] = None, rtol: Optional[float] = None,
            atol: Optional[float] = None, max_step: Optional[float] = None,
            output_interval: Optional[float] = None, rows: bool = True) -> Result:
        """Runs the scenario (atd_run_scenario) with the GIL released and returns its Result.

        solver: "cvode" or "fixed" (None: the scenario's); fixed_step [s], fixed_events
        ("located" or "grid"), rtol, atol, max_step [s], output_interval [s] override the
        scenario's settings for this run only (as `atdrive run --fixed-step` etc.). rows=False
        keeps no rows (the result's final row comes from the library alone). Ctrl-C stops the
        run at the next step and raises Interrupted (a KeyboardInterrupt) with the rows so
        far; a failure raises the Error subclass of its status, with the rows so far."""
        status, message, arr, info, hit = _call(
            self._run, solver, fixed_step, fixed_events, rtol, atol, max_step,
            output_interval, rows)
        if status != 0:
            raise _error(status, message, arr)
        return Result(arr, info, self.outputs())

    def __repr__(self) -> str:
        return "<atdrive.Scenario %s (%s), %g s>" % (self.name, self.kind, self.duration_s)


def load(path: Union[str, os.PathLike]) -> Scenario:
    """Loads and validates a scenario file: atdrive.load("scenarios/fig04_rig_lockup.cfg")."""
    return Scenario.load(path)


# ---- converter map ---------------------------------------------------------------------------

def converter_map(scenario: Optional[Scenario] = None, *, params: Union[str, os.PathLike, None]
                  = None, pump_speed_rpm: float = 2000.0, sr_min: float = 0.0,
                  sr_max: float = 2.0, sr_step: float = 0.01) -> np.ndarray:
    """The converter's steady characteristic on the grid of `atdrive map` (same defaults and
    columns: speed_ratio, torque_ratio, capacity_factor_rad_s_sqrtNm, ..., NaN where undefined):
    of the scenario's converter, of a parameter file's converter group (params), or the
    default (Honda CR-V) converter. A structured array."""
    if params is not None:
        if scenario is not None:
            raise ValueError("converter_map: give a scenario or params, not both")
        scenario = Scenario("rig").load_params(params)
    return _call(_atdrive._converter_map, scenario, float(pump_speed_rpm), float(sr_min),
                 float(sr_max), float(sr_step))


# ---- batches ---------------------------------------------------------------------------------

@dataclass
class BatchResult:
    """One variant's outcome: status (0 or the library's code), message, the final row (a dict
    of at most the first 64 outputs), stats, audit, t_end_s, wall_s; error: the Error or None."""
    index: int
    variant: Dict[str, float]
    status: int
    message: str
    final: Dict[str, float]
    stats: Dict[str, int]
    audit: Dict[str, float]
    t_end_s: float
    wall_s: float

    @property
    def ok(self) -> bool:
        return self.status == 0

    @property
    def error(self) -> Optional[Error]:
        return None if self.status == 0 else _error(self.status, self.message)


def batch(scenario: Scenario, variants: Iterable[Mapping[str, float]], threads: int = 0,
          raise_on_error: bool = False) -> List[BatchResult]:
    """Runs variants of a scenario on all cores (atd_run_batch: OpenMP, the GIL released): each
    variant a dict of parameter names and values set on a copy of the scenario. Every name and
    range is checked before the batch starts (an Error at once); a variant that fails in its
    run keeps its status and message (raise_on_error raises the first). No rows are kept: the
    final row of each run. threads 0: one per core; 1: serial. Ctrl-C stops every run."""
    vs = [dict(v) for v in variants]
    statuses, messages, final, infos, hit = _call(_atdrive._batch, scenario, vs, int(threads))
    names = [n for n in final.dtype.names if n != "event_kind"]
    out = []
    for i, v in enumerate(vs):
        rec = final[i]
        out.append(BatchResult(i, v, statuses[i], messages[i],
                               {n: float(rec[n]) for n in names}, infos[i]["stats"],
                               infos[i]["audit"], infos[i]["t_end_s"], infos[i]["wall_s"]))
    if hit:
        raise Interrupted("batch interrupted", -14)
    if raise_on_error:
        for r in out:
            if r.status != 0:
                raise _error(r.status, "variant %d: %s" % (r.index, r.message))
    return out


# ---- cycles ----------------------------------------------------------------------------------

def _source_dir() -> Optional[str]:
    d = os.environ.get("ATD_SOURCE_DIR")
    if d:
        return d
    here = os.path.dirname(os.path.abspath(__file__))
    # The build tree (build/python/atdrive), the source tree (python/atdrive), an installed
    # prefix (lib/python3.X/dist-packages/atdrive beside share/atdrive).
    for cand in (os.path.join(here, "..", ".."), os.path.join(here, "..", "..", ".."),
                 os.path.join(here, "..", "..", "..", "..", "share", "atdrive")):
        if os.path.isdir(os.path.join(cand, "cycles")) and os.path.isdir(
                os.path.join(cand, "scenarios")):
            return os.path.normpath(cand)
    return None


def cycles_dir() -> Optional[str]:
    """The folder of the bundled drive cycles (cycles/ of the source tree, or
    ATD_SOURCE_DIR/cycles), or None."""
    d = _source_dir()
    return os.path.join(d, "cycles") if d else None


def scenarios_dir() -> Optional[str]:
    """The folder of the paper's scenario files, or None."""
    d = _source_dir()
    return os.path.join(d, "scenarios") if d else None


class CycleResult(Result):
    """A cycle run: the Result of the run plus the summary metrics of `atdrive cycle`:
    spans (the whole cycle first, then each phase: distance, fuel, L/100 km, mpg, CO2 and the
    trace quality, EPA band and SAE J2951), time_in_gear_s, time_locked_s, time_slipping_s,
    time_fuel_cut_s, shifts, lockups."""

    def __init__(self, rows: np.ndarray, info: Mapping[str, Any], outputs: Sequence[Tuple]):
        super().__init__(rows, info["run"], outputs)
        self.spans: List[Dict[str, Any]] = info["spans"]
        self.time_in_gear_s: List[float] = info["time_in_gear_s"]
        self.time_locked_s: float = info["time_locked_s"]
        self.time_slipping_s: float = info["time_slipping_s"]
        self.time_fuel_cut_s: float = info["time_fuel_cut_s"]
        self.shifts: int = info["shifts"]
        self.lockups: int = info["lockups"]
        self.fuel_density_kg_L: float = info["fuel_density_kg_L"]

    @property
    def summary(self) -> Dict[str, Any]:
        """The whole cycle's span (spans[0])."""
        return self.spans[0]


class Cycle(_atdrive.Cycle):
    """A drive cycle: Cycle.load(path) (atd_cycle_load: CSV with units, FASTSim, or speeds one
    second apart) or Cycle.from_arrays(name, t_s, v_m_s, grade=None); t_s, v_m_s, grade,
    phases, duration_s, speed(t), distance(t)."""

    @classmethod
    def load(cls, path: Union[str, os.PathLike]) -> "Cycle":
        return _call(cls._load, os.fspath(path))

    @classmethod
    def from_arrays(cls, name: str, t_s, v_m_s, grade=None) -> "Cycle":
        return _call(cls._from_arrays, name, t_s, v_m_s, grade)

    def run(self, scenario: Optional[Scenario] = None, *, output_interval: float = 0.1,
            solver: Optional[str] = None, fixed_step: Optional[float] = None,
            fixed_events: Optional[str] = None, rtol: Optional[float] = None,
            atol: Optional[float] = None, max_step: Optional[float] = None) -> CycleResult:
        """Drives the cycle with the driver model (atd_cycle_apply on a copy of scenario,
        default: the paper's car, then atd_cycle_run) and returns the rows with the summary
        metrics, as `atdrive cycle` (its default interval 0.1 s)."""
        base = scenario if scenario is not None else Scenario("driveline")
        status, message, arr, info, hit = _call(
            self._run, base, solver, fixed_step, fixed_events, rtol, atol, max_step,
            output_interval)
        if status != 0:
            raise _error(status, message, arr)
        return CycleResult(arr, info, info["outputs"])

    def __repr__(self) -> str:
        return "<atdrive.Cycle %s: %d points, %g s>" % (self.name, len(self.t_s),
                                                       self.duration_s)


def cycle(name_or_path: Union[str, os.PathLike], scenario: Optional[Scenario] = None,
          **kw) -> CycleResult:
    """Runs a bundled cycle by name ("udds", "hwfet", "us06", "wltc_3b", "nedc_kmh") or a cycle
    file, with the paper's car or the given scenario: Cycle.load(...).run(scenario, **kw)."""
    p = os.fspath(name_or_path)
    if not os.path.exists(p):
        d = cycles_dir()
        for ext in (".csv", ".txt"):
            if d and os.path.exists(os.path.join(d, p + ext)):
                p = os.path.join(d, p + ext)
                break
    return Cycle.load(p).run(scenario, **kw)


# ---- the fixed-step handle -------------------------------------------------------------------

class FixedStepper(_atdrive.FixedStepper):
    """The fixed-step real-time handle (atd_fixed_*) over the assembly of a scenario: a
    controller in the loop.

        st = atdrive.FixedStepper(s, step_s=1e-3)
        while st.time < st.t_end:
            y = st.output_dict()
            st.set_inputs(throttle_deg=..., brake_Nm=..., selector=1.0)
            st.step()
        rows = st.rows()

    The first set_inputs switches the model from the scenario's profiles to the host's inputs
    for good (atdrive/model.h); a change of a discrete input (the selector, a lock-up
    command) starts a new segment at the current time, whose initial event iteration is the
    model's event update (a row at that instant again)."""

    def __init__(self, scenario: Scenario, step_s: Optional[float] = None,
                 t_end: Optional[float] = None, output_interval_s: Optional[float] = None,
                 rows: bool = True):
        pass  # everything is done by the extension's constructor

    def __new__(cls, scenario: Scenario, step_s: Optional[float] = None,
                t_end: Optional[float] = None, output_interval_s: Optional[float] = None,
                rows: bool = True):
        self = _call(_atdrive.FixedStepper.__new__, cls, scenario, step_s, t_end,
                     output_interval_s, rows)
        self._names = [v[0] for v in self.input_vars]
        return self

    @property
    def input_names(self) -> List[str]:
        return list(self._names)

    @property
    def output_names(self) -> List[str]:
        return [v[0] for v in self.output_vars]

    def step(self, n: int = 1) -> float:
        """Advances n grid steps (not beyond t_end); returns the time reached."""
        return _call(super().step, int(n))

    def set_inputs(self, values: Union[Sequence[float], Mapping[str, float], None] = None,
                   **named: float) -> bool:
        """Sets the inputs: a sequence of all of them, or by name (the others keep their last
        values; before the first call those the scenario's profiles give at the start). True when a
        discrete input changed (a new segment started)."""
        u = self.inputs
        if values is not None:
            if isinstance(values, Mapping):
                named = {**values, **named}
            else:
                u[:] = np.asarray(values, dtype=float)
        for k, v in named.items():
            if k not in self._names:
                raise UnknownKeyError("unknown input '%s'; inputs: %s" % (
                    k, ", ".join(self._names)), -4)
            u[self._names.index(k)] = float(v)
        return _call(self._set_inputs, u)

    def output_dict(self) -> Dict[str, float]:
        """The outputs at the current time and state, by name."""
        y = _call(self.outputs)
        return dict(zip(self.output_names, y.tolist()))

    def rows(self) -> np.ndarray:
        """The rows so far (a copy; the stepper keeps collecting)."""
        return self._rows()
