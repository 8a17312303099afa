"""The FMU under test: the file given on the command line, refused with a one-line UsageError when
it is not an FMI 2.0 / 3.0 co-simulation FMU; unpacked into a temporary folder (never written to)."""
from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import fmpy
from lxml import etree

from .results import UsageError

STEPS_PER_DEFAULT_RUN = 500            # step size from the default experiment's length when it has none


@dataclass
class FmuUnderTest:
    path: Path                          # the .fmu file (or an unpacked FMU folder)
    version: int
    model_name: str
    unzipdir: Optional[Path] = None     # set by unpack()
    md: object = None                   # fmpy ModelDescription (None: unreadable, md_error says why)
    md_error: str = ""

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def label(self) -> str:
        return f"{self.path.name} (FMI {self.version}.0, {self.model_name})"

    @property
    def binary(self) -> Optional[Path]:
        """The shared library for this machine (FMI 2 binaries/linux64, FMI 3 binaries/x86_64-linux)."""
        if self.md is None or self.unzipdir is None:
            return None
        folder = fmpy.platform if self.version == 2 else fmpy.platform_tuple
        return (self.unzipdir / "binaries" / folder /
                (self.md.coSimulation.modelIdentifier + fmpy.sharedLibraryExtension))

    def step_size(self, given: Optional[float]) -> float:
        if given is not None:
            return given
        d = getattr(self.md, "defaultExperiment", None)
        if d is not None and d.stepSize is not None and 0 < float(d.stepSize) < math.inf:
            return float(d.stepSize)
        if d is not None and d.stopTime is not None:
            span = float(d.stopTime) - float(d.startTime or 0.0)
            if span > 0:
                return span / STEPS_PER_DEFAULT_RUN
        return 1.0

    def start_time(self) -> float:
        d = getattr(self.md, "defaultExperiment", None)
        return float(d.startTime) if d is not None and d.startTime is not None else 0.0


def _read_root(path: Path) -> etree._Element:
    try:
        if path.is_dir():
            data = (path / "modelDescription.xml").read_bytes()
        else:
            with zipfile.ZipFile(path) as zf:
                data = zf.read("modelDescription.xml")
    except (KeyError, FileNotFoundError):
        raise UsageError(f"{path}: not an FMU (no modelDescription.xml)") from None
    try:
        return etree.fromstring(data, etree.XMLParser(resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError as exc:
        root = etree.Element("fmiModelDescription", fmiVersion="?")
        root.set("error", f"modelDescription.xml is not well-formed XML: {exc}")
        return root


def open_fmu(path: Path) -> FmuUnderTest:
    """Check that `path` is an FMI 2.0 / 3.0 co-simulation FMU (UsageError otherwise)."""
    path = Path(path)
    if not path.exists():
        raise UsageError(f"{path}: no such file")
    if not path.is_dir() and not zipfile.is_zipfile(path):
        raise UsageError(f"{path}: not an FMU (not a zip archive)")
    root = _read_root(path)
    version = root.get("fmiVersion", "")
    name = root.get("modelName", path.stem)
    if root.get("error"):                       # an FMU whose description is broken: checked, failing
        return FmuUnderTest(path, 3 if root.get("fmiVersion", "").startswith("3") else 2, name,
                            md_error=root.get("error"))
    if version.startswith("1"):
        raise UsageError(f"{path}: FMI {version} is not supported (FMI 2.0 and 3.0 co-simulation FMUs are)")
    if version[:1] not in ("2", "3"):
        raise UsageError(f"{path}: unknown fmiVersion {version!r} (FMI 2.0 and 3.0 are checked)")
    if root.find("CoSimulation") is None:
        raise UsageError(f"{path}: no co-simulation interface (model exchange only); "
                         "neurocosim check tests co-simulation FMUs")
    return FmuUnderTest(path, int(version[0]), name)


def unpack(fmu: FmuUnderTest, folder: Path) -> FmuUnderTest:
    """Extract the FMU into `folder` (a folder FMU is used in place) and read its model description."""
    if fmu.path.is_dir():
        fmu.unzipdir = fmu.path
    else:
        fmu.unzipdir = Path(fmpy.extract(str(fmu.path), str(folder)))
    if not fmu.md_error:
        try:
            fmu.md = fmpy.read_model_description(str(fmu.unzipdir))
        except Exception as exc:  # noqa: BLE001 - any parse problem is a finding of the FMU
            fmu.md_error = f"fmpy cannot read modelDescription.xml: {exc}"
    return fmu
