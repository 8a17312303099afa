"""Compile and pack FMI 2.0 / 3.0 co-simulation FMUs from the repo's C sources.

An FMU = shared glue (fmus/common) + one model file + generated files, compiled with the
project's warning flags and packed with its sources/ so other platforms can rebuild it.
"""
from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterable, List

import fmpy

from .model_description import fmi2_model_description, fmi3_build_description, fmi3_model_description
from .variables import FmuModel, c_model_config, c_variable_table

from ..resources import BUILD_DIR, COMMON_DIR, DIST_DIR, FMUS_DIR  # sources, output and work folders
FMI_HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
PLATFORM_DIR = {2: "linux64", 3: "x86_64-linux"}
OWN_CFLAGS = ["-std=c99", "-O2", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror"]
# Generated code (CasADi) keeps unused parameters in its calling convention; nothing else is relaxed.
GENERATED_CFLAGS = OWN_CFLAGS + ["-Wno-unused-parameter"]
# Generated files named *_jac.c (the plants' Jacobians: large straight-line code that gcc -O2
# takes long over, whose speed hardly differs at -O1) are compiled at -O1.
LIGHT_OPT_SUFFIX = "_jac.c"
LIGHT_OPT_FLAGS = ["-O1"]
ZIP_DATE = (2026, 1, 1, 0, 0, 0)   # fixed timestamps: same inputs give the same archive


@dataclass
class FmuSources:
    """Where the C of one FMU comes from."""

    model: FmuModel
    model_files: List[Path]        # hand-written model file(s), e.g. fmus/column/column.c
    generated_dir: Path            # generated C (compiled with GENERATED_CFLAGS)
    resources: Dict[str, bytes] | None = None


def generated_dir(work_dir: Path, identifier: str) -> Path:
    """<work_dir>/<identifier>/generated, created and emptied: nothing stale from an earlier
    build (another net, another variant) can be compiled into the FMU."""
    gen_dir = work_dir / identifier / "generated"
    gen_dir.mkdir(parents=True, exist_ok=True)
    for stale in gen_dir.iterdir():
        stale.unlink()
    return gen_dir


def fmpy_header_dir() -> Path:
    return Path(fmpy.__file__).parent / "c-code"


def glue_files(fmi_version: int) -> List[Path]:
    other = "fmi3.c" if fmi_version == 2 else "fmi2.c"
    return sorted(p for p in COMMON_DIR.iterdir()
                  if p.suffix in (".c", ".h") and p.name != other)


def write_sources(src: FmuSources, fmi_version: int, sources_dir: Path) -> List[str]:
    """Lay out sources/ and return the C files to compile (names relative to sources/)."""
    if sources_dir.exists():
        shutil.rmtree(sources_dir)
    sources_dir.mkdir(parents=True)
    for path in glue_files(fmi_version) + list(src.model_files):
        shutil.copy2(path, sources_dir / path.name)
    for path in sorted(src.generated_dir.iterdir()):
        shutil.copy2(path, sources_dir / path.name)
    for name in FMI_HEADERS[fmi_version]:
        shutil.copy2(fmpy_header_dir() / name, sources_dir / name)
    (sources_dir / "model_config.h").write_text(c_model_config(src.model))
    (sources_dir / "model_vars.c").write_text(c_variable_table(src.model))
    return sorted(p.name for p in sources_dir.iterdir() if p.suffix == ".c")


def compile_binary(sources_dir: Path, c_files: Iterable[str], generated: set[str], out: Path,
                   extra_flags: List[str] | None = None, cache_dir: Path | None = None) -> None:
    """Compile each C file (own code warning-clean, generated code with its one exemption), link.
    Objects are kept in cache_dir (default: none kept) by the hash of command and sources."""
    obj_dir = sources_dir.parent / "obj"
    obj_dir.mkdir(exist_ok=True)
    flags_extra = extra_flags or []

    def compile_one(name: str) -> Path:
        flags = GENERATED_CFLAGS if name in generated else OWN_CFLAGS
        if name in generated and name.endswith(LIGHT_OPT_SUFFIX):
            flags = flags + LIGHT_OPT_FLAGS
        cmd = ["gcc", *flags, *flags_extra, "-I", str(sources_dir), "-c", str(sources_dir / name)]
        obj = obj_dir / (Path(name).stem + ".o")
        if cache_dir is None or not cached_object(cmd, sources_dir, obj, cache_dir):
            run(cmd + ["-o", str(obj)])
            if cache_dir is not None:
                store_object(cmd, sources_dir, obj, cache_dir)
        return obj

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        objects = list(pool.map(compile_one, list(c_files)))
    out.parent.mkdir(parents=True, exist_ok=True)
    run(["gcc", "-shared", *flags_extra, "-o", str(out), *map(str, objects), "-lm"])


INCLUDE = re.compile(rb'^\s*#\s*include\s+"([^"]+)"', re.MULTILINE)


def _local_closure(path: Path, seen: set[Path]) -> None:
    """The file and every quoted #include it pulls in from its own folder, recursively."""
    if path in seen or not path.exists():
        return
    seen.add(path)
    for name in INCLUDE.findall(path.read_bytes()):
        _local_closure(path.parent / name.decode(), seen)


def _object_key(cmd: List[str], sources_dir: Path) -> str:
    """Hash of the command, the compiled file and the local headers it includes."""
    h = hashlib.sha256(" ".join(c.replace(str(sources_dir), "<src>") for c in cmd).encode())
    files: set[Path] = set()
    _local_closure(Path(cmd[-1]), files)
    for path in sorted(files):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:32]


def cached_object(cmd: List[str], sources_dir: Path, obj: Path, cache_dir: Path) -> bool:
    """Copy the object compiled before by the same command from the same sources (the generated
    physics is identical in the FMI 2 and FMI 3 variants) to obj; False when there is none."""
    cached = cache_dir / (_object_key(cmd, sources_dir) + ".o")
    if cached.exists():
        shutil.copy2(cached, obj)
        return True
    return False


def store_object(cmd: List[str], sources_dir: Path, obj: Path, cache_dir: Path) -> None:
    cache_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy2(obj, cache_dir / (_object_key(cmd, sources_dir) + ".o"))


def run(cmd: List[str]) -> None:
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"command failed ({result.returncode}): {' '.join(cmd)}\n{result.stderr}")


def pack(fmu_dir: Path, fmu_path: Path) -> None:
    fmu_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = fmu_path.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(p for p in fmu_dir.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(fmu_dir).as_posix(), ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, path.read_bytes())
    tmp.replace(fmu_path)


def build_fmu(src: FmuSources, fmi_version: int, dist_dir: Path = DIST_DIR,
              work_dir: Path = BUILD_DIR, extra_flags: List[str] | None = None) -> Path:
    """Build dist/fmi<version>/<identifier>.fmu and return its path."""
    ident = src.model.identifier
    fmu_dir = work_dir / ident / f"fmi{fmi_version}" / "fmu"
    if fmu_dir.exists():
        shutil.rmtree(fmu_dir)
    sources_dir = fmu_dir / "sources"
    c_files = write_sources(src, fmi_version, sources_dir)
    generated = {p.name for p in src.generated_dir.iterdir()}
    binary = fmu_dir / "binaries" / PLATFORM_DIR[fmi_version] / f"{ident}.so"
    compile_binary(sources_dir, c_files, generated, binary, extra_flags, work_dir / "object-cache")
    shutil.rmtree(sources_dir.parent / "obj", ignore_errors=True)
    if fmi_version == 2:
        (fmu_dir / "modelDescription.xml").write_bytes(fmi2_model_description(src.model, c_files))
    else:
        (fmu_dir / "modelDescription.xml").write_bytes(fmi3_model_description(src.model))
        (sources_dir / "buildDescription.xml").write_bytes(fmi3_build_description(src.model, c_files))
    for name, data in (src.resources or {}).items():
        target = fmu_dir / "resources" / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    fmu_path = dist_dir / f"fmi{fmi_version}" / f"{ident}.fmu"
    pack(fmu_dir, fmu_path)
    return fmu_path
