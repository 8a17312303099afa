"""`neurocosim check` (python/neurocosim/check, docs/check.md).

1. Every finding class is detected in exactly the right case, on small FMUs built here from
   tests/check_toys/toy.c (a first-order lag, FMI 2.0 and 3.0): the well-behaved toy passes every
   case; one crashes on a NaN input (CRASH in bad-inputs), one hangs on a huge step (HANG in
   step-sizes), one accepts NaN (FAIL in bad-inputs), one leaks per step (FAIL in memory and in
   valgrind), one ignores stopTime and NaN times in states (FAIL in stop-time, state-nan-time).
2. The command: text lines, JUnit XML, report.json, exit statuses 0/1/2, one-line usage errors.
3. The checker on every FMU the project builds (13 x FMI 2 and 3), what CI runs: no CRASH, HANG or
   FAIL; the two known defects of issue 17 item 4 (stopTime ignored, NaN time in a deserialized
   state accepted) are strict expected failures until that item lands.
"""
from __future__ import annotations

import fcntl
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Dict, List, Tuple

import fmpy
import pytest
from lxml import etree

from neurocosim.check.registry import OPTIONAL, ORDER
from neurocosim.check.results import CaseResult, CheckOptions, Status
from neurocosim.check.runner import check_fmus

from conftest import DIST, EVERY_FMU, REPO, build_fmus, fmu_path, source_files

TOY_C = Path(__file__).parent / "check_toys" / "toy.c"
HEADERS = Path(fmpy.__file__).parent / "c-code"
GUID = "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
CASES = [c for c in ORDER if c not in OPTIONAL]
VARIANTS = {"good": [], "crash": ["-DBUG_CRASH"], "hang": ["-DBUG_HANG"], "nan": ["-DBUG_ACCEPT_NAN"],
            "leak": ["-DBUG_LEAK"], "stoptime": ["-DBUG_STOP_TIME"]}
# the one case each defect must show up in, and how
EXPECTED = {"good": {}, "crash": {"bad-inputs": Status.CRASH}, "hang": {"step-sizes": Status.HANG},
            "nan": {"bad-inputs": Status.FAIL}, "leak": {"memory": Status.FAIL},
            "stoptime": {"stop-time": Status.FAIL, "state-nan-time": Status.FAIL}}
TOY_OPTIONS = dict(steps=300, timeout=10.0, jobs=2)

MD2 = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Toy" guid="{GUID}" variableNamingConvention="flat"
    numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Toy" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous"><Real unit="s"/></ScalarVariable>
    <ScalarVariable name="u" valueReference="1" causality="input" variability="continuous"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="2" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="T" valueReference="3" causality="parameter" variability="fixed" initial="exact"><Real unit="s" start="2" min="0.001" max="1e6"/></ScalarVariable>
    <ScalarVariable name="k" valueReference="4" causality="parameter" variability="tunable" initial="exact"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="y0" valueReference="5" causality="parameter" variability="fixed" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="dtMax" valueReference="6" causality="parameter" variability="fixed" initial="exact"><Real unit="s" start="0.01" min="1e-9" max="1"/></ScalarVariable>
    <ScalarVariable name="maxSubsteps" valueReference="7" causality="parameter" variability="fixed" initial="exact"><Integer start="100000" min="1" max="10000000"/></ScalarVariable>
    <ScalarVariable name="dy" valueReference="8" causality="local" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="nStates" valueReference="9" causality="local" variability="constant" initial="exact"><Integer start="1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="3"/></Outputs>
    <InitialUnknowns><Unknown index="3"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""

MD3 = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Toy" instantiationToken="{GUID}" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Toy" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false"/>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s"/>
    <Float64 name="u" valueReference="1" causality="input" start="1"/>
    <Float64 name="y" valueReference="2" causality="output" initial="calculated"/>
    <Float64 name="T" valueReference="3" causality="parameter" variability="fixed" unit="s" start="2" min="0.001" max="1e6"/>
    <Float64 name="k" valueReference="4" causality="parameter" variability="tunable" start="1"/>
    <Float64 name="y0" valueReference="5" causality="parameter" variability="fixed" start="0"/>
    <Float64 name="dtMax" valueReference="6" causality="parameter" variability="fixed" unit="s" start="0.01" min="1e-9" max="1"/>
    <Int32 name="maxSubsteps" valueReference="7" causality="parameter" variability="fixed" start="100000" min="1" max="10000000"/>
    <Float64 name="dy" valueReference="8" causality="local" initial="calculated"/>
    <Int32 name="nStates" valueReference="9" causality="local" variability="constant" start="1"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2"/>
    <InitialUnknown valueReference="2"/>
  </ModelStructure>
</fmiModelDescription>
"""


def build_toy(version: int, variant: str, folder: Path) -> Path:
    """Compile the toy (one defect switched on) and pack it as folder/<variant>/Toy.fmu."""
    work = folder / f"{variant}-fmi{version}"
    platform = "linux64" if version == 2 else "x86_64-linux"
    so = work / "binaries" / platform / "Toy.so"
    so.parent.mkdir(parents=True)
    cmd = ["gcc", "-std=c99", "-shared", "-fPIC", "-fvisibility=hidden", "-O1", "-Wall", "-Wextra", "-Werror",
           f"-DFMI_VERSION={version}", *VARIANTS[variant], "-I", str(HEADERS), str(TOY_C), "-o", str(so), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)}\n{proc.stderr}"
    fmu = folder / variant / f"fmi{version}" / "Toy.fmu"
    fmu.parent.mkdir(parents=True)
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", MD2 if version == 2 else MD3)
        zf.write(so, f"binaries/{platform}/Toy.so")
    return fmu


@pytest.fixture(scope="session")
def toys(tmp_path_factory) -> Dict[Tuple[str, int], Path]:
    root = tmp_path_factory.mktemp("check_toys")
    return {(variant, v): build_toy(v, variant, root) for variant in VARIANTS for v in (2, 3)}


def check(path: Path, **options) -> Dict[str, CaseResult]:
    (report,) = check_fmus([path], CheckOptions(**options))
    return {r.case: r for r in report.results}


def describe(results: Dict[str, CaseResult]) -> str:
    return "\n".join(f"{r.status.value:<5} {r.case}: {r.reason}" + "".join(f"\n      {f.text}" for f in r.findings[1:])
                     for r in results.values())


# ==============================================================================================
# 1. every finding class on the toys


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_toy_findings_in_exactly_the_right_case(toys, variant, version):
    results = check(toys[variant, version], **TOY_OPTIONS)
    expected = {c: EXPECTED[variant].get(c, Status.PASS) for c in CASES}
    assert {c: r.status for c, r in results.items()} == expected, describe(results)


def test_reasons_name_what_went_wrong(toys):
    crash = check(toys["crash", 2], only=["bad-inputs"], **TOY_OPTIONS)["bad-inputs"]
    assert crash.reason == "crash: SIGSEGV in bad-inputs at 'doStep after u = nan before initialization'", crash.reason
    hang = check(toys["hang", 3], only=["step-sizes"], steps=300, timeout=3.0)["step-sizes"]
    assert hang.reason == "hang: > 3 s in step-sizes at 'doStep h = 1e+300'", hang.reason
    nan = check(toys["nan", 2], only=["bad-inputs"], **TOY_OPTIONS)["bad-inputs"]
    assert nan.reason.startswith("u = nan before initialization: accepted (OK), outputs y is nan"), nan.reason
    texts = [f.text for f in nan.findings]
    assert all("u = nan" in t for t in texts) and len(texts) == 2, texts      # before init and in Step Mode
    leak = check(toys["leak", 3], only=["memory"], **TOY_OPTIONS)["memory"]
    assert "a leak" in leak.reason and leak.metrics["growth"] > 270 * 64 * 1024, leak.reason
    good = check(toys["good", 3], only=["memory"], **TOY_OPTIONS)["memory"]
    assert good.metrics["growth"] < 64 * 1024, good.reason
    stop = check(toys["stoptime", 2], only=["stop-time", "state-nan-time"], **TOY_OPTIONS)
    assert "past stopTime = 0.5 (stopTimeDefined): OK; FMI 2.0 requires Error" in stop["stop-time"].reason
    assert stop["state-nan-time"].findings[0].text.startswith(
        "a serialized state with time = nan accepted by deserializeFMUstate, setFMUstate and the next doStep")


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
def test_valgrind_finds_the_leak(toys, version, tmp_path):
    if shutil.which("valgrind") is None:
        pytest.skip("valgrind not installed")
    good = check(toys["good", version], only=["valgrind"], valgrind=True, out=tmp_path / "good", **TOY_OPTIONS)
    assert good["valgrind"].status == Status.PASS, good["valgrind"].log
    leak = check(toys["leak", version], only=["valgrind"], valgrind=True, **TOY_OPTIONS)["valgrind"]
    assert leak.status == Status.FAIL and "definitely lost" in leak.reason, leak.reason
    assert (tmp_path / "good" / f"Toy-fmi{version}" / "valgrind" / "valgrind.txt").exists()


def repack(src: Path, dst: Path, md: str = None, keep_binary: bool = True) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            if item.filename == "modelDescription.xml" and md is not None:
                zout.writestr(item, md)
            elif keep_binary or not item.filename.startswith("binaries/"):
                zout.writestr(item, zin.read(item))
    return dst


def test_broken_packages_are_findings(toys, tmp_path):
    """No binary for this platform, an XSD-invalid and a malformed modelDescription: static FAILs,
    the dynamic cases SKIP (nothing to run), never a usage error."""
    good = toys["good", 2]
    no_binary = check(repack(good, tmp_path / "nobin.fmu", keep_binary=False), **TOY_OPTIONS)
    assert no_binary["binary"].status == Status.FAIL and "no binary for this platform" in no_binary["binary"].reason
    assert {no_binary[c].status for c in CASES[4:]} == {Status.SKIP}
    invalid = check(repack(good, tmp_path / "xsd.fmu", MD2.replace('causality="local" variability="constant"',
                                                                   'causality="bogus" variability="constant"')),
                    only=["xsd", "fmpy-validate"], **TOY_OPTIONS)
    assert invalid["xsd"].status == Status.FAIL and "bogus" in invalid["xsd"].reason, invalid["xsd"].reason
    assert invalid["fmpy-validate"].status == Status.FAIL
    broken = check(repack(good, tmp_path / "broken.fmu", MD2[:400]), **TOY_OPTIONS)
    assert [broken[c].status for c in CASES[:4]] == [Status.FAIL, Status.FAIL, Status.SKIP, Status.FAIL], describe(broken)
    assert "not well-formed XML" in broken["xsd"].reason
    assert {broken[c].status for c in CASES[4:]} == {Status.SKIP}


# ==============================================================================================
# 2. the command


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "neurocosim", "check", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def test_command_text_junit_report_and_exit_status(toys, tmp_path):
    junit = tmp_path / "junit.xml"
    out = tmp_path / "out"
    proc = run_cli(str(toys["good", 2]), str(toys["nan", 3]), "--junit", str(junit), "--out", str(out),
                   "--steps", "300", "-j", "2", cwd=tmp_path)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "Toy.fmu (FMI 2.0, Toy)"
    case_lines = [ln for ln in lines if ln.startswith("  ") and ln.split()[0] in {s.value for s in Status}]
    assert len(case_lines) == 2 * len(CASES)
    assert [ln.split()[:2] for ln in case_lines if not ln.startswith("  PASS")] == [["FAIL", "bad-inputs"]]
    assert lines[-3].startswith(f"2 FMUs, {2 * len(CASES)} cases: {2 * len(CASES) - 1} PASS, 1 FAIL in "), lines[-3]
    root = etree.parse(str(junit)).getroot()
    assert (root.get("tests"), root.get("failures"), root.get("errors")) == (str(2 * len(CASES)), "1", "0")
    failure = root.find(".//testcase[@name='bad-inputs'][@classname='Toy-fmi3']/failure")
    assert failure is not None and failure.get("message").startswith("u = nan")
    report = json.loads((out / "report.json").read_text())
    assert [r["status"] for r in report] == ["PASS", "FAIL"]
    assert (out / "Toy-fmi3" / "bad-inputs" / "progress.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junit.xml", "out"], "wrote outside --out/--junit"
    assert run_cli(str(toys["good", 3]), "--only", "lifecycle,reset", cwd=tmp_path).returncode == 0


def test_command_usage_errors_are_one_line(toys, tmp_path):
    text = tmp_path / "notes.txt"
    text.write_text("not an FMU")
    empty_zip = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty_zip, "w") as zf:
        zf.writestr("readme.txt", "no model description")
    me_only = tmp_path / "me.fmu"
    with zipfile.ZipFile(me_only, "w") as zf:
        zf.writestr("modelDescription.xml", MD2.replace("<CoSimulation", "<ModelExchange"))
    good = str(toys["good", 2])
    cases = [([str(tmp_path / "missing.fmu")], "no such file"), ([str(text)], "not a zip archive"),
             ([str(empty_zip)], "no modelDescription.xml"), ([str(me_only)], "no co-simulation interface"),
             ([good, "--only", "nope"], "unknown case(s) nope"), ([], "no FMU given"),
             ([good, "--fmi-type", "ModelExchange"], "only CoSimulation"), ([good, "--timeout", "0"], "must be > 0")]
    for args, message in cases:
        proc = run_cli(*args, cwd=tmp_path)
        assert proc.returncode == 2, (args, proc.stdout, proc.stderr)
        assert proc.stderr.count("\n") == 1 and message in proc.stderr, (args, proc.stderr)
        assert "Traceback" not in proc.stderr and proc.stdout == ""
    listing = run_cli("--list", cwd=tmp_path)
    assert listing.returncode == 0 and [ln.split()[0] for ln in listing.stdout.splitlines()] == ORDER


# ==============================================================================================
# 3. every project FMU (what CI runs)

# cases the project's FMUs are known to fail (reason), marked strict xfail; none since issue 17
# item 4 (stopTime honoured, deserialized states checked for finite values)
KNOWN_DEFECTS: dict = {}


def project_fmus() -> List[Tuple[str, int]]:
    from neurocosim.fmubuild import FMU_SOURCES

    return [(n, v) for n in FMU_SOURCES for v in (2, 3)]


@pytest.fixture(scope="session")
def project_built(built_fmus) -> Dict[Tuple[str, int], str]:
    """conftest builds the FMUs it knows; the other variants `neurocosim build` makes are built here."""
    extra = [p for p in project_fmus() if p not in EVERY_FMU]
    newest = max(p.stat().st_mtime for p in source_files())
    stale = [p for p in extra if not fmu_path(*p).exists() or fmu_path(*p).stat().st_mtime < newest]
    errors = dict(built_fmus)
    if stale:
        (REPO / "build").mkdir(exist_ok=True)
        with open(REPO / "build" / ".compliance-tests.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            errors.update(build_fmus(stale, DIST, REPO / "build"))
    return errors


_PROJECT_RESULTS: Dict[Tuple[str, int], Dict[str, CaseResult]] = {}


def project_params():
    for name, version in project_fmus():
        for c in CASES:
            marks = [pytest.mark.xfail(reason=KNOWN_DEFECTS[c], strict=True)] if c in KNOWN_DEFECTS else []
            yield pytest.param(name, version, c, marks=marks, id=f"{name}-fmi{version}-{c}")


@pytest.mark.parametrize("name,version,case", list(project_params()))
def test_check_project_fmu(project_built, name, version, case):
    """All cases of one FMU run once (two in parallel), on the first of its test items."""
    if (name, version) in project_built:
        pytest.fail(f"building {name} (FMI {version}) failed:\n{project_built[name, version]}", pytrace=False)
    if (name, version) not in _PROJECT_RESULTS:
        _PROJECT_RESULTS[name, version] = check(fmu_path(name, version), jobs=2)
    r = _PROJECT_RESULTS[name, version][case]
    assert r.status in (Status.PASS, Status.SKIP, Status.WARN), f"{r.status.value}: {r.reason}\n{describe({case: r})}"
