"""The public functions: read/validate/save SSPs in FMPy's style.

A *path* may be an ``.ssp`` archive, an unpacked SSP directory (``SystemStructure.ssd`` at its
root) or a plain ``.ssd`` file. Archives are unpacked safely (`archive.unpack_ssp`) into
`unpack_dir`, or into a temporary directory that lives as long as the returned
`SystemDescription` (its FMUs are needed by the master).
"""
from __future__ import annotations

import os
import shutil
import tempfile
import weakref
import zipfile
from pathlib import Path
from typing import List, Mapping, Optional, Tuple, Union

from .archive import DEFAULT_MAX_SIZE, SSD_NAME, pack_ssp, unpack_ssp
from .errors import SSPError, SSPValidationError, UnsafeArchiveError, errors_only
from .flatten import FlatSystem, check as check_system, flatten
from .model import ParameterMapping, ParameterSet, SystemDescription
from .paths import resolve_uri
from .reader import read_ssd
from .writer import ssd_bytes, ssm_bytes, ssv_bytes

PathLike = Union[str, os.PathLike]


def _open(path: PathLike, unpack_dir: Optional[PathLike], ssd_name: str, validate_schema: bool,
          max_size: int) -> SystemDescription:
    path = Path(path)
    if path.is_dir():
        ssd = path / ssd_name
        if not ssd.is_file():
            raise SSPError(f"{ssd_name} not found in the SSP directory", file=str(path))
        return read_ssd(ssd, contained=True, validate=validate_schema, display_name=ssd_name)
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist")
    if path.suffix.lower() == ".ssd":
        return read_ssd(path, contained=False, validate=validate_schema)
    if not zipfile.is_zipfile(path):
        raise UnsafeArchiveError("not an .ssp (zip) archive, a directory or an .ssd file",
                                 file=str(path))
    tmp = Path(tempfile.mkdtemp(prefix="neurocosim-ssp-")) if unpack_dir is None else None
    target = tmp or Path(unpack_dir)
    try:
        unpack_ssp(path, target, max_size=max_size)
        ssd = target / ssd_name
        if not ssd.is_file():
            raise SSPError(f"{ssd_name} is not in the archive", file=str(path))
        sd = read_ssd(ssd, contained=True, validate=validate_schema,
                      display_name=f"{path.name}!/{ssd_name}")
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        raise
    if tmp is not None:          # the temporary directory lives as long as the description
        weakref.finalize(sd, shutil.rmtree, str(tmp), True)
    sd.archive = path
    return sd


def read_ssp(path: PathLike, check: bool = True, validate_schema: bool = True,
             unpack_dir: Optional[PathLike] = None, ssd_name: str = SSD_NAME,
             max_size: int = DEFAULT_MAX_SIZE) -> SystemDescription:
    """Read an SSP (.ssp archive, unpacked directory or .ssd file) into a `SystemDescription`.

    Unsafe or schema-invalid files raise their `SSPError` subclass right away. With `check`,
    the semantic checks run too and any error raises `SSPValidationError` (all problems in
    `.problems`); warnings do not raise.
    """
    sd = _open(path, unpack_dir, ssd_name, validate_schema, max_size)
    if check:
        problems = check_system(sd)
        if errors_only(problems):
            raise SSPValidationError(problems, file=sd.file)
    return sd


def validate_ssp(path: PathLike, unpack_dir: Optional[PathLike] = None, ssd_name: str = SSD_NAME,
                 max_size: int = DEFAULT_MAX_SIZE, raise_errors: bool = False) -> List[SSPError]:
    """All problems of an SSP: a reading/schema/archive refusal (alone) or the semantic problems.

    Returns a list of `SSPError` objects (each with `file`, `element`, `line`, `severity`);
    empty means valid. With `raise_errors`, raise instead when there is an error.
    """
    try:
        sd = _open(path, unpack_dir, ssd_name, True, max_size)
    except SSPError as exc:
        if raise_errors:
            raise
        return [exc]
    problems = check_system(sd)
    if raise_errors and errors_only(problems):
        raise SSPValidationError(problems, file=sd.file)
    return problems


def read_flat(path: PathLike, **kwargs) -> Tuple[SystemDescription, FlatSystem]:
    """`read_ssp` + `flatten`: the description and the master's flattened view."""
    sd = read_ssp(path, check=False, **kwargs)
    return sd, flatten(sd, check=True)


def _place(directory: Path, name: str, what: str) -> Path:
    target = resolve_uri(name, directory, True, element=what)
    target.parent.mkdir(parents=True, exist_ok=True)
    return target


def save_ssp(sd: SystemDescription, path: PathLike,
             resources: Optional[Mapping[str, PathLike]] = None,
             files: Optional[Mapping[str, Union[ParameterSet, ParameterMapping, bytes]]] = None,
             ssd_name: str = SSD_NAME, validate: bool = True,
             copy_components: bool = True) -> Path:
    """Write `sd` with everything it references as an SSP: an ``.ssp`` archive if `path` ends in
    ``.ssp``, else a directory.

    Written: the SSD; every .ssv/.ssm a binding references whose content is loaded in the model
    (`ParameterBinding.parameter_set` / `.mapping`); `files` ({archive name: ParameterSet,
    ParameterMapping or bytes}); `resources` ({archive name: file on disk}, e.g.
    ``{"resources/LabColumn.fmu": "fmus/dist/fmi2/LabColumn.fmu"}``). With `copy_components`,
    an FMU that `resources` does not name but that exists under the directory `sd` was read
    from (``sd.base_dir``, relative source URI) is copied too - read, change, save works.
    """
    path = Path(path)
    as_archive = path.suffix.lower() == ".ssp"
    work = Path(tempfile.mkdtemp(prefix="neurocosim-ssp-save-")) if as_archive else path
    try:
        work.mkdir(parents=True, exist_ok=True)
        content = {ssd_name: ssd_bytes(sd, validate)}

        def walk(el):
            for b in el.parameter_bindings:
                if b.source is not None and b.parameter_set is not None:
                    content.setdefault(b.source, ssv_bytes(b.parameter_set, validate))
                if b.mapping_source is not None and b.mapping is not None:
                    content.setdefault(b.mapping_source, ssm_bytes(b.mapping, validate))
            for e in getattr(el, "elements", ()):
                walk(e)
        walk(sd.system)
        for name, obj in (files or {}).items():
            if isinstance(obj, ParameterSet):
                content[name] = ssv_bytes(obj, validate)
            elif isinstance(obj, ParameterMapping):
                content[name] = ssm_bytes(obj, validate)
            else:
                content[name] = bytes(obj)
        for name, data in content.items():
            _place(work, name, "file").write_bytes(data)
        resources = dict(resources or {})
        if copy_components and sd.base_dir is not None:
            def components(el):
                for e in getattr(el, "elements", ()):
                    yield from ([e] if not hasattr(e, "elements") else components(e))
            for comp in components(sd.system):
                if comp.source in resources or comp.source in content:
                    continue
                try:
                    src = resolve_uri(comp.source, sd.base_dir, True)
                except SSPError:
                    continue                      # absolute or outside: not part of an SSP
                if src.is_file() and Path(work).resolve() != sd.base_dir.resolve():
                    resources[comp.source] = src
        for name, src in resources.items():
            shutil.copyfile(src, _place(work, name, "resource"))
        if as_archive:
            pack_ssp(work, path)
    finally:
        if as_archive:
            shutil.rmtree(work, ignore_errors=True)
    return path
