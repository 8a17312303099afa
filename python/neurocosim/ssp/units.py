"""Unit algebra of ssc:Unit / fmi:Unit: dimension check and the affine conversion between units.

A unit is defined by its SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) and
value_SI = factor * value + offset. Two units convert into each other iff their exponents are
equal; then  y = (f_a / f_b) * x + (o_a - o_b) / f_b.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Optional, Sequence

from .model import BASE_UNIT_EXPONENTS, BaseUnit, Unit


@dataclass(frozen=True)
class Affine:
    """y = factor * x + offset."""
    factor: float = 1.0
    offset: float = 0.0

    @property
    def is_identity(self) -> bool:
        return self.factor == 1.0 and self.offset == 0.0

    def then(self, other: "Affine") -> "Affine":
        """First self, then other."""
        return Affine(other.factor * self.factor, other.factor * self.offset + other.offset)

    def __call__(self, x: float) -> float:
        return self.factor * x + self.offset


IDENTITY = Affine()


def dimension(unit: Unit) -> str:
    """The SI dimension of `unit` as text, e.g. "mol s^-1" (or "1" for dimensionless)."""
    parts = []
    for k in BASE_UNIT_EXPONENTS:
        e = getattr(unit.base_unit, k)
        if e:
            parts.append(k if e == 1 else f"{k}^{e}")
    return " ".join(parts) or "1"


def describe(unit: Unit) -> str:
    """ "lbmol/h [mol s^-1, factor 0.126]" for messages."""
    bu = unit.base_unit
    extra = ""
    if bu.factor != 1.0:
        extra += f", factor {bu.factor:g}"
    if bu.offset != 0.0:
        extra += f", offset {bu.offset:g}"
    return f"{unit.name!r} [{dimension(unit)}{extra}]"


def same_dimension(a: Unit, b: Unit) -> bool:
    return a.base_unit.exponents == b.base_unit.exponents


def conversion(a: Unit, b: Unit) -> Optional[Affine]:
    """The conversion from unit `a` to unit `b`, or None when their dimensions differ."""
    if not same_dimension(a, b):
        return None
    fa, oa = a.base_unit.factor, a.base_unit.offset
    fb, ob = b.base_unit.factor, b.base_unit.offset
    if fa == fb and oa == ob:
        return IDENTITY
    return Affine(fa / fb, (oa - ob) / fb)


def from_fmpy(unit) -> Unit:
    """Our `Unit` from an fmpy `model_description.Unit` (fmi2/fmi3 UnitDefinitions)."""
    bu = getattr(unit, "baseUnit", None)
    if bu is None:
        return Unit(unit.name, BaseUnit())
    return Unit(unit.name, BaseUnit(**{k: int(getattr(bu, k, 0) or 0) for k in BASE_UNIT_EXPONENTS},
                                    factor=float(getattr(bu, "factor", 1.0) or 1.0),
                                    offset=float(getattr(bu, "offset", 0.0) or 0.0)))


def find_unit(name: str, *tables: Optional[Iterable[Unit]]) -> Optional[Unit]:
    """The first definition of `name` in the tables (in order: e.g. .ssv Units, SSD Units, FMU)."""
    for table in tables:
        if not table:
            continue
        for u in table:
            if u.name == name:
                return u
    return None


def unit_conversion(from_name: Optional[str], to_name: Optional[str],
                    from_tables: Sequence[Optional[Iterable[Unit]]],
                    to_tables: Sequence[Optional[Iterable[Unit]]]):
    """Resolve the conversion between two unit names.

    Returns ``(Affine, None)`` on success (identity when a unit is missing or the names are
    equal) or ``(None, reason)`` when the units cannot be converted (different dimension, or a
    unit with no definition anywhere).
    """
    if from_name is None or to_name is None or from_name == to_name:
        return IDENTITY, None
    ua = find_unit(from_name, *from_tables)
    ub = find_unit(to_name, *to_tables)
    missing = [n for n, u in ((from_name, ua), (to_name, ub)) if u is None]
    if missing:
        return None, (f"unit {', '.join(repr(m) for m in missing)} has no definition (neither in "
                      f"the SSD/SSV Units nor in the FMU's UnitDefinitions), so {from_name!r} "
                      f"cannot be converted to {to_name!r}")
    conv = conversion(ua, ub)
    if conv is None:
        return None, (f"unit {describe(ua)} cannot be converted to {describe(ub)}: different "
                      f"dimensions")
    return conv, None
