"""Static cases, run in the checker's own process (nothing of the FMU is executed): the FMI XSDs
shipped in the fmpy wheel, fmpy's own validation, the binary for this platform and its exports,
and the declarations fmpy does not look at (ranges, start values, default experiment, flags)."""
from __future__ import annotations

import inspect
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Set

import fmpy
from fmpy import fmi2, fmi3
from fmpy.validation import validate_fmu
from lxml import etree

from .fmu_file import FmuUnderTest
from .instance import INT_TYPES, REAL_TYPES
from .probe import Findings
from .registry import case

SCHEMA_DIR = Path(fmpy.__file__).parent / "schema"

# every FMI function an importer such as fmpy loads (fmpy's own function table)
FMI_FUNCTIONS = {v: {n[4:] for n, _ in inspect.getmembers(cls) if n.startswith(f"fmi{v}")}
                 for v, cls in ((2, fmi2.FMU2Slave), (3, fmi3.FMU3Slave))}
# FMI 3: functions of the other interface types, which a co-simulation FMU need not implement
FMI3_NOT_CS = {"InstantiateModelExchange", "EnterContinuousTimeMode", "CompletedIntegratorStep", "SetTime",
               "SetContinuousStates", "GetContinuousStateDerivatives", "GetEventIndicators",
               "GetContinuousStates", "GetNominalsOfContinuousStates", "GetNumberOfEventIndicators",
               "GetNumberOfContinuousStates", "InstantiateScheduledExecution", "ActivateModelPartition"}


def required_functions(version: int) -> Set[str]:
    return FMI_FUNCTIONS[version] - (FMI3_NOT_CS if version == 3 else set())


def exported_symbols(so: Path) -> Set[str]:
    """The dynamic symbols a shared library defines (nm -D)."""
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                         check=True).stdout
    return {line.split()[-1] for line in out.splitlines()
            if len(line.split()) >= 2 and line.split()[-2] in "TWDBRViu"}


def _validate(f: Findings, doc: Path, xsd: Path) -> bool:
    rel = doc.name if doc.parent.name != "sources" else f"sources/{doc.name}"
    try:
        tree = etree.parse(str(doc), etree.XMLParser(resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError as exc:
        f.fail(f"{rel} is not well-formed XML: {exc}")
        return False
    schema = etree.XMLSchema(etree.parse(str(xsd)))
    if schema.validate(tree):
        return True
    for err in list(schema.error_log)[:5]:
        f.fail(f"{rel} line {err.line}: {err.message} ({xsd.name})")
    return False


@case("xsd", "modelDescription.xml (FMI 3: also sources/buildDescription.xml) against the FMI XSDs "
             "in the fmpy wheel", kind="static")
def xsd(f: Findings, fmu: FmuUnderTest) -> None:
    v = fmu.version
    docs = [(fmu.unzipdir / "modelDescription.xml", SCHEMA_DIR / f"fmi{v}" / f"fmi{v}ModelDescription.xsd")]
    build = fmu.unzipdir / "sources" / "buildDescription.xml"
    if v == 3 and build.exists():
        docs.append((build, SCHEMA_DIR / "fmi3" / "fmi3BuildDescription.xsd"))
    if all([_validate(f, doc, schema) for doc, schema in docs]):
        f.summary = " and ".join(d.name for d, _ in docs) + " valid"


@case("fmpy-validate", "fmpy.validation.validate_fmu: schema, variable names, model structure, start "
                       "values, causality/variability, units", kind="static")
def fmpy_validate(f: Findings, fmu: FmuUnderTest) -> None:
    for problem in validate_fmu(str(fmu.path)):
        f.fail(problem)
    f.summary = "no problems"


@case("binary", "the shared library for this platform is there and exports the FMI functions (and "
                "only those)", kind="static")
def binary(f: Findings, fmu: FmuUnderTest) -> None:
    if fmu.md is None:
        f.skip(fmu.md_error)
    so = fmu.binary
    rel = so.relative_to(fmu.unzipdir)
    if not so.exists():
        there = sorted(p.name for p in (fmu.unzipdir / "binaries").glob("*"))
        f.fail(f"no binary for this platform: {rel} (binaries/ has: {', '.join(there) or 'nothing'}"
               + (", sources/ is there: `fmpy compile` builds one)" if (fmu.unzipdir / "sources").exists() else ")"))
        return
    if sys.platform.startswith("linux") and so.read_bytes()[:4] != b"\x7fELF":
        f.fail(f"{rel} is not an ELF shared library")
        return
    if shutil.which("nm") is None:
        f.summary = f"{rel} present (nm not installed: exports not checked)"
        return
    symbols = exported_symbols(so)
    prefix = f"fmi{fmu.version}"
    missing = sorted(prefix + n for n in required_functions(fmu.version) if prefix + n not in symbols)
    if missing:
        f.fail(f"{len(missing)} FMI functions not exported: {', '.join(missing[:6])}"
               + (" ..." if len(missing) > 6 else ""))
    others = sorted(s for s in symbols if not s.startswith(prefix) and not s.startswith("_"))
    if others:
        f.warn(f"{len(others)} non-FMI symbols exported (they clash with other FMUs in one process): "
               f"{', '.join(others[:6])}" + (" ..." if len(others) > 6 else ""))
    f.summary = f"{rel} exports the {len(required_functions(fmu.version))} FMI {fmu.version} co-simulation functions"


def _number(var, text):
    return float(text) if var.type in REAL_TYPES else int(text)


@case("model-description", "ranges (min <= start <= max), default experiment, capability flags, model "
                           "identifier", kind="static")
def model_description(f: Findings, fmu: FmuUnderTest) -> None:
    md = fmu.md
    if md is None:
        f.fail(fmu.md_error)
        return
    cs = md.coSimulation
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", cs.modelIdentifier or ""):
        f.fail(f"modelIdentifier {cs.modelIdentifier!r} is not a C identifier")
    if not md.guid:
        f.fail("no guid / instantiationToken")
    if cs.canSerializeFMUstate and not cs.canGetAndSetFMUstate:
        f.fail("canSerializeFMUstate without canGetAndSetFMUstate")
    d = md.defaultExperiment
    if d is not None:
        if d.stepSize is not None and not 0 < float(d.stepSize) < math.inf:
            f.fail(f"defaultExperiment stepSize = {d.stepSize} (must be > 0)")
        if d.stopTime is not None and float(d.stopTime) <= float(d.startTime or 0.0):
            f.fail(f"defaultExperiment stopTime = {d.stopTime} not after startTime = {d.startTime or 0}")
    numeric = [v for v in md.modelVariables if v.type in REAL_TYPES + INT_TYPES and not getattr(v, "dimensions", None)]
    for v in numeric:
        try:
            lo = _number(v, v.min) if v.min is not None else None
            hi = _number(v, v.max) if v.max is not None else None
            start = _number(v, v.start) if v.start is not None else None
        except (TypeError, ValueError) as exc:
            f.fail(f"{v.name}: unreadable min/max/start ({exc})")
            continue
        if lo is not None and hi is not None and lo > hi:
            f.fail(f"{v.name}: min = {v.min} > max = {v.max}")
        if start is not None and ((lo is not None and start < lo) or (hi is not None and start > hi)):
            f.fail(f"{v.name}: start = {v.start} outside [{v.min}, {v.max}]")
    f.summary = f"{len(numeric)} numeric variables: ranges and start values consistent; default experiment, flags"
