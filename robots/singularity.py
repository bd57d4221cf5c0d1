"""Which singularity is the arm near?  The factors of det J, evaluated at ``q``.

Each robot file lists the factors of its det J (``[[singularities]]``), e.g. for the UR5
``sin(q3)`` (elbow), ``sin(q5)`` (wrist) and ``a2 c2 + a3 c23 + d5 s234`` (shoulder).
``tests/test_symbolic.py`` checks that their product is the symbolically derived det J.

>>> import robots
>>> arm = robots.load("ur5")
>>> [(r.kind, r.near) for r in robots.singularities(arm, [0, -1.2, 1.0, -1.4, 0.0, 0])]
[('elbow', False), ('wrist', True), ('shoulder', False)]
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Sequence

from .expr import parse
from .model import Robot, SingularityFactor

__all__ = ["SingularityReading", "singularities"]


@dataclass(frozen=True)
class SingularityReading:
    """One factor of det J at one configuration."""

    kind: str
    """"elbow", "wrist", "shoulder", ..."""
    label: str
    """How the factor is written: "sin q5"."""
    value: float
    """The factor's value at q (unit ``unit``)."""
    unit: str
    distance: float
    """|value|: how far from this singularity, in the factor's unit."""
    near: bool
    """|value| < the factor's threshold."""
    factor: SingularityFactor

    @property
    def message(self) -> str:
        """ "wrist singularity: sin q5 = 0.01" """
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.kind} singularity: {self.label} = {self.value:.3g}{unit}"


def singularities(arm: Robot, q: Sequence[float]) -> list[SingularityReading]:
    """Every declared singularity factor of ``arm`` evaluated at ``q`` (radians)."""
    values = [float(x) for x in q]
    if len(values) != arm.n:
        raise ValueError(f"{arm.name}: expected {arm.n} joint values, got {len(values)}")
    out = []
    for factor, fn in zip(arm.singularities, _factor_functions(arm)):
        v = fn(*values)
        out.append(SingularityReading(factor.kind, factor.label, v, factor.unit, abs(v), abs(v) < factor.threshold, factor))
    return out


@lru_cache(maxsize=None)
def _factor_functions(arm: Robot) -> tuple[Callable[..., float], ...]:
    joints = tuple(f"q{k + 1}" for k in range(arm.n))
    fns = []
    for s in arm.singularities:
        formula = parse(s.factor, set(arm.parameters) | set(joints))
        f = formula.compile(tuple(arm.parameters) + joints)
        params = tuple(arm.parameters.values())
        fns.append(lambda *q, f=f, params=params: f(*params, *q))
    return tuple(fns)
