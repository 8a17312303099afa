"""Every FMU carries the C sources to rebuild it on another platform: fmpy's CMake build of the
unzipped FMU without its binary gives a binary that simulates like the shipped one.

The full rebuild runs for the lab column (FMI 2 and 3) and the high-purity column (FMI 3, its
0.5 MB of sources: about 15 s of CMake Release on a free core); for every FMU the listed sources
are checked to be complete."""
from __future__ import annotations

import shutil

import numpy as np
import pytest
import zipfile

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.build import build_platform_binary

from conftest import ALL_FMUS, DIST, fmu_id, fmu_path


@pytest.mark.parametrize("pair", ALL_FMUS, ids=fmu_id)
def test_sources_are_listed_and_complete(pair, built_fmus):
    """Every .c file in sources/ is listed for the build, and every listed file is there."""
    name, version = pair
    assert pair not in built_fmus, built_fmus.get(pair)
    path = fmu_path(name, version, DIST)
    with zipfile.ZipFile(path) as zf:
        shipped = {n[len("sources/"):] for n in zf.namelist() if n.startswith("sources/") and n.endswith(".c")}
    # fmpy reads FMI 2 <SourceFiles> and FMI 3 sources/buildDescription.xml into the same form
    config, = read_model_description(str(path)).buildConfigurations
    listed = {f for fileset in config.sourceFileSets for f in fileset.sourceFiles}
    assert listed == shipped and {"column.c", "column_funcs.c", "instance.c", "model_vars.c"} <= listed


@pytest.mark.parametrize("pair", [p for p in ALL_FMUS if p[0] == "LabColumn"] + [("HighPurityColumn", 3)],
                         ids=fmu_id)
def test_rebuild_from_sources(pair, built_fmus, tmp_path):
    name, version = pair
    assert pair not in built_fmus, built_fmus.get(pair)
    path = fmu_path(name, version, DIST)
    unzipdir = tmp_path / "fmu"
    extract(str(path), str(unzipdir))
    shutil.rmtree(unzipdir / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(unzipdir, build_dir=tmp_path / "cmake")
    assert list((unzipdir / "binaries").rglob(f"{name}.so")), "no binary after the rebuild"
    kwargs = dict(stop_time=2 * 3600.0, output_interval=600.0, output=["xD", "xB", "D", "B"],
                  start_values={"V": 1.05 * {"LabColumn": 0.243, "HighPurityColumn": 258.0}[name]})
    shipped = simulate_fmu(str(path), **kwargs)
    rebuilt = simulate_fmu(str(unzipdir), **kwargs)
    for out in ("xD", "xB", "D", "B"):
        np.testing.assert_allclose(rebuilt[out], shipped[out], rtol=1e-9, atol=1e-12)
