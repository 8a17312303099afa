"""Shared fixtures of the FMU compliance tests (tests/test_compliance.py).

* `built_fmus` (session): makes sure fmus/dist/fmi{2,3}/<name>.fmu exist and are newer than every
  source they are made from (fmus/common, fmus/column, fmus/environment, python/neurocosim);
  (re)builds the stale ones once with `neurocosim.fmubuild.build_all`. A failed build is recorded
  per FMU, so the tests of that FMU fail with the compiler output while the others still run.
* `fmu` (parametrized over the column plants x FMI version): a `BuiltFmu` with the unzipped
  directory, the model description and name -> value reference maps; `fmu_m` the same for every
  internal method (integrator 1 Euler, 2 RK4, 3 RODAS3, 4 ROS34PW2: `Plant` sets it right after
  instantiation); `any_fmu` does the same over
  every FMU the project builds (columns and the environment blocks Disturbances, Instruments,
  Schedule), `env_fmu` over the environment blocks only.
* `Plant`: the checker's status-returning instance (neurocosim.check.instance: fmpy's low-level
  FMI 2 / FMI 3 functions, the FMU's log messages captured per instance) with the tests' asserting
  helpers.
"""
from __future__ import annotations

import ctypes
import dataclasses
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

import neurocosim.components as _registry

REPO = Path(__file__).resolve().parents[1]
DIST = REPO / "fmus" / "dist"
# The FMU lists come from the component registry (neurocosim.components): each component declares
# the compliance parametrisations it takes part in (TestHints.suites) and its failing step there.
FMU_NAMES = _registry.names(suite="column")            # the column plants (the `fmu` fixture)
ENV_FMU_NAMES = _registry.names(suite="environment")
CTRL_FMU_NAMES = _registry.names(kind="controller", system="columns")
MOTOR_FMU_NAMES = tuple(n for n in _registry.names(system="motor", suite="every"))
BIO_FMU_NAMES = tuple(n for n in _registry.names(system="chemostat", suite="every"))
ALL_FMU_NAMES = _registry.names(suite="every")         # everything `neurocosim build` makes but build variants
MEMCHECK_FMU_NAMES = _registry.names(suite="memcheck")  # the C-host / valgrind runs
FMI_VERSIONS = (2, 3)
ALL_FMUS = [(n, v) for n in FMU_NAMES for v in FMI_VERSIONS]
METHODS = {1: "euler", 2: "rk4", 3: "rodas3", 4: "ros34pw2"}     # the plants' `integrator` (fmus/common/ode_solvers.h)
ALL_FMUS_METHODS = [(n, v, m) for n, v in ALL_FMUS for m in METHODS]
FMU2_ONLY = [(n, 2) for n in FMU_NAMES]
EVERY_FMU = [(n, v) for n in ALL_FMU_NAMES for v in FMI_VERSIONS]
ENV_FMUS = [(n, v) for n in ENV_FMU_NAMES for v in FMI_VERSIONS]
# a communication step each FMU refuses (too many internal steps / samples); None: it has none
FAILING_STEP = {c.name: c.tests.failing_step for c in _registry.components(suite="every")}

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
INPUTS = ("F", "z", "L", "V", "eta")
OUTPUTS = ("xD", "xB", "D", "B")

# Nominal steady state at the default inputs (docs and README of the FMUs)
NOMINAL_STEADY = {"LabColumn": (0.889550, 0.041079), "HighPurityColumn": (0.999699, 0.001510)}


def fmu_id(param: Tuple) -> str:
    return f"{param[0]}-fmi{param[1]}" + (f"-{METHODS[param[2]]}" if len(param) > 2 else "")


# ----------------------------------------------------------------------------------------------
# building


def source_files(names: Optional[Iterable[str]] = None) -> List[Path]:
    """Everything an FMU binary or its modelDescription is made from (by the registry: the shared
    glue fmus/common, each component's C folders, embedded inputs and generating Python)."""
    files: List[Path] = [p for p in (REPO / "fmus" / "common").glob("*") if p.suffix in (".c", ".h")]
    for comp in _registry.components():
        if names is not None and comp.name not in names:
            continue
        for folder in comp.c_dirs:
            files += [p for p in folder.glob("*") if p.suffix in (".c", ".h")]
        for folder in comp.inputs:
            files += [p for p in folder.glob("*.onnx")]
        for folder in comp.python_sources:
            files += list(folder.glob("*.py")) if folder.is_dir() else [folder]
    return sorted({p for p in files if p.is_file()})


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
    from neurocosim.fmubuild import build_all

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
    method: Optional[int] = None                 # integrator that Plant sets at instantiation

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


@pytest.fixture(params=ALL_FMUS_METHODS, ids=fmu_id)
def fmu_m(request, built_fmus, fmu_cache, tmp_path_factory) -> BuiltFmu:
    """Every column plant x FMI version x internal method (Plant sets `integrator`)."""
    name, version, method = request.param
    return dataclasses.replace(get_fmu(request, built_fmus, fmu_cache, tmp_path_factory, name, version),
                               method=method)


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

# the generic status-returning instance is the checker's (neurocosim check); Plant adds the
# asserting helpers of the tests and the column plants' names
from neurocosim.check.instance import Instance  # noqa: E402


class Plant(Instance):
    """One FMU instance with FMI statuses and captured logs (neurocosim.check.instance.Instance).

    Methods return the FMI status (0 OK ... 4 Fatal) unless they return values; value getters
    raise AssertionError when the status is Error or worse (use `get_real_status` to inspect).
    """

    def __init__(self, fmu: BuiltFmu, instance_name: str = "plant", logging_on: bool = True):
        # per-instance Python loggers: fmpy's formatting proxy is one per process (see fmi_callbacks)
        super().__init__(fmu.md, fmu.unzipdir, instance_name, logging_on, formatted_logs=False)
        self.fmu = fmu

    def instantiate(self) -> "Plant":
        super().instantiate()
        if self.fmu.method is not None:
            s = self.set({"integrator": self.fmu.method})
            assert s == OK, f"integrator = {self.fmu.method}: status {s}\n{self.log_text()}"
        return self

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

    # ---- values (asserting)
    def _get(self, names: Sequence[str]) -> List:
        s, values = self.get_status(names)
        assert s <= WARNING, f"get {list(names)}: status {s}\n{self.log_text()}"
        return values

    get_real = get_boolean = get_integer = _get

    def outputs(self) -> List[float]:
        return self.get_real(OUTPUTS)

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
        s, state = self.get_fmu_state(state)
        assert s == OK, f"getFMUstate: status {s}\n{self.log_text()}"
        return state

    set_state = Instance.set_fmu_state
    free_state = Instance.free_fmu_state

    def serialize(self, state) -> bytes:
        s, data = self.serialize_state(state)
        if s > WARNING:
            raise FMICallException(f"fmi{self.version}SerializeFMUstate", s)
        return data

    def deserialize(self, data: bytes, state=None):
        s, state = self.deserialize_state(data, state)
        if s > WARNING:
            raise FMICallException(f"fmi{self.version}DeSerializeFMUstate", s)
        return state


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
