"""Shared fixtures of the FMU compliance tests (tests/test_compliance.py).

* `built_fmus` (session): makes sure fmus/dist/fmi{2,3}/<name>.fmu exist and are newer than every
  source they are made from (fmus/common, fmus/column, fmus/environment, python/neurocosim);
  (re)builds the stale ones once with `neurocosim.build.build_all`. A failed build is recorded
  per FMU, so the tests of that FMU fail with the compiler output while the others still run.
* `fmu` (parametrized over the column plants x FMI version): a `BuiltFmu` with the unzipped
  directory, the model description and name -> value reference maps; `any_fmu` does the same over
  every FMU the project builds (columns and the environment blocks Disturbances, Instruments,
  Schedule), `env_fmu` over the environment blocks only.
* `Plant`: a thin wrapper over fmpy's low-level FMU2Slave / FMU3Slave that returns the FMI status
  of every call (instead of raising), captures the FMU's log messages per instance and hides the
  FMI 2 / FMI 3 naming differences.
"""
from __future__ import annotations

import ctypes
import fcntl
import math
import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

import pytest

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy import fmi2, fmi3

REPO = Path(__file__).resolve().parents[1]
DIST = REPO / "fmus" / "dist"
FMU_NAMES = ("LabColumn", "HighPurityColumn")          # the column plants (the `fmu` fixture)
ENV_FMU_NAMES = ("Disturbances", "Instruments", "Schedule")
CTRL_FMU_NAMES = ("GMC_NN_LabColumn", "GMC_NN_HighPurityColumn", "PI_FF")
MOTOR_FMU_NAMES = ("InductionMotorDrive", "NARX_Inverse")
BIO_FMU_NAMES = ("Chemostat", "NARX_Chemostat")
ALL_FMU_NAMES = FMU_NAMES + ENV_FMU_NAMES + CTRL_FMU_NAMES + MOTOR_FMU_NAMES + BIO_FMU_NAMES   # everything `neurocosim build` makes
FMI_VERSIONS = (2, 3)
ALL_FMUS = [(n, v) for n in FMU_NAMES for v in FMI_VERSIONS]
FMU2_ONLY = [(n, 2) for n in FMU_NAMES]
EVERY_FMU = [(n, v) for n in ALL_FMU_NAMES for v in FMI_VERSIONS]
ENV_FMUS = [(n, v) for n in ENV_FMU_NAMES for v in FMI_VERSIONS]
# a communication step each FMU refuses (too many internal steps / samples); Schedule has none
FAILING_STEP = {"LabColumn": 1e300, "HighPurityColumn": 1e300, "Disturbances": 1e300,
                "Instruments": 1e300, "Schedule": None,
                "GMC_NN_LabColumn": None, "GMC_NN_HighPurityColumn": None, "PI_FF": None,
                "InductionMotorDrive": 1e5, "NARX_Inverse": None, "Chemostat": 1e9,
                "NARX_Chemostat": None}

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
INPUTS = ("F", "z", "L", "V", "eta")
OUTPUTS = ("xD", "xB", "D", "B")

# Nominal steady state at the default inputs (docs and README of the FMUs)
NOMINAL_STEADY = {"LabColumn": (0.887927, 0.042349), "HighPurityColumn": (0.999699, 0.001510)}


def fmu_id(param: Tuple[str, int]) -> str:
    return f"{param[0]}-fmi{param[1]}"


# ----------------------------------------------------------------------------------------------
# building


def source_files() -> List[Path]:
    """Everything an FMU binary or its modelDescription is made from."""
    files: List[Path] = []
    pkg = REPO / "python" / "neurocosim"
    for folder, patterns in ((REPO / "fmus" / "common", ("*.c", "*.h")),
                             (REPO / "fmus" / "column", ("*.c", "*.h")),
                             (REPO / "fmus" / "environment", ("*.c", "*.h")),
                             (REPO / "fmus" / "controller", ("*.c", "*.h")),
                             (REPO / "fmus" / "models" / "LabColumn", ("*.onnx",)),
                             (REPO / "fmus" / "models" / "HighPurityColumn", ("*.onnx",)),
                             (pkg / "build", ("*.py",)),
                             (pkg / "plants", ("*.py",))):
        for pat in patterns:
            files += [p for p in folder.glob(pat) if p.is_file()]
    return files


def fmu_path(name: str, version: int, dist: Path = DIST) -> Path:
    return dist / f"fmi{version}" / f"{name}.fmu"


def stale_fmus(dist: Path = DIST) -> List[Tuple[str, int]]:
    newest = max((p.stat().st_mtime for p in source_files()), default=0.0)
    stale = []
    for name, version in EVERY_FMU:
        path = fmu_path(name, version, dist)
        if not path.exists() or path.stat().st_mtime < newest:
            stale.append((name, version))
    return stale


def build_fmus(pairs: Iterable[Tuple[str, int]], dist: Path, work: Path,
               extra_flags: Optional[List[str]] = None) -> Dict[Tuple[str, int], str]:
    """Build (name, version) pairs one by one; return {pair: error text} of the failed ones."""
    from neurocosim.build import build_all

    errors: Dict[Tuple[str, int], str] = {}
    for name, version in pairs:
        try:
            build_all([name], [version], dist, work, extra_flags=extra_flags)
        except Exception as exc:  # noqa: BLE001 - the text goes into the test failure
            errors[(name, version)] = f"{type(exc).__name__}: {exc}"
    return errors


@pytest.fixture(scope="session")
def built_fmus() -> Dict[Tuple[str, int], str]:
    """Build stale FMUs into fmus/dist (once per session, serialized by a lock file)."""
    lock_dir = REPO / "build"
    lock_dir.mkdir(exist_ok=True)
    with open(lock_dir / ".compliance-tests.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            stale = stale_fmus()
            errors = build_fmus(stale, DIST, REPO / "build") if stale else {}
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return errors


@dataclass
class BuiltFmu:
    name: str
    version: int
    path: Path
    unzipdir: Path
    md: object                                   # fmpy ModelDescription
    vr: Dict[str, int] = field(default_factory=dict)
    type: Dict[str, str] = field(default_factory=dict)
    start: Dict[str, object] = field(default_factory=dict)
    variables: Dict[str, object] = field(default_factory=dict)

    @property
    def id(self) -> str:
        return f"{self.name}-fmi{self.version}"

    @property
    def nominal_inputs(self) -> Dict[str, float]:
        return {n: float(self.start[n]) for n in INPUTS}

    @property
    def output_names(self) -> List[str]:
        """Real outputs, in value-reference order."""
        return [v.name for v in self.md.modelVariables
                if v.causality == "output" and v.type in ("Real", "Float64")]

    def names(self, causality: str, types: Sequence[str] = ("Real", "Float64"),
              variability: Optional[Sequence[str]] = None) -> List[str]:
        """Variables of a causality and type (and variability), in value-reference order."""
        return [v.name for v in self.md.modelVariables
                if v.causality == causality and v.type in types
                and (variability is None or v.variability in variability)]


def load_fmu(path: Path, unzipdir: Path, name: str, version: int) -> BuiltFmu:
    if unzipdir.exists():
        shutil.rmtree(unzipdir)
    with zipfile.ZipFile(path) as zf:
        zf.extractall(unzipdir)
    md = read_model_description(str(unzipdir))
    fmu = BuiltFmu(name=name, version=version, path=path, unzipdir=unzipdir, md=md)
    for v in md.modelVariables:
        fmu.vr[v.name] = v.valueReference
        fmu.type[v.name] = v.type
        fmu.start[v.name] = v.start
        fmu.variables[v.name] = v
    return fmu


@pytest.fixture(scope="session")
def fmu_cache(built_fmus) -> Dict[Tuple[str, int], BuiltFmu]:
    """Unzipped FMUs by (name, version), filled on first use."""
    return {}


def get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, name: str, version: int) -> BuiltFmu:
    """The unzipped FMU (name, version); fails the calling test if its build failed."""
    key = (name, version)
    if key in built_fmus:
        pytest.fail(f"building {name} (FMI {version}) failed:\n{built_fmus[key]}", pytrace=False)
    if key not in fmu_cache:
        path = fmu_path(name, version)
        if not path.exists():
            pytest.fail(f"{path} does not exist after the build", pytrace=False)
        unzipdir = tmp_path_factory.mktemp(f"{name}-fmi{version}")
        fmu_cache[key] = load_fmu(path, unzipdir / "fmu", name, version)
    return fmu_cache[key]


@pytest.fixture(params=ALL_FMUS, ids=fmu_id)
def fmu(request, built_fmus, fmu_cache, tmp_path_factory) -> BuiltFmu:
    """Every FMU x FMI version."""
    return get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, *request.param)


@pytest.fixture(params=EVERY_FMU, ids=fmu_id)
def any_fmu(request, built_fmus, fmu_cache, tmp_path_factory) -> BuiltFmu:
    """Every FMU the project builds (columns and environment blocks) x FMI version."""
    return get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, *request.param)


@pytest.fixture(params=ENV_FMUS, ids=fmu_id)
def env_fmu(request, built_fmus, fmu_cache, tmp_path_factory) -> BuiltFmu:
    """The environment blocks (Disturbances, Instruments, Schedule) x FMI version."""
    return get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, *request.param)


@pytest.fixture(params=FMU2_ONLY, ids=fmu_id)
def fmu2(request, built_fmus, fmu_cache, tmp_path_factory) -> BuiltFmu:
    """Every FMU, FMI 2.0 only (for the engines that import FMI 2.0 only)."""
    return get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, *request.param)


@pytest.fixture(params=[("LabColumn", 2), ("LabColumn", 3)], ids=fmu_id)
def lab_fmu(request, built_fmus, fmu_cache, tmp_path_factory) -> BuiltFmu:
    """The (fast) lab column, both FMI versions: for the long or many-case tests."""
    return get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, *request.param)


# ----------------------------------------------------------------------------------------------
# a status-returning wrapper around fmpy's low-level slaves

# the importer's memory callbacks and the log record are the master's (one implementation)
from neurocosim.master.component import LogRecord, fmi2_callbacks, fmi3_logger  # noqa: E402


def _status_of(fn, *args) -> int:
    try:
        res = fn(*args)
    except FMICallException as exc:
        return int(exc.status)
    return int(res) if res is not None else OK


class Plant:
    """One FMU instance (fmpy FMU2Slave / FMU3Slave) with FMI statuses and captured logs.

    Methods return the FMI status (0 OK ... 4 Fatal) unless they return values; value getters
    raise AssertionError when the status is Error or worse (use `get_real_status` to inspect).
    """

    def __init__(self, fmu: BuiltFmu, instance_name: str = "plant", logging_on: bool = True):
        self.fmu = fmu
        self.version = fmu.version
        self.instance_name = instance_name
        self.logging_on = logging_on
        self.logs: List[LogRecord] = []
        self.time = 0.0
        self.component = None
        self.freed = False
        kwargs = dict(guid=fmu.md.guid, unzipDirectory=str(fmu.unzipdir),
                      modelIdentifier=fmu.md.coSimulation.modelIdentifier,
                      instanceName=instance_name)
        self.slave = fmi2.FMU2Slave(**kwargs) if self.version == 2 else fmi3.FMU3Slave(**kwargs)
        self._keep = []          # ctypes objects that must outlive the instance

    # ---- logging
    def messages(self, min_status: int = OK) -> List[str]:
        return [r.message for r in self.logs if r.status >= min_status]

    def clear_logs(self) -> None:
        self.logs.clear()

    # ---- life cycle
    def instantiate(self) -> "Plant":
        if self.version == 2:
            cb = fmi2_callbacks(self.logs)
            self._keep.append(cb)
            self.slave.instantiate(callbacks=cb, loggingOn=self.logging_on)
        else:
            logger = fmi3_logger(self.logs)
            self._keep.append(logger)
            self.slave.instantiate(loggingOn=self.logging_on, logMessage=logger)
        self.component = self.slave.component
        self.time = 0.0
        return self

    def enter_initialization(self, start_time: float = 0.0) -> int:
        """FMI 2: fmi2SetupExperiment + fmi2EnterInitializationMode; FMI 3: fmi3EnterInitializationMode."""
        self.time = start_time
        if self.version == 2:
            s = _status_of(self.slave.fmi2SetupExperiment, self.component, fmi2.fmi2False, 0.0,
                           start_time, fmi2.fmi2False, 0.0)
            if s > WARNING:
                return s
        return self.enter_initialization_mode(start_time)

    def enter_initialization_mode(self, start_time: float = 0.0) -> int:
        """Only fmi2EnterInitializationMode / fmi3EnterInitializationMode."""
        if self.version == 2:
            return _status_of(self.slave.fmi2EnterInitializationMode, self.component)
        return _status_of(self.slave.fmi3EnterInitializationMode, self.component,
                          fmi3.fmi3False, 0.0, start_time, fmi3.fmi3False, 0.0)

    def exit_initialization(self) -> int:
        f = self.slave.fmi2ExitInitializationMode if self.version == 2 \
            else self.slave.fmi3ExitInitializationMode
        return _status_of(f, self.component)

    def setup(self, values: Optional[Dict[str, object]] = None, start_time: float = 0.0) -> "Plant":
        """instantiate, set start values/parameters, initialize; asserts every status <= Warning."""
        self.instantiate()
        return self.initialize(values, start_time)

    def initialize(self, values: Optional[Dict[str, object]] = None, start_time: float = 0.0) -> "Plant":
        """(after instantiate or reset) set values, enter and exit initialization mode."""
        if values:
            s = self.set(values)
            assert s <= WARNING, f"setting {values} before initialization: status {s}\n{self.log_text()}"
        s = self.enter_initialization(start_time)
        assert s <= WARNING, f"enter initialization: status {s}\n{self.log_text()}"
        s = self.exit_initialization()
        assert s <= WARNING, f"exit initialization: status {s}\n{self.log_text()}"
        return self

    def terminate(self) -> int:
        f = self.slave.fmi2Terminate if self.version == 2 else self.slave.fmi3Terminate
        return _status_of(f, self.component)

    def reset(self) -> int:
        f = self.slave.fmi2Reset if self.version == 2 else self.slave.fmi3Reset
        self.time = 0.0
        return _status_of(f, self.component)

    def free(self) -> None:
        if self.freed or self.component is None:
            return
        self.slave.freeInstance()        # fmi?FreeInstance + unload the library
        self.freed = True

    def log_text(self) -> str:
        return "\n".join(str(r) for r in self.logs[-20:])

    # ---- values
    def _vrs(self, names: Sequence[str]):
        return [self.fmu.vr[n] for n in names]

    def set(self, values: Dict[str, object]) -> int:
        """Set values of any type by name; returns the worst status."""
        worst = OK
        for name, value in values.items():
            t = self.fmu.type[name]
            if t in ("Real", "Float64"):
                s = self.set_real({name: value})
            elif t in ("Integer", "Int32"):
                s = self.set_integer({name: value})
            elif t == "Boolean":
                s = self.set_boolean({name: value})
            else:
                raise TypeError(f"{name}: type {t}")
            worst = max(worst, s)
        return worst

    def set_real(self, values: Dict[str, float]) -> int:
        n = len(values)
        if self.version == 2:
            vr = (fmi2.fmi2ValueReference * n)(*self._vrs(list(values)))
            val = (fmi2.fmi2Real * n)(*[float(v) for v in values.values()])
            return _status_of(self.slave.fmi2SetReal, self.component, vr, n, val)
        vr = (fmi3.fmi3ValueReference * n)(*self._vrs(list(values)))
        val = (fmi3.fmi3Float64 * n)(*[float(v) for v in values.values()])
        return _status_of(self.slave.fmi3SetFloat64, self.component, vr, n, val, n)

    def set_integer(self, values: Dict[str, int]) -> int:
        n = len(values)
        if self.version == 2:
            vr = (fmi2.fmi2ValueReference * n)(*self._vrs(list(values)))
            val = (fmi2.fmi2Integer * n)(*[int(v) for v in values.values()])
            return _status_of(self.slave.fmi2SetInteger, self.component, vr, n, val)
        vr = (fmi3.fmi3ValueReference * n)(*self._vrs(list(values)))
        val = (fmi3.fmi3Int32 * n)(*[int(v) for v in values.values()])
        return _status_of(self.slave.fmi3SetInt32, self.component, vr, n, val, n)

    def set_boolean(self, values: Dict[str, bool]) -> int:
        n = len(values)
        if self.version == 2:
            vr = (fmi2.fmi2ValueReference * n)(*self._vrs(list(values)))
            val = (fmi2.fmi2Boolean * n)(*[fmi2.fmi2True if v else fmi2.fmi2False for v in values.values()])
            return _status_of(self.slave.fmi2SetBoolean, self.component, vr, n, val)
        vr = (fmi3.fmi3ValueReference * n)(*self._vrs(list(values)))
        val = (fmi3.fmi3Boolean * n)(*[bool(v) for v in values.values()])
        return _status_of(self.slave.fmi3SetBoolean, self.component, vr, n, val, n)

    def get_real_status(self, names: Sequence[str]) -> Tuple[int, List[float]]:
        n = len(names)
        if self.version == 2:
            vr = (fmi2.fmi2ValueReference * n)(*self._vrs(names))
            val = (fmi2.fmi2Real * n)(*([math.nan] * n))
            s = _status_of(self.slave.fmi2GetReal, self.component, vr, n, val)
        else:
            vr = (fmi3.fmi3ValueReference * n)(*self._vrs(names))
            val = (fmi3.fmi3Float64 * n)(*([math.nan] * n))
            s = _status_of(self.slave.fmi3GetFloat64, self.component, vr, n, val, n)
        return s, list(val)

    def get_real(self, names: Sequence[str]) -> List[float]:
        s, values = self.get_real_status(names)
        assert s <= WARNING, f"get {list(names)}: status {s}\n{self.log_text()}"
        return values

    def get_boolean_status(self, names: Sequence[str]) -> Tuple[int, List[bool]]:
        n = len(names)
        if self.version == 2:
            vr = (fmi2.fmi2ValueReference * n)(*self._vrs(names))
            val = (fmi2.fmi2Boolean * n)()
            s = _status_of(self.slave.fmi2GetBoolean, self.component, vr, n, val)
        else:
            vr = (fmi3.fmi3ValueReference * n)(*self._vrs(names))
            val = (fmi3.fmi3Boolean * n)()
            s = _status_of(self.slave.fmi3GetBoolean, self.component, vr, n, val, n)
        return s, [bool(v) for v in val]

    def get_boolean(self, names: Sequence[str]) -> List[bool]:
        s, values = self.get_boolean_status(names)
        assert s <= WARNING, f"get {list(names)}: status {s}\n{self.log_text()}"
        return values

    def get_integer(self, names: Sequence[str]) -> List[int]:
        n = len(names)
        if self.version == 2:
            vr = (fmi2.fmi2ValueReference * n)(*self._vrs(names))
            val = (fmi2.fmi2Integer * n)()
            s = _status_of(self.slave.fmi2GetInteger, self.component, vr, n, val)
        else:
            vr = (fmi3.fmi3ValueReference * n)(*self._vrs(names))
            val = (fmi3.fmi3Int32 * n)()
            s = _status_of(self.slave.fmi3GetInt32, self.component, vr, n, val, n)
        assert s <= WARNING, f"get {list(names)}: status {s}\n{self.log_text()}"
        return list(val)

    def outputs(self) -> List[float]:
        return self.get_real(OUTPUTS)

    # ---- stepping
    def do_step(self, h: float, t: Optional[float] = None) -> int:
        """doStep from t (default: the wrapper's time); advances the wrapper's time on <= Warning."""
        t0 = self.time if t is None else t
        if self.version == 2:
            s = _status_of(self.slave.fmi2DoStep, self.component, t0, h, fmi2.fmi2True)
        else:
            ev, term, early, last = fmi3.fmi3Boolean(), fmi3.fmi3Boolean(), fmi3.fmi3Boolean(), fmi3.fmi3Float64()
            s = _status_of(self.slave.fmi3DoStep, self.component, t0, h, fmi3.fmi3True,
                           ctypes.byref(ev), ctypes.byref(term), ctypes.byref(early),
                           ctypes.byref(last))
        if s <= WARNING:
            self.time = t0 + h
        return s

    def run(self, n_steps: int, h: float, names: Sequence[str] = ("xD", "xB"),
            allow_warning: bool = True) -> List[List[float]]:
        """n_steps doSteps of h; the values of `names` after every step."""
        out = []
        for _ in range(n_steps):
            s = self.do_step(h)
            limit = WARNING if allow_warning else OK
            assert s <= limit, f"doStep at t = {self.time}: status {s}\n{self.log_text()}"
            out.append(self.get_real(names))
        return out

    # ---- FMU state
    def get_state(self, state=None):
        if state is None:
            state = fmi2.fmi2FMUstate() if self.version == 2 else fmi3.fmi3FMUState()
        f = self.slave.fmi2GetFMUstate if self.version == 2 else self.slave.fmi3GetFMUState
        s = _status_of(f, self.component, ctypes.byref(state))
        assert s == OK, f"getFMUstate: status {s}\n{self.log_text()}"
        return state

    def set_state(self, state) -> int:
        f = self.slave.fmi2SetFMUstate if self.version == 2 else self.slave.fmi3SetFMUState
        return _status_of(f, self.component, state)

    def free_state(self, state) -> int:
        f = self.slave.fmi2FreeFMUstate if self.version == 2 else self.slave.fmi3FreeFMUState
        return _status_of(f, self.component, ctypes.byref(state))

    def serialize(self, state) -> bytes:
        return self.slave.serializeFMUState(state)

    def deserialize(self, data: bytes, state=None):
        return self.slave.deserializeFMUState(data, state)


@pytest.fixture
def make_plant(request):
    """Factory: make_plant(fmu, name=..., logging_on=...) -> Plant; every plant is freed at teardown."""
    plants: List[Plant] = []

    def factory(fmu: BuiltFmu, instance_name: str = "plant", logging_on: bool = True) -> Plant:
        p = Plant(fmu, instance_name, logging_on)
        plants.append(p)
        return p

    yield factory
    for p in plants:
        try:
            p.free()
        except Exception:  # noqa: BLE001 - teardown must not hide the test result
            pass


def all_finite(values: Iterable[float]) -> bool:
    return all(math.isfinite(v) for v in values)


def assert_tuning_reproduced(tuning_file: Path, fresh: dict) -> None:
    """A Ziegler–Nichols result equals the record in ssp/tuning/ (same nets and FMUs: same numbers)."""
    import json

    recorded = json.loads(Path(tuning_file).read_text())
    assert fresh["ultimate_gain"] == pytest.approx(recorded["ultimate_gain"], rel=1e-12)
    assert fresh["ultimate_period_s"] == pytest.approx(recorded["ultimate_period_s"], rel=1e-12)
    assert fresh["pid"] == pytest.approx(recorded["pid"], rel=1e-12)


def assert_initialization_refused(path: Path, settings: Dict[str, float]) -> None:
    """Initializing the FMU with `settings` fails (and the instance is freed)."""
    from neurocosim.fmu_session import FmuSession

    s = FmuSession(path)
    try:
        with pytest.raises(Exception):
            s.initialize(settings)
    finally:
        s.fmu.freeInstance()
        s._closed = True
