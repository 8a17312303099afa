"""The component registry: every FMU the project builds declares itself here once.

A `Component` names one FMU (its model identifier), its kind (plant, controller, environment),
the system it belongs to, the folder(s) its hand-written C lives in, the function that lays out its
sources for the builder, where its variable list comes from, its Modelica example (if it has one),
its steady-state solver and the hints the compliance suite needs. The builder (`neurocosim build`),
the Modelica check (`neurocosim.modelica_sim`), the compliance suite (tests/conftest.py), the CLI's
per-system verbs and docs/architecture.md all read this registry instead of keeping their own lists.

A `System` groups the studies of one plant family (columns, motor, chemostat): which functions
`neurocosim identify`, `reproduce`, `tune` and `make-ssps` call for it.

The project's own components are registered in `neurocosim.components.builtin`, loaded on first
use. Components from outside the package come in through `load_components(path)` (a registration
module, or a folder with a `component.py`) or through the entry-point group
``neurocosim.components`` (each entry point names a module that calls `register` on import).
References to functions are either callables or ``"module:attribute"`` strings, resolved when
used, so registering a component imports nothing heavy.
"""
from __future__ import annotations

import importlib
import importlib.util
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

KINDS = ("plant", "controller", "environment")
# the compliance parametrisations of tests/conftest.py a component can take part in:
#   "every"       any_fmu (every FMU x FMI version: the generic FMI checks)
#   "column"      fmu, fmu_m, fmu2 (the column plants' interface F, z, L, V, eta -> xD, xB, D, B)
#   "environment" env_fmu (the environment blocks)
#   "memcheck"    the C-host / valgrind runs of tests/test_environment_fmus.py
SUITES = ("every", "column", "environment", "memcheck")
ENTRY_POINT_GROUP = "neurocosim.components"
# the project's own registration modules, imported on first use like any plug-in's
BUILTIN_MODULES = ("neurocosim.components.builtin",)

Ref = Union[str, Callable[..., Any]]


def resolve(ref: Ref) -> Any:
    """A callable, or the object a ``"package.module:attribute"`` string names."""
    if not isinstance(ref, str):
        return ref
    module, sep, attr = ref.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"reference {ref!r} is not of the form 'package.module:attribute'")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


@dataclass(frozen=True)
class ModelicaExample:
    """The Modelica counterpart of an FMU (modelica_src/), simulated by rumoca in the single-source
    check: the example class, its input -> binding-parameter map and rumoca's solver settings."""

    cls: str                                        # e.g. NeuroCoSim.Examples.LabColumnConstantInputs
    inputs: Mapping[str, str] = field(default_factory=dict)   # FMU input -> parameter the example binds it to
    solver: Tuple[str, float, float] = ("bdf", 1e-6, 1e-10)   # (solver, rtol, atol)


@dataclass(frozen=True)
class TestHints:
    """What the compliance suite needs to know about a component."""

    suites: Tuple[str, ...] = ("every",)            # see SUITES
    failing_step: Optional[float] = None            # a communication step the FMU must refuse (s); None: it has none
    start_values: Mapping[str, float] = field(default_factory=dict)   # inputs/parameters for a short run
    short_run: Tuple[float, int] = (1.0, 10)        # (communication step in s, number of steps) of a short run
    rtol: float = 1e-6                              # relative tolerance of comparisons against a reference


@dataclass(frozen=True)
class Component:
    """One FMU: declared once, read by the builder, the checks, the tests, the CLI and the docs."""

    name: str                                       # model identifier = FMU file name
    kind: str                                       # one of KINDS
    system: str                                     # columns, motor, chemostat, shared, ... (a System name or "shared")
    builder: Ref                                    # (work_dir: Path) -> fmubuild.FmuSources
    c_dirs: Tuple[Path, ...] = ()                   # folders of hand-written C the FMU is made from
    python_sources: Tuple[Path, ...] = ()           # Python files/folders whose change makes the FMU stale
    inputs: Tuple[Path, ...] = ()                   # other files the FMU embeds (nets, ...)
    variables: str = ""                             # where the variable list comes from ("module:function")
    description: str = ""
    modelica: Optional[ModelicaExample] = None
    steady: Optional[Ref] = None                    # steady-state solver of a plant
    tests: TestHints = field(default_factory=TestHints)
    origin: str = "neurocosim"                      # module that registered it

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"component {self.name!r}: kind {self.kind!r} is not one of {KINDS}")
        if not self.name.isidentifier():
            raise ValueError(f"component name {self.name!r} is not a C identifier (it names the FMU's binary)")
        unknown = [s for s in self.tests.suites if s not in SUITES]
        if unknown:
            raise ValueError(f"component {self.name!r}: unknown test suite(s) {unknown}; known: {SUITES}")

    def sources(self, work_dir: Path) -> Any:
        """The builder's FmuSources of this FMU, laid out under work_dir."""
        return resolve(self.builder)(Path(work_dir))


@dataclass(frozen=True)
class System:
    """The studies of one plant family and the CLI verbs that run them (functions by reference).

    identify: module with SEED, MODEL_DIR, REPORT_DIR, identify(out, report_dir, seed=, echo=)
        (and identify_seeds, seed_list for several seeds).
    reproduce: function(out: Optional[Path], *, reuse_nets, seeds, scheduler, workers, echo).
    tuners: controller name -> function(columns, out, *, scheduler, workers, echo).
    ssp_writers: functions(folder, pack) -> list of written paths (`neurocosim make-ssps`).
    """

    name: str
    description: str = ""
    identify: Optional[str] = None
    reproduce: Optional[Ref] = None
    tuners: Mapping[str, Ref] = field(default_factory=dict)
    ssp_writers: Tuple[Ref, ...] = ()
    origin: str = "neurocosim"


_COMPONENTS: Dict[str, Component] = {}
_SYSTEMS: Dict[str, System] = {}
_loaded = False


def register(item: Union[Component, System], replace: bool = False) -> Union[Component, System]:
    """Add a component or a system; a second registration of a name is an error unless replace."""
    if not isinstance(item, (Component, System)):
        raise TypeError(f"register() takes a Component or a System, not {type(item).__name__}")
    table: Dict[str, Any] = _COMPONENTS if isinstance(item, Component) else _SYSTEMS
    if item.name in table and not replace and table[item.name] != item:
        raise ValueError(f"{type(item).__name__.lower()} {item.name!r} is already registered "
                         f"(by {table[item.name].origin}); pass replace=True to override it")
    table[item.name] = item
    return item


def unregister(name: str) -> None:
    """Remove a component (tests that register toys clean up with this)."""
    _ensure_loaded()
    _COMPONENTS.pop(name, None)


def _ensure_loaded() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    for module in BUILTIN_MODULES:
        importlib.import_module(module)       # registers on import
    _load_entry_points()


def _load_entry_points() -> None:
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        importlib.import_module(ep.value.partition(":")[0])


def load_components(path: Union[str, Path]) -> List[Component]:
    """Import a registration module (a .py file, or a folder holding component.py) from outside the
    package; return the components it registered."""
    _ensure_loaded()
    path = Path(path).resolve()
    module_file = path / "component.py" if path.is_dir() else path
    if not module_file.is_file():
        raise FileNotFoundError(f"{module_file}: no registration module (a folder needs a component.py)")
    before = dict(_COMPONENTS)
    name = f"neurocosim_external_{module_file.parent.name}_{module_file.stem}"
    spec = importlib.util.spec_from_file_location(name, module_file)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {module_file}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return [c for n, c in _COMPONENTS.items() if before.get(n) is not c]


def components(kind: Optional[str] = None, system: Optional[str] = None,
               suite: Optional[str] = None) -> List[Component]:
    """Registered components in registration order, filtered by kind, system and test suite."""
    _ensure_loaded()
    return [c for c in _COMPONENTS.values()
            if (kind is None or c.kind == kind) and (system is None or c.system == system)
            and (suite is None or suite in c.tests.suites)]


def names(kind: Optional[str] = None, system: Optional[str] = None, suite: Optional[str] = None) -> Tuple[str, ...]:
    return tuple(c.name for c in components(kind, system, suite))


def get(name: str) -> Component:
    _ensure_loaded()
    try:
        return _COMPONENTS[name]
    except KeyError:
        raise KeyError(f"unknown component {name!r}; known: {sorted(_COMPONENTS)}") from None


def systems() -> List[System]:
    _ensure_loaded()
    return list(_SYSTEMS.values())


def system(name: str) -> System:
    _ensure_loaded()
    try:
        return _SYSTEMS[name]
    except KeyError:
        raise KeyError(f"unknown system {name!r}; known: {sorted(_SYSTEMS)}") from None


def with_modelica() -> List[Component]:
    return [c for c in components() if c.modelica is not None]


def markdown_table(items: Optional[Sequence[Component]] = None) -> str:
    """The registry as a Markdown table (docs/architecture.md carries it; a test keeps it current)."""
    rows = ["| FMU | kind | system | C | Modelica example |", "|---|---|---|---|---|"]
    for c in items if items is not None else components():
        c_dirs = ", ".join(f"`{_repo_relative(d)}`" for d in c.c_dirs) or "—"
        mo = f"`{c.modelica.cls}`" if c.modelica else "—"
        rows.append(f"| {c.name} | {c.kind} | {c.system} | {c_dirs} | {mo} |")
    return "\n".join(rows) + "\n"


def _repo_relative(path: Path) -> str:
    from ..resources import DATA_ROOT

    try:
        return path.resolve().relative_to(DATA_ROOT).as_posix() + "/"
    except ValueError:
        return path.as_posix()


__all__ = ["Component", "ModelicaExample", "System", "TestHints", "KINDS", "SUITES", "register", "unregister",
           "load_components", "components", "names", "get", "systems", "system", "with_modelica", "resolve",
           "markdown_table"]
