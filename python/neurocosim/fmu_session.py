"""One FMI 2.0 or 3.0 co-simulation FMU instance driven by name, on fmpy's low-level classes.

A thin layer so experiments and tests can say `s.set(V=0.25); s.step(60); s.get("xD")`
without caring about the FMI version or value references.
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Iterable, List, Mapping, Optional, Sequence

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave


class FmuSession:
    """Instantiate, initialise (with start values) and step one FMU; `close()` frees it."""

    def __init__(self, fmu_path: str | Path, instance_name: str = "instance",
                 unzip_dir: Optional[str] = None) -> None:
        self.path = Path(fmu_path)
        self.md = read_model_description(str(self.path))
        self._own_dir = unzip_dir is None
        self.unzip_dir = unzip_dir or extract(str(self.path), tempfile.mkdtemp(prefix="ncs_fmu_"))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.fmi_version = int(self.md.fmiVersion[0])
        ident = self.md.coSimulation.modelIdentifier
        if self.fmi_version == 2:
            self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                                 modelIdentifier=ident, instanceName=instance_name)
            self.fmu.instantiate()
        else:
            self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                                 modelIdentifier=ident, instanceName=instance_name)
            self.fmu.instantiate()
        self.time = 0.0
        self._closed = False
        self._initialized = False     # terminate is legal only once initialized

    # -- values by name ----------------------------------------------------------------------
    def set(self, values: Mapping[str, float] | None = None, **kw: float) -> None:
        for name, value in {**(values or {}), **kw}.items():
            var = self.variables.get(name)
            if var is None:
                raise KeyError(f"{self.md.modelName} has no variable {name!r}")
            vr = [var.valueReference]
            if var.type in ("Real", "Float64"):
                (self.fmu.setReal if self.fmi_version == 2 else self.fmu.setFloat64)(vr, [float(value)])
            elif var.type in ("Integer", "Int32"):
                (self.fmu.setInteger if self.fmi_version == 2 else self.fmu.setInt32)(vr, [int(value)])
            elif var.type == "Boolean":
                self.fmu.setBoolean(vr, [bool(value)])
            else:
                raise TypeError(f"{name}: type {var.type} not supported")

    def get(self, *names: str) -> List[float]:
        out = []
        for name in names:
            var = self.variables[name]
            vr = [var.valueReference]
            if var.type in ("Real", "Float64"):
                out.append((self.fmu.getReal if self.fmi_version == 2 else self.fmu.getFloat64)(vr)[0])
            elif var.type in ("Integer", "Int32"):
                out.append(float((self.fmu.getInteger if self.fmi_version == 2 else self.fmu.getInt32)(vr)[0]))
            else:
                out.append(float(self.fmu.getBoolean(vr)[0]))
        return out

    # -- life cycle ----------------------------------------------------------------------------
    def initialize(self, start_values: Mapping[str, float] | None = None, start_time: float = 0.0) -> None:
        if self.fmi_version == 2:
            self.fmu.setupExperiment(startTime=start_time)
            self.set(start_values or {})
            self.fmu.enterInitializationMode()
        else:
            self.set(start_values or {})
            self.fmu.enterInitializationMode(startTime=start_time)
        self.fmu.exitInitializationMode()
        self._initialized = True
        self.time = start_time

    def step(self, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            if self._initialized:
                self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            if self._own_dir:
                shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def __enter__(self) -> "FmuSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def run_schedule(fmu_path: str | Path, stop_time: float, step_size: float,
                 schedule: Sequence[tuple] = (), start_values: Mapping[str, float] | None = None,
                 outputs: Iterable[str] = ("xD", "xB", "D", "B")) -> np.ndarray:
    """Initialise at `start_values`, apply the piecewise-constant `schedule` [(t_s, {name: value})]
    at the communication points, and record `outputs` (plus time) at every point."""
    names = list(outputs)
    events = sorted(schedule, key=lambda e: e[0])
    n = int(round(stop_time / step_size))
    rows = np.zeros(n + 1, dtype=[("time", float)] + [(nm, float) for nm in names])
    with FmuSession(fmu_path) as s:
        s.initialize(start_values)
        k_event = 0
        for k in range(n + 1):
            t = k * step_size
            while k_event < len(events) and events[k_event][0] <= t + 1e-9:
                s.set(events[k_event][1])
                k_event += 1
            rows[k] = (t, *s.get(*names))
            if k < n:
                s.step(step_size)
    return rows
