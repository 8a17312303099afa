"""What the plant FMU builders (columns, motor drive, chemostat) share: the CasADi functions of a
plant written as one standalone C file (libm only), and a GUID that changes with that C and the
interface."""
from __future__ import annotations

import hashlib
import uuid
from pathlib import Path
from typing import Dict, Iterable, List

import casadi as ca

from .variables import Variable


def write_casadi_c(funcs: Dict[str, ca.Function], names: Iterable[str], stem: str, prefix: str,
                   out_dir: Path) -> int:
    """<out_dir>/<stem>.c/.h with the named functions as <prefix><name>; returns the largest
    real work size. The model files pass no integer work space, so none may be needed."""
    gen = ca.CodeGenerator(f"{stem}.c", {"with_header": True, "casadi_real": "double"})
    sz_w = 0
    for name in names:
        f = funcs[name]
        f = ca.Function(prefix + name, f.sx_in(), f.call(f.sx_in()))
        if f.sz_iw():
            raise RuntimeError(f"generated function {prefix}{name} needs integer work space; the model file has none")
        gen.add(f)
        sz_w = max(sz_w, f.sz_w())
    out_dir.mkdir(parents=True, exist_ok=True)
    gen.generate(str(out_dir) + "/")
    return sz_w


def plant_guid(generated_c: Path, variables: List[Variable]) -> str:
    digest = hashlib.sha256()
    digest.update(generated_c.read_bytes())
    digest.update(repr([(v.name, v.causality, v.start) for v in variables]).encode())
    return "{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}"
