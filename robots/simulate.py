"""Integrate D(q) q̈ + C(q, q̇) q̇ + g(q) = τ forward in time, for a robot or a 2R drive.

The equations are compiled once (lambdify with common subexpressions, ``math`` backend, for the
symbolic route; :func:`robots.dynamics.numeric_dynamics` for arms too big to derive symbolically,
such as the UR5), then stepped at a fixed rate (1 kHz by default) with classical RK4 or
semi-implicit (symplectic) Euler.  Energy K + V is recorded so students can see it stay constant
with zero torque and no friction.

* :func:`simulate` is pure: it returns a :class:`Trajectory` of arrays.
* :class:`Simulator` is the stepping object for the app: ``advance(wall_seconds)`` runs as many
  fixed steps as fit, so the arm moves in real time whatever the frame rate.

>>> import robots
>>> traj = simulate(robots.load("planar2r"), [0.5, 0.0], duration=0.5)
>>> traj.q.shape, bool(abs(traj.energy[-1] - traj.energy[0]) < 1e-9)
((501, 2), True)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable, Mapping, Sequence

import numpy as np

from .model import Robot

__all__ = ["Model", "Simulator", "Trajectory", "compile_model", "simulate"]

#: Torque input: tau(t, q, qd) -> n joint forces (N m or N).
Torque = Callable[[float, Sequence[float], Sequence[float]], Sequence[float]]


@dataclass(frozen=True)
class Trajectory:
    """A simulated motion, one row per recorded instant."""

    t: np.ndarray
    """(T,) s."""
    q: np.ndarray
    """(T, n) joint positions."""
    qd: np.ndarray
    """(T, n) joint velocities."""
    tau: np.ndarray
    """(T, n) applied joint torques."""
    K: np.ndarray
    """(T,) kinetic energy, J."""
    V: np.ndarray
    """(T,) potential energy, J (0 with gravity off)."""

    @property
    def energy(self) -> np.ndarray:
        """(T,) K + V."""
        return self.K + self.V


@dataclass(frozen=True, eq=False)
class Model:
    """Compiled forward dynamics of one system with fixed parameter values."""

    name: str
    n: int
    forward: Callable[[list, list, list, bool], list]
    """(q, qd, tau, gravity) -> q̈ as a list."""
    energy: Callable[[list, list, bool], tuple[float, float]]
    """(q, qd, gravity) -> (K, V)."""


def _solve(D: list[list[float]], b: list[float]) -> list[float]:
    """D x = b for a small symmetric positive definite D (pure Python for n <= 3, numpy above)."""
    n = len(b)
    if n == 1:
        return [b[0] / D[0][0]]
    if n == 2:
        (a, c), (_, d) = D
        det = a * d - c * c
        return [(d * b[0] - c * b[1]) / det, (a * b[1] - c * b[0]) / det]
    return list(np.linalg.solve(np.array(D), np.array(b)))


def _symbolic_model(name, eom, values: Mapping) -> Model:
    import sympy as sp

    n = eom.n
    vals = {k: float(v) for k, v in values.items()}
    missing = (eom.D.free_symbols | eom.C.free_symbols | eom.g.free_symbols | sp.sympify(eom.V).free_symbols) \
        - set(eom.q) - set(eom.qd) - set(vals)
    if missing:
        raise ValueError(f"{name}: no value for {', '.join(sorted(map(str, missing)))}")
    qd = sp.Matrix(eom.qd)
    D = eom.D.xreplace(vals)
    h = (eom.C * qd).xreplace(vals)
    g = eom.g.xreplace(vals)
    K = (qd.T * eom.D * qd)[0, 0].xreplace(vals) / 2
    V = sp.sympify(eom.V).xreplace(vals)
    flat = [D[i, j] for i in range(n) for j in range(n)] + list(h) + list(g)
    fn = sp.lambdify([*eom.q, *eom.qd], flat, modules="math", cse=True)
    energy_fn = sp.lambdify([*eom.q, *eom.qd], [K, V], modules="math", cse=True)
    nn = n * n

    def forward(q, qd_, tau, gravity=True):
        out = fn(*q, *qd_)
        Dm = [out[i * n:(i + 1) * n] for i in range(n)]
        if gravity:
            b = [tau[k] - out[nn + k] - out[nn + n + k] for k in range(n)]
        else:
            b = [tau[k] - out[nn + k] for k in range(n)]
        return _solve(Dm, b)

    def energy(q, qd_, gravity=True):
        k_, v_ = energy_fn(*q, *qd_)
        return float(k_), (float(v_) if gravity else 0.0)

    return Model(name, n, forward, energy)


def _numeric_model(arm: Robot) -> Model:
    from .dynamics import numeric_dynamics

    dyn = numeric_dynamics(arm)

    def forward(q, qd, tau, gravity=True):
        return list(dyn.forward(q, qd, tau, gravity=gravity))

    def energy(q, qd, gravity=True):
        return dyn.energy(q, qd, gravity=gravity)

    return Model(arm.name, arm.n, forward, energy)


#: Arms with more joints than this use the numeric route (the UR5's symbolic D takes minutes to simplify).
SYMBOLIC_MAX_JOINTS = 3


def compile_model(system, values: Mapping | None = None) -> Model:
    """Forward dynamics of a Robot, a :class:`robots.drives.Drive`, a Derivation or an EulerLagrange.

    ``values``: parameter values, by name (Robot, Drive) or Symbol (EulerLagrange); the robot's or
    drive's defaults otherwise.  A bare EulerLagrange needs a value for every parameter.
    """
    if isinstance(system, Robot):
        if values:
            raise ValueError("a robot's parameters come from its file; load an edited file to change them")
        return _robot_model(system)
    from .dynamics import Derivation, EulerLagrange
    from .drives import Drive

    if isinstance(system, Drive):
        return _symbolic_model(system.name, system.eom, system.values(values))
    if isinstance(system, Derivation):
        from . import symbolic

        vals = symbolic.numeric_values(system.arm)
        syms = symbolic.parameter_symbols(system.arm)
        vals.update({syms[k]: v for k, v in (values or {}).items()})
        return _symbolic_model(system.arm.name, system.eom, vals)
    if isinstance(system, EulerLagrange):
        return _symbolic_model("equations", system, dict(values or {}))
    raise TypeError(f"cannot simulate a {type(system).__name__}: pass a Robot, Drive, Derivation or EulerLagrange")


@lru_cache(maxsize=None)
def _robot_model(arm: Robot) -> Model:
    if arm.n <= SYMBOLIC_MAX_JOINTS:
        from .dynamics import derive

        return compile_model(derive(arm))
    return _numeric_model(arm)


class Simulator:
    """Steps one system in time at a fixed rate; the app calls :meth:`advance` with wall-clock time.

    The state (t, q, q̇) lives here, by design: this is the one stateful object, and it is cheap
    to make a new one (the compiled model is cached per robot).

    >>> import robots
    >>> sim = Simulator(robots.load("planar2r"), [0.0, 0.0])
    >>> sim.advance(0.0105)        # 10 steps of 1 ms, the half step carried over
    10
    >>> round(sim.t, 6), sim.q[0] < 0       # released horizontally: it falls
    (0.01, True)
    """

    def __init__(self, system, q0: Sequence[float], qd0: Sequence[float] | None = None, *, dt: float = 1e-3,
                 torque: Torque | None = None, gravity: bool = True, method: str = "rk4",
                 values: Mapping | None = None, model: Model | None = None) -> None:
        self.model = model or compile_model(system, values)
        n = self.model.n
        if len(q0) != n or (qd0 is not None and len(qd0) != n):
            raise ValueError(f"{self.model.name}: expected {n} joint values")
        if method not in ("rk4", "euler"):
            raise ValueError(f"method must be 'rk4' or 'euler' (semi-implicit), got {method!r}")
        if not dt > 0:
            raise ValueError(f"dt must be positive, got {dt}")
        self.dt, self.method, self.gravity = float(dt), method, bool(gravity)
        self.torque = torque
        self.t = 0.0
        self.q = [float(x) for x in q0]
        self.qd = [float(x) for x in (qd0 if qd0 is not None else [0.0] * n)]
        self.tau = [0.0] * n
        self._carry = 0.0

    def _tau(self, t, q, qd) -> list[float]:
        if self.torque is None:
            return [0.0] * self.model.n
        out = self.torque(t, q, qd)
        return [float(x) for x in out]

    def step(self) -> None:
        """One fixed step of ``dt`` (torque held constant over the step, sampled at its start)."""
        f, g, h = self.model.forward, self.gravity, self.dt
        q, qd, t = self.q, self.qd, self.t
        tau = self._tau(t, q, qd)
        if self.method == "euler":
            a = f(q, qd, tau, g)
            qd = [v + h * x for v, x in zip(qd, a)]
            q = [p + h * v for p, v in zip(q, qd)]
        else:
            a1 = f(q, qd, tau, g)
            q2 = [p + 0.5 * h * v for p, v in zip(q, qd)]
            v2 = [v + 0.5 * h * x for v, x in zip(qd, a1)]
            a2 = f(q2, v2, tau, g)
            q3 = [p + 0.5 * h * v for p, v in zip(q, v2)]
            v3 = [v + 0.5 * h * x for v, x in zip(qd, a2)]
            a3 = f(q3, v3, tau, g)
            q4 = [p + h * v for p, v in zip(q, v3)]
            v4 = [v + h * x for v, x in zip(qd, a3)]
            a4 = f(q4, v4, tau, g)
            q = [p + h / 6 * (w1 + 2 * w2 + 2 * w3 + w4) for p, w1, w2, w3, w4 in zip(q, qd, v2, v3, v4)]
            qd = [v + h / 6 * (x1 + 2 * x2 + 2 * x3 + x4) for v, x1, x2, x3, x4 in zip(qd, a1, a2, a3, a4)]
        self.q, self.qd, self.tau = q, qd, tau
        self.t = t + h

    def advance(self, seconds: float, *, max_steps: int = 1000) -> int:
        """Run the steps that fit in ``seconds`` (the remainder carries over); returns how many ran.

        At most ``max_steps`` per call, so a stalled browser tab cannot freeze the server.
        """
        self._carry += seconds
        steps = min(int(self._carry / self.dt + 1e-9), max_steps)
        self._carry = max(self._carry - steps * self.dt, 0.0) if steps < max_steps else 0.0
        for _ in range(steps):
            self.step()
        return steps

    def energy(self) -> tuple[float, float]:
        """(K, V) now."""
        return self.model.energy(self.q, self.qd, self.gravity)

    def reset(self, q: Sequence[float], qd: Sequence[float] | None = None) -> None:
        """New initial state at t = 0."""
        self.q = [float(x) for x in q]
        self.qd = [float(x) for x in (qd if qd is not None else [0.0] * self.model.n)]
        self.t, self._carry = 0.0, 0.0


def simulate(system, q0: Sequence[float], qd0: Sequence[float] | None = None, *, duration: float,
             dt: float = 1e-3, torque: Torque | None = None, gravity: bool = True, method: str = "rk4",
             values: Mapping | None = None, record_every: int = 1) -> Trajectory:
    """Integrate from (q0, qd0) for ``duration`` seconds with fixed step ``dt``; pure (returns arrays).

    ``torque(t, q, qd)`` gives the joint forces (zero if None); ``gravity=False`` drops g(q) and V.
    Rows are recorded every ``record_every`` steps, the initial state included.
    """
    sim = Simulator(system, q0, qd0, dt=dt, torque=torque, gravity=gravity, method=method, values=values)
    steps = int(round(duration / dt))
    rows_t, rows_q, rows_qd, rows_tau, rows_k, rows_v = [], [], [], [], [], []

    def record():
        k, v = sim.energy()
        rows_t.append(sim.t)
        rows_q.append(sim.q)
        rows_qd.append(sim.qd)
        rows_tau.append(sim._tau(sim.t, sim.q, sim.qd))
        rows_k.append(k)
        rows_v.append(v)

    record()
    for i in range(1, steps + 1):
        sim.step()
        if i % record_every == 0:
            record()
    return Trajectory(t=np.array(rows_t), q=np.array(rows_q), qd=np.array(rows_qd), tau=np.array(rows_tau),
                      K=np.array(rows_k), V=np.array(rows_v))
