"""Forward-dynamics simulation for the Dynamics tab: a model, an RK4 step, a stoppable thread, a plot.

``D(q) q̈ + C(q, q̇) q̇ + g(q) = τ`` integrated with classical Runge-Kutta at 1 kHz
(``DT = 1e-3`` s) in a background thread; every ~1/30 s of wall time the thread hands the
state to a callback (the tab moves the arm there).  With τ = 0 and no friction the total energy
K + V is conserved: the plot shows it and its drift (RK4 at 1 kHz: ~1e-9 relative over seconds).

Models: :func:`model_from_derivation` (lambdified once from a symbolic derivation, ~10 us per
evaluation: the 2R arms) or :func:`model_from_robot` (``robots.dynamics.numeric_dynamics``:
the UR5, slower than real time on a shared 2-core machine: the real-time factor is reported).
"""

from __future__ import annotations

import html
import math
import threading
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

__all__ = ["DT", "Frame", "SimModel", "Simulator", "energy_svg", "model_from_derivation", "model_from_robot",
           "rk4_step"]

DT = 1e-3
"""Integration step, s (1 kHz)."""
FRAME_S = 1 / 30
"""Wall time between pose updates, s (~30 Hz)."""
HISTORY = 900
"""Energy samples kept for the plot (30 s at 30 Hz)."""


@dataclass(frozen=True, eq=False)
class SimModel:
    """What the integrator needs: D(q), C q̇ + g, and the energies; all numpy, no sympy."""

    n: int
    mass_matrix: Callable[[np.ndarray], np.ndarray]
    """q -> (n, n) D(q)."""
    coriolis: Callable[[np.ndarray, np.ndarray], np.ndarray]
    """(q, q̇) -> (n,) C(q, q̇) q̇."""
    gravity: Callable[[np.ndarray], np.ndarray]
    """q -> (n,) g(q)."""
    potential: Callable[[np.ndarray], float]
    """q -> V(q), J."""
    label: str = ""
    terms: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
    """Optional (q, q̇) -> (D, C q̇, g) in one call (faster than the three above)."""

    def accel(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, *, gravity: bool = True,
              friction: float = 0.0) -> np.ndarray:
        """(n,) q̈ = D⁻¹ (τ - C q̇ - g - b q̇)."""
        if self.terms is not None:
            D, cqd, g = self.terms(q, qd)
        else:
            D, cqd, g = self.mass_matrix(q), self.coriolis(q, qd), self.gravity(q)
        rhs = tau - cqd - friction * qd
        if gravity:
            rhs = rhs - g
        return _solve(D, rhs)

    def energy(self, q: np.ndarray, qd: np.ndarray, *, gravity: bool = True) -> tuple[float, float]:
        """(K, V) = (½ q̇ᵀ D q̇, V(q) or 0 without gravity)."""
        K = 0.5 * float(qd @ self.mass_matrix(q) @ qd)
        return K, (float(self.potential(q)) if gravity else 0.0)


def _solve(D: np.ndarray, b: np.ndarray) -> np.ndarray:
    """D x = b; closed form for n <= 2 (np.linalg.solve costs ~20-70 us of overhead on a 2 x 2)."""
    n = b.shape[0]
    if n == 1:
        return b / D[0, 0]
    if n == 2:
        a, c, d, e = float(D[0, 0]), float(D[0, 1]), float(D[1, 0]), float(D[1, 1])
        det = a * e - c * d
        if det == 0.0 or not math.isfinite(det):
            raise FloatingPointError("D(q) is singular here: the model is not physical")
        b0, b1 = float(b[0]), float(b[1])
        return np.array([(e * b0 - c * b1) / det, (a * b1 - d * b0) / det])
    return np.linalg.solve(D, b)


def rk4_step(model: SimModel, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, dt: float = DT, *,
             gravity: bool = True, friction: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """One classical Runge-Kutta step of (q, q̇) -> (q, q̇) after dt seconds.

    >>> m = SimModel(1, lambda q: np.eye(1), lambda q, qd: np.zeros(1), lambda q: q.copy(), lambda q: 0.5 * q @ q)
    >>> q, qd = np.array([1.0]), np.zeros(1)             # unit spring: q(t) = cos t
    >>> for _ in range(1000): q, qd = rk4_step(m, q, qd, np.zeros(1))
    >>> bool(abs(q[0] - math.cos(1.0)) < 1e-9)
    True
    """
    def f(q_, qd_):
        return qd_, model.accel(q_, qd_, tau, gravity=gravity, friction=friction)

    k1q, k1v = f(q, qd)
    k2q, k2v = f(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
    k3q, k3v = f(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
    k4q, k4v = f(q + dt * k3q, qd + dt * k3v)
    return (q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))


def model_from_derivation(eom, values: dict[str, float], label: str = "") -> SimModel:
    """Lambdify D, C q̇, g and V of a ``robots.dynamics.EulerLagrange`` once (parameters fixed)."""
    import sympy as sp  # noqa: PLC0415

    subs = {}
    for e in (eom.D, eom.C, eom.g, sp.Matrix([eom.V])):
        for s in e.free_symbols:
            if s.name in values:
                subs[s] = float(values[s.name])
    q, qd = list(eom.q), list(eom.qd)
    n = len(q)
    D = sp.Matrix(eom.D).xreplace(subs)
    Cqd = (sp.Matrix(eom.C) * sp.Matrix(qd)).xreplace(subs)
    g = sp.Matrix(eom.g).xreplace(subs)
    V = sp.sympify(eom.V).xreplace(subs)
    left = (D.free_symbols | Cqd.free_symbols | g.free_symbols | V.free_symbols) - set(q) - set(qd)
    if left:
        raise ValueError("simulation needs a value for: " + ", ".join(sorted(s.name for s in left)))
    fD = sp.lambdify(q, D, modules="numpy", cse=True)
    fC = sp.lambdify(q + qd, Cqd, modules="numpy", cse=True)
    fg = sp.lambdify(q, g, modules="numpy", cse=True)
    fV = sp.lambdify(q, V, modules="math", cse=True)
    flat = list(D) + list(Cqd) + list(g)
    f_all = sp.lambdify(q + qd, flat, modules="math", cse=True)   # one call, plain floats: ~10x faster

    def terms(q_, qd_):
        out = np.array(f_all(*q_.tolist(), *qd_.tolist()), dtype=float)
        return out[: n * n].reshape(n, n), out[n * n: n * n + n], out[n * n + n:]

    return SimModel(
        n,
        lambda q_: np.asarray(fD(*q_), dtype=float).reshape(n, n),
        lambda q_, qd_: np.asarray(fC(*q_, *qd_), dtype=float).reshape(n),
        lambda q_: np.asarray(fg(*q_), dtype=float).reshape(n),
        lambda q_: float(fV(*q_)),
        label,
        terms,
    )


def model_from_robot(arm) -> SimModel:
    """Numeric D, C, g of any robot with mass data (``robots.dynamics.numeric_dynamics``)."""
    from robots import dynamics  # noqa: PLC0415

    dyn = dynamics.numeric_dynamics(arm)

    def potential(q):
        return dyn.energy(q, np.zeros(arm.n))[1]

    return SimModel(arm.n, dyn.D, lambda q, qd: dyn.C(q, qd) @ qd, dyn.g, potential, arm.title)


@dataclass(frozen=True)
class Frame:
    """The state handed to the tab about 30 times a second."""

    t: float
    """Simulated time, s."""
    q: np.ndarray
    qd: np.ndarray
    K: float
    V: float
    realtime: float
    """Simulated seconds per wall second over the last frame (1.0: real time)."""

    @property
    def E(self) -> float:
        return self.K + self.V


class Simulator:
    """A stoppable integration thread.  ``play()`` starts or resumes, ``pause()``, ``reset(q)``, ``stop()``.

    The torques (``tau``), ``gravity`` and ``friction`` may be changed while it runs.  The thread
    also ends when ``alive_check()`` returns False (checked at least every 0.2 s, paused or not).  ``advance(s)``
    integrates synchronously (for tests and for a paused single step).  ``on_frame(frame)`` is called
    from the thread at ~30 Hz while playing; its exceptions stop the thread and go to ``on_error``.
    """

    def __init__(self, model: SimModel, q0: Sequence[float], *, on_frame: Callable[[Frame], None] | None = None,
                 on_error: Callable[[BaseException], None] | None = None, dt: float = DT,
                 alive_check: Callable[[], bool] | None = None):
        self.model = model
        self.alive_check = alive_check
        """Called about every 0.2 s even while paused; False ends the thread (e.g. the browser tab closed)."""
        self.dt = dt
        self.on_frame = on_frame
        self.on_error = on_error
        self.tau = np.zeros(model.n)
        self.gravity = True
        self.friction = 0.0
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._playing = False
        self._thread: threading.Thread | None = None
        self.history: list[tuple[float, float, float]] = []
        """(t, K, V) samples, at most HISTORY."""
        self.reset(q0)

    # -- state
    def reset(self, q0: Sequence[float], qd0: Sequence[float] | None = None) -> Frame:
        with self._lock:
            self.q = np.array(q0, dtype=float)
            self.qd = np.zeros(self.model.n) if qd0 is None else np.array(qd0, dtype=float)
            self.t = 0.0
            self.history = []
            frame = self._frame(1.0)
            self.e0 = frame.E
            """Total energy at the last reset, J (the drift reference)."""
        return frame

    @property
    def playing(self) -> bool:
        return self._playing

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def advance(self, seconds: float) -> Frame:
        """Integrate ``seconds`` of simulated time now (in the caller's thread)."""
        steps = max(1, int(round(seconds / self.dt)))
        with self._lock:
            for _ in range(steps):
                self._step()
            return self._frame(1.0)

    def _step(self) -> None:
        self.q, self.qd = rk4_step(self.model, self.q, self.qd, self.tau, self.dt, gravity=self.gravity,
                                   friction=self.friction)
        self.t += self.dt
        if not (np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.qd))):
            raise FloatingPointError("the simulation diverged (non-finite state); press Reset")

    def _frame(self, realtime: float) -> Frame:
        K, V = self.model.energy(self.q, self.qd, gravity=self.gravity)
        self.history.append((self.t, K, V))
        if len(self.history) > HISTORY:
            del self.history[: len(self.history) - HISTORY]
        return Frame(self.t, self.q.copy(), self.qd.copy(), K, V, realtime)

    # -- thread
    def play(self) -> None:
        self._playing = True
        if not self.alive:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="dynamics-sim", daemon=True)
            self._thread.start()
        self._wake.set()

    def pause(self) -> None:
        self._playing = False

    def stop(self, timeout: float = 2.0) -> None:
        """End the thread (returns when it has ended, or after ``timeout``)."""
        self._playing = False
        self._stop.set()
        self._wake.set()
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)

    def _run(self) -> None:
        last_wall, last_t = time.perf_counter(), self.t
        try:
            while not self._stop.is_set():
                if self.alive_check is not None and not self.alive_check():
                    self._playing = False
                    break
                if not self._playing:
                    self._wake.wait(0.2)
                    self._wake.clear()
                    last_wall, last_t = time.perf_counter(), self.t
                    continue
                wall0 = time.perf_counter()
                deadline = wall0 + FRAME_S
                with self._lock:
                    target = self.t + FRAME_S
                    while self.t < target - 0.5 * self.dt and time.perf_counter() < deadline:
                        self._step()
                    now = time.perf_counter()
                    # simulated seconds per wall second since the previous frame (sleep included)
                    frame = self._frame((self.t - last_t) / max(now - last_wall, 1e-9))
                    last_wall, last_t = now, self.t
                if self.on_frame is not None and not self._stop.is_set():
                    self.on_frame(frame)
                rest = deadline - time.perf_counter()
                if rest > 0:
                    self._stop.wait(rest)
        except Exception as exc:  # noqa: BLE001 - reported, never raised into the UI
            self._playing = False
            if self.on_error is not None:
                self.on_error(exc)


def energy_svg(history: Sequence[tuple[float, float, float]], *, e0: float | None = None, width: int = 330,
               height: int = 150) -> str:
    """A small inline SVG of K, V and E = K + V over time, with E's drift from ``e0`` (default: the first sample)."""
    if len(history) < 2:
        return "<div style='font-size:0.85em;color:#666'>Energy plot: press Play.</div>"
    arr = np.asarray(history, dtype=float)
    t, K, V = arr[:, 0], arr[:, 1], arr[:, 2]
    E = K + V
    lo = float(min(K.min(), V.min(), E.min()))
    hi = float(max(K.max(), V.max(), E.max()))
    if hi - lo < 1e-12:
        hi, lo = hi + 0.5, lo - 0.5
    pad_l, pad_r, pad_t, pad_b = 44, 8, 8, 18
    w, h = width - pad_l - pad_r, height - pad_t - pad_b
    t0, t1 = float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0

    def pts(y):
        xs = pad_l + (t - t0) / (t1 - t0) * w
        ys = pad_t + (hi - y) / (hi - lo) * h
        return " ".join(f"{x:.1f},{yy:.1f}" for x, yy in zip(xs, ys))

    ref = float(E[0]) if e0 is None else float(e0)
    drift = float(E[-1] - ref)
    rel = abs(drift) / max(abs(ref), float(np.max(np.abs(K))), 1e-12)
    lines = [
        f"<polyline fill='none' stroke='#1e88e5' stroke-width='1' points='{pts(K)}'/>",
        f"<polyline fill='none' stroke='#43a047' stroke-width='1' points='{pts(V)}'/>",
        f"<polyline fill='none' stroke='#111' stroke-width='2' points='{pts(E)}'/>",
    ]
    axis = (f"<line x1='{pad_l}' y1='{pad_t}' x2='{pad_l}' y2='{pad_t + h}' stroke='#999'/>"
            f"<line x1='{pad_l}' y1='{pad_t + h}' x2='{pad_l + w}' y2='{pad_t + h}' stroke='#999'/>"
            f"<text x='{pad_l - 4}' y='{pad_t + 8}' font-size='9' text-anchor='end'>{hi:.3g}</text>"
            f"<text x='{pad_l - 4}' y='{pad_t + h}' font-size='9' text-anchor='end'>{lo:.3g}</text>"
            f"<text x='{pad_l}' y='{height - 4}' font-size='9'>{t0:.1f} s</text>"
            f"<text x='{pad_l + w}' y='{height - 4}' font-size='9' text-anchor='end'>{t1:.1f} s</text>")
    legend = ("<span style='color:#111;font-weight:700'>E = K + V</span> · <span style='color:#1e88e5'>K</span> · "
              "<span style='color:#43a047'>V</span> [J]")
    since = "the start" if e0 is not None else f"{t0:.1f} s"
    note = html.escape(f"E drift since {since}: {drift:+.2e} J (relative {rel:.1e})")
    return (f"<div style='font-size:0.8em'>{legend}<svg width='{width}' height='{height}' "
            f"viewBox='0 0 {width} {height}' xmlns='http://www.w3.org/2000/svg' role='img' "
            f"aria-label='energy over time'>{axis}{''.join(lines)}</svg><div>{note}</div></div>")


def wrap_angles(q: np.ndarray, joint_types: Sequence[str]) -> np.ndarray:
    """Revolute joints wrapped to [-π, π) (the simulated arm may spin; the sliders show one turn)."""
    out = np.array(q, dtype=float)
    for k, kind in enumerate(joint_types):
        if kind == "R":
            out[k] = (out[k] + math.pi) % (2 * math.pi) - math.pi
    return out
