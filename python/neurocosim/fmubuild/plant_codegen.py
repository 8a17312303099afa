"""What the plant FMU builders (columns, motor drive, chemostat) share: the CasADi functions of a
plant written as standalone C (libm only), the band layout of its Jacobian for the shared
integrators (fmus/common/ode_solvers.h), their work size, and a GUID that changes with the C and
the interface.

Per plant: <stem>.c/.h with the right-hand side and the outputs, <stem>_jac.c/.h with the
right-hand side and its sparse Jacobian, and <stem>_band.h with where each Jacobian nonzero goes
in the band matrix."""
from __future__ import annotations

import hashlib
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Iterable, List, Sequence, Tuple

import casadi as ca
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import reverse_cuthill_mckee

from .fmu_builder import LIGHT_OPT_SUFFIX
from .variables import Variable

# CasADi's C, without indentation. (Its common-subexpression elimination shortens the C, but the
# C does not round like the expression it came from: the right-hand sides are generated without
# it, so that the explicit methods compute what they did before.)
CODEGEN_OPTIONS = {"with_header": True, "casadi_real": "double", "indent": 0}


@dataclass(frozen=True)
class Band:
    """Band layout of a Jacobian of ne unknowns (the first nx of them the states)."""

    ne: int
    kl: int
    ku: int
    pos: List[int]      # band storage index of each nonzero, in CasADi's (column-major) order
    diag: List[int]     # band storage index of the diagonal of each state
    row: List[int]      # row of each state in the band ordering

    @property
    def nnz(self) -> int:
        return len(self.pos)


@dataclass(frozen=True)
class PlantCode:
    casadi_w: int       # largest real work size of the generated functions
    casadi_arg: int     # largest arg[] / res[] arrays they need (more than their inputs / outputs:
    casadi_res: int     # the calls of their subfunctions use the rest)
    nx: int
    band: Band
    files: List[Path]   # the generated .c/.h files

    @property
    def ode_work(self) -> int:
        return ode_work_size(self.nx, self.band)

    def c_defines(self, prefix: str) -> Dict[str, str]:
        """The sizes a model file needs to call the generated functions."""
        return {f"{prefix}_CASADI_W": str(self.casadi_w), f"{prefix}_CASADI_ARG": str(self.casadi_arg),
                f"{prefix}_CASADI_RES": str(self.casadi_res)}


def ode_work_size(nx: int, band: Band) -> int:
    """Doubles of work the integrators need: ODE_WORK_BAND of fmus/common/ode_solvers.h."""
    return 7 * nx + 4 * nx + band.nnz + (2 * band.kl + band.ku + 1) * band.ne + 2 * band.ne + band.nnz + 2


def ode_keep_size(band: Band) -> int:
    """Doubles of FMU state for ROS34PW2's kept Jacobian: ODE_KEEP of fmus/common/ode_solvers.h."""
    return band.nnz + 1


def ode_ahead_size(nx: int) -> int:
    """Doubles of FMU state for a stiff step pending past the communication point: ODE_AHEAD."""
    return 4 * nx + 3


def band_layout(sparsity: ca.Sparsity, nx: int) -> Band:
    """Order the unknowns by reverse Cuthill-McKee (scipy) on the symmetrized pattern: for the
    block-tridiagonal systems of a tray column this is a band of a few unknowns."""
    ne = sparsity.size1()
    rows, cols = (np.array(v, dtype=int) for v in sparsity.get_triplet())
    pattern = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(ne, ne)).tocsr()
    order = reverse_cuthill_mckee((pattern + pattern.T).tocsr(), symmetric_mode=True)
    where = np.empty(ne, dtype=int)
    where[order] = np.arange(ne)
    r, c = where[rows], where[cols]
    kl = int(max(0, (r - c).max(initial=0)))
    ku = int(max(0, (c - r).max(initial=0)))
    ld = 2 * kl + ku + 1
    pos = (kl + ku + r - c + c * ld).tolist()
    diag = [int(kl + ku + where[i] * ld) for i in range(nx)]
    return Band(ne, kl, ku, pos, diag, [int(where[i]) for i in range(nx)])


def _generate(funcs: Sequence[ca.Function], stem: str, prefix: str, out_dir: Path) -> Tuple[int, int, int]:
    """One C file with the functions, named prefix + name (their subfunctions, e.g. a function
    mapped over the stages, become static functions of the file); returns the largest sizes of
    their real work, arg[] and res[]."""
    gen = ca.CodeGenerator(f"{stem}.c", CODEGEN_OPTIONS)
    sizes = (0, 0, 0)
    for f in funcs:
        ins = f.mx_in() if f.is_a("MXFunction") else f.sx_in()
        f = ca.Function(prefix + f.name(), ins, f.call(ins, True, False))
        if f.sz_iw():
            raise RuntimeError(f"generated function {f.name()} needs integer work space; the model file has none")
        gen.add(f)
        sizes = tuple(max(a, b) for a, b in zip(sizes, (f.sz_w(), f.sz_arg(), f.sz_res())))
    gen.generate(str(out_dir) + "/")
    return sizes


def _c_array(name: str, values: Iterable[int]) -> str:
    items = [str(v) for v in values]
    lines = [",".join(items[k:k + 24]) for k in range(0, len(items), 24)]
    return f"static const int {name}[{len(items)}] = {{\n" + ",\n".join(lines) + "};\n"


def write_band_header(band: Band, stem: str, prefix: str, out_dir: Path) -> Path:
    P = prefix.rstrip("_").upper()
    text = (f"/* Generated by neurocosim build (python/neurocosim/fmubuild/plant_codegen.py): band layout\n"
            f" * of the Jacobian returned by {prefix}fjac, for fmus/common/ode_solvers.h. */\n"
            f"#ifndef {P}_BAND_H\n#define {P}_BAND_H\n\n#include \"ode_solvers.h\"\n\n"
            f"#define {P}_NE {band.ne}\n#define {P}_KL {band.kl}\n#define {P}_KU {band.ku}\n"
            f"#define {P}_JAC_NNZ {band.nnz}\n\n"
            + _c_array(f"{prefix}band_pos", band.pos) + _c_array(f"{prefix}band_diag", band.diag)
            + _c_array(f"{prefix}band_row", band.row)
            + f"static const OdeBand {prefix}band = {{{P}_NE, {P}_KL, {P}_KU, {P}_JAC_NNZ, {prefix}band_pos, "
              f"{prefix}band_diag, {prefix}band_row}};\n\n#endif\n")
    path = out_dir / f"{stem}_band.h"
    path.write_text(text)
    return path


def write_plant_c(funcs: Dict[str, ca.Function], stem: str, prefix: str, out_dir: Path) -> PlantCode:
    """<stem>.c/.h with funcs "ode" and "outputs", <stem>_jac.c/.h with "fjac" (whose last output
    is the Jacobian of [-f; F], ode_solvers.h; compiled apart, at -O1: fmu_builder) and
    <stem>_band.h. Function names get `prefix`."""
    out_dir.mkdir(parents=True, exist_ok=True)
    fjac = funcs["fjac"]
    nx = fjac.size1_in(0)
    jac_stem = stem + LIGHT_OPT_SUFFIX[:-2]
    sizes = [_generate([funcs["ode"], funcs["outputs"]], stem, prefix, out_dir),
             _generate([fjac], jac_stem, prefix, out_dir)]
    band = band_layout(fjac.sparsity_out(fjac.n_out() - 1), nx)
    write_band_header(band, stem, prefix, out_dir)
    files = [out_dir / f"{s}{ext}" for s in (stem, jac_stem) for ext in (".c", ".h")]
    return PlantCode(*(max(v) for v in zip(*sizes)), nx, band, files + [out_dir / f"{stem}_band.h"])


def plant_guid(generated: Iterable[Path], variables: List[Variable]) -> str:
    digest = hashlib.sha256()
    for path in generated:
        digest.update(path.read_bytes())
    digest.update(repr([(v.name, v.causality, v.start) for v in variables]).encode())
    return "{" + str(uuid.UUID(digest.hexdigest()[:32])) + "}"
