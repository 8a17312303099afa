"""What a dynamic case has at hand inside its child process: the FMU, fresh instances over one
loaded library, the variables worth probing, and the findings it collects.

FMI 2.0 (section 2.1.3, fmi2Error) and FMI 3.0 (fmi3Error) allow nothing but reset/free (and
getters) after an Error, so every probe that expects a refusal runs on a fresh instance.
"""
from __future__ import annotations

import math
from typing import Dict, List, Optional, Sequence, Tuple

from .instance import (ERROR, FATAL, INT_TYPES, OK, REAL_TYPES, WARNING, Instance, InstantiationError,
                       load_library, status_label)
from .results import CaseResult, Finding, Status, worst

COMPARE_STEPS = 20                 # steps of the runs compared (reset, two instances, FMU state)
DBL_MAX = 1.7976931348623157e308
FLT_MAX = 3.4028234663852886e38
INT_LIMITS = {"Int8": (-2 ** 7, 2 ** 7 - 1), "UInt8": (0, 2 ** 8 - 1), "Int16": (-2 ** 15, 2 ** 15 - 1),
              "UInt16": (0, 2 ** 16 - 1), "Int32": (-2 ** 31, 2 ** 31 - 1), "Integer": (-2 ** 31, 2 ** 31 - 1),
              "UInt32": (0, 2 ** 32 - 1), "Int64": (-2 ** 63, 2 ** 63 - 1), "UInt64": (0, 2 ** 64 - 1)}


class Skip(Exception):
    """The case does not apply to this FMU (no inputs, no FMU state, ...)."""


class Abort(Exception):
    """The case cannot go on (the FMU cannot even be set up for it): one FAIL finding."""


def bad_values(var) -> List[float]:
    """NaN, +-Inf and the largest finite values of a numeric type; the extreme integers of an integer."""
    if var.type in REAL_TYPES:
        big = FLT_MAX if var.type == "Float32" else DBL_MAX
        return [math.nan, math.inf, -math.inf, big, -big]
    lo, hi = INT_LIMITS.get(var.type, INT_LIMITS["Int32" if var.type == "Enumeration" else "Int64"])
    return [v for v in (hi, lo) if v != 0]


def fmt(value) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def finite(values: Sequence[object]) -> bool:
    return all(not isinstance(v, float) or math.isfinite(v) for v in values)


class Findings:
    """The findings of one case and the one-line summary it reports when it passes."""

    def __init__(self) -> None:
        self.findings: List[Finding] = []
        self.metrics: Dict[str, float] = {}
        self.summary = ""

    def fail(self, text: str) -> None:
        self.findings.append(Finding(Status.FAIL, text))

    def warn(self, text: str) -> None:
        self.findings.append(Finding(Status.WARN, text))

    def skip(self, text: str) -> None:
        raise Skip(text)


class CaseContext(Findings):
    def __init__(self, md, unzipdir, spec: dict, progress=None):
        super().__init__()
        self.md = md
        self.unzipdir = unzipdir
        self.version = int(md.fmiVersion[0])
        self.cs = md.coSimulation
        self.h: float = spec["h"]
        self.t0: float = spec["start_time"]
        self.steps: int = spec["steps"]
        self.leak_limit: int = spec["leak_limit"]
        self._progress = progress
        self._library = None
        self._live: List[Instance] = []
        self.last_logs = ""

    def at(self, what: str) -> None:
        """Where the case is: the parent names it when the child crashes or hangs."""
        if self._progress is not None:
            self._progress.write(what.replace("\n", " ") + "\n")
            self._progress.flush()

    # ---- variables
    @staticmethod
    def scalar(v) -> bool:
        return not getattr(v, "dimensions", None)

    def variables(self, causality: str, types: Sequence[str], variability: Optional[Sequence[str]] = None):
        return [v for v in self.md.modelVariables
                if v.causality == causality and v.type in types and self.scalar(v)
                and (variability is None or v.variability in variability)]

    @property
    def real_outputs(self) -> List[str]:
        return [v.name for v in self.variables("output", REAL_TYPES)]

    @property
    def outputs(self) -> List[str]:
        return [v.name for v in self.variables("output", REAL_TYPES + INT_TYPES + ("Boolean",))]

    @property
    def inputs(self):
        return self.variables("input", REAL_TYPES + INT_TYPES)

    def parameters(self, variability: Sequence[str] = ("fixed", "tunable")):
        return self.variables("parameter", REAL_TYPES + INT_TYPES, variability)

    @property
    def variable_steps(self) -> bool:
        return bool(getattr(self.cs, "canHandleVariableCommunicationStepSize", True))

    # ---- instances
    @property
    def library(self):
        if self._library is None:
            self.at("loading the binary")
            self._library = load_library(self.md, self.unzipdir)
        return self._library

    def instance(self, name: str = "check", logging_on: bool = True, max_logs: int = 200) -> Instance:
        inst = Instance(self.md, self.unzipdir, name, logging_on, library=self.library, max_logs=max_logs)
        self._live.append(inst)
        return inst

    def instantiated(self, name: str = "check", logging_on: bool = True) -> Instance:
        inst = self.instance(name, logging_on)
        self.at(f"instantiate {name}")
        try:
            return inst.instantiate()
        except InstantiationError as exc:
            raise Abort(f"{exc} with the modelDescription's GUID/token{self.logs_hint(inst)}") from exc

    def initialized(self, name: str = "check", values: Optional[Dict[str, object]] = None,
                    stop_time: Optional[float] = None, logging_on: bool = True) -> Instance:
        inst = self.instantiated(name, logging_on)
        self.at(f"initialize {name}" + (f" with {values}" if values else ""))
        s = inst.initialize_with(values, self.t0, stop_time)
        if s > WARNING:
            raise Abort(f"initialization {'with ' + str(values) + ' ' if values else ''}returned "
                        f"{status_label(s)}{self.logs_hint(inst)}")
        return inst

    def free(self, inst: Instance) -> None:
        self.at(f"freeInstance {inst.instance_name}")
        self.last_logs = inst.log_text() or self.last_logs
        inst.free()
        if inst in self._live:
            self._live.remove(inst)

    def close(self) -> None:
        for inst in list(self._live):
            try:
                self.free(inst)
            except Exception:  # noqa: BLE001 - a case result must still be written
                pass

    @staticmethod
    def logs_hint(inst: Instance) -> str:
        errors = inst.messages(ERROR) or inst.messages(WARNING)
        return f" ({errors[-1][:200]})" if errors else ""

    # ---- expectations
    def refused(self, what: str, status: int, inst: Instance) -> bool:
        """An illegal call must return Error (Fatal: allowed, but ends every instance) with a log message."""
        if status >= ERROR:
            if status == FATAL:
                self.warn(f"{what}: Fatal (Error expected: Fatal makes every instance unusable)")
            elif status > FATAL:
                self.fail(f"{what}: {status_label(status)}")
            if not inst.messages(ERROR):
                self.warn(f"{what}: refused without an error message")
            return True
        if status == 2:
            self.warn(f"{what}: Discard (Error expected)")
            return True
        self.fail(f"{what}: {status_label(status)}, expected Error")
        return False

    def ok(self, what: str, status: int, inst: Instance) -> bool:
        if status > WARNING:
            self.fail(f"{what}: {status_label(status)}{self.logs_hint(inst)}")
            return False
        return True

    def read_outputs(self, inst: Instance) -> Tuple[int, List[object]]:
        names = self.outputs
        return inst.get_status(names) if names else (OK, [])

    def nonfinite(self, inst: Instance) -> Tuple[int, List[str]]:
        """(status of the getter, names of the Real outputs that are NaN/Inf)."""
        names = self.real_outputs
        if not names:
            return OK, []
        s, values = inst.get_status(names)
        return s, [n for n, v in zip(names, values) if not math.isfinite(v)]

    def steps_ok(self, inst: Instance, n: int, h: Optional[float] = None, what: str = "doStep") -> bool:
        """n steps with finite outputs; FAIL (and False) at the first that is not."""
        h = self.h if h is None else h
        for k in range(n):
            s = inst.do_step(h)
            if not self.ok(f"{what} {k + 1} of {n} (t = {fmt(inst.time)}, h = {fmt(h)})", s, inst):
                return False
            if not self.outputs_finite(inst, f"after {what} {k + 1} (t = {fmt(inst.time)})"):
                return False
        return True

    def outputs_finite(self, inst: Instance, after: str) -> bool:
        """FAIL (and False) when the Real outputs cannot be read or are NaN/Inf."""
        gs, bad = self.nonfinite(inst)
        if gs > WARNING:
            self.fail(f"{after}: get outputs {status_label(gs)}")
        elif bad:
            self.fail(f"{after}: {', '.join(bad[:4])} not finite")
        return gs <= WARNING and not bad

    # ---- runs to compare
    def perturbation(self) -> Optional[Tuple[str, float]]:
        """A Real input and a value 5 % off its start (inside its range): makes runs distinguishable."""
        for v in self.variables("input", REAL_TYPES):
            try:
                start = float(v.start)
            except (TypeError, ValueError):
                continue
            lo = float(v.min) if v.min is not None else -math.inf
            hi = float(v.max) if v.max is not None else math.inf
            delta = 0.05 * abs(start) if start else 0.05
            for value in (start + delta, start - delta):
                if math.isfinite(value) and lo <= value <= hi:
                    return v.name, value
        return None

    def record(self, inst: Instance, n: int, what: str) -> Optional[List[List[object]]]:
        """The outputs after each of n steps; None (and a FAIL) when a step or getter fails."""
        rows = []
        for k in range(n):
            s = inst.do_step(self.h)
            if not self.ok(f"{what}: doStep {k + 1} (t = {fmt(inst.time)})", s, inst):
                return None
            gs, values = self.read_outputs(inst)
            if not self.ok(f"{what}: get outputs after step {k + 1}", gs, inst):
                return None
            rows.append(values)
        return rows

    def same_runs(self, what: str, a: Optional[List[List[object]]], b: Optional[List[List[object]]]) -> bool:
        if a is None or b is None:
            return False
        if a == b:
            return True
        names = self.outputs
        for k, (ra, rb) in enumerate(zip(a, b)):
            for name, x, y in zip(names, ra, rb):
                if x != y:
                    self.fail(f"{what}: {name} differs at step {k + 1}: {x!r} vs {y!r}")
                    return False
        self.fail(f"{what}: {len(a)} vs {len(b)} steps")
        return False


def outcome(case: str, findings: Findings, skipped: Optional[str] = None) -> CaseResult:
    """The case's status (its worst finding) and reason (that finding, or the pass summary)."""
    if skipped is not None:
        return CaseResult(case, Status.SKIP, skipped, findings=findings.findings)
    found = findings.findings
    status = worst(f.status for f in found)
    if not found:
        return CaseResult(case, Status.PASS, findings.summary or "ok", metrics=findings.metrics)
    first = next(f for f in found if f.status == status)
    more = f" (+{len(found) - 1} more)" if len(found) > 1 else ""
    return CaseResult(case, status, first.text + more, findings=found, metrics=findings.metrics)
