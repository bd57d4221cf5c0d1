"""Robots as data files: find them by name, load and validate a TOML DH table.

Every robot (the built-in ones in ``robots/data/`` and any instructor file) goes through
:func:`load_file`, which checks each field and raises :class:`RobotFileError` naming the
file, the line and the field.  See ``robots/data/planar2r.toml`` for a short, commented
example of the format.

>>> import robots
>>> {"planar2r", "puma560", "scara", "stanford", "ur5"} <= set(robots.names())
True
>>> robots.load("ur5").dh[2].a
-0.39225

An instructor's robot file (a course folder, ``--robot PATH.toml``) is made known by name with
:func:`register`; from then on :func:`load` and :func:`names` find it beside the built-in ones
(see ``lessons/course.py``, which registers and replaces the robots of a course folder):

>>> import dataclasses
>>> arm = dataclasses.replace(robots.load("planar2r"), path=None)
>>> robots.register(arm, "my_course/robots/planar2r.toml")
Traceback (most recent call last):
...
ValueError: robot name 'planar2r' is a built-in robot; rename the robot in my_course/robots/planar2r.toml
"""

from __future__ import annotations

import math
import re
import threading
import tomllib
from functools import lru_cache
from pathlib import Path
from typing import Any

from .expr import Formula, FormulaError, parse
from .model import CONVENTIONS, DHRow, LinkInertia, Robot, SingularityFactor, Visual

__all__ = ["DATA_DIR", "RobotFileError", "builtin_names", "load", "load_file", "names", "register", "registered",
           "unregister"]

DATA_DIR = Path(__file__).parent / "data"
_JOINTS = {"R": "R", "P": "P", "fixed": None}
_TOP_FIELDS = {"name", "title", "description", "angle_unit", "convention", "parameters", "dh", "home", "gravity",
               "links", "singularities", "visual", "references", "task_rows"}
_ROW_FIELDS = {"joint", "name", "theta", "d", "a", "alpha", "limits"}


class RobotFileError(ValueError):
    """A robot file that does not describe a valid robot; ``str()`` names file, line and field."""

    def __init__(self, path: Path | str, field: str, message: str, line: int | None = None):
        self.path, self.field, self.line, self.message = Path(path), field, line, message
        where = f"{path}:{line}" if line else f"{path}"
        super().__init__(f"{where}: {field}: {message}")


def builtin_names() -> list[str]:
    """Names of the built-in robots (the files in ``robots/data``), sorted.

    The folder is read once: it is the package's own data, and every tab that connects asks (its
    robot list), which made reading the folder 3 % of the server's work while a class connected."""
    return list(_builtin_names())


@lru_cache(maxsize=None)
def _builtin_names() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in DATA_DIR.glob("*.toml")))


_registered: dict[str, tuple[Robot, str]] = {}
"""Name -> (robot, where it came from) of the robots made known with :func:`register`."""
_registered_lock = threading.Lock()


def names() -> list[str]:
    """Names of every robot :func:`load` knows: the built-in ones and the registered ones, sorted."""
    with _registered_lock:
        extra = list(_registered)
    return sorted(set(builtin_names()) | set(extra))


def register(robot: Robot, source: str | Path | None = None) -> None:
    """Make ``robot`` known by its name, so ``load(robot.name)`` returns it (thread-safe).

    ``source`` says where it came from (a file path, for messages).  Registering a name again
    replaces the robot (a course file that was edited); a name of a built-in robot is refused
    with ``ValueError`` (nothing changes).  Objects already handed out are not touched: a tab
    showing the old robot keeps a consistent model.
    """
    if not isinstance(robot, Robot):
        raise TypeError(f"register() takes a Robot, got {type(robot).__name__}")
    where = str(source if source is not None else robot.path or "<memory>")
    if robot.name in builtin_names():
        if robot.path is not None:  # file:line of its name = ...
            raise RobotFileError(robot.path, "name", f"{robot.name!r} is the name of a built-in robot; choose another name",
                                 _name_line(robot.path))
        raise ValueError(f"robot name {robot.name!r} is a built-in robot; rename the robot in {where}")
    with _registered_lock:
        _registered[robot.name] = (robot, where)


def _name_line(path: Path) -> int | None:
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return None
    return next((i for i, ln in enumerate(lines, 1) if re.match(r"\s*name\s*=", ln)), None)


def unregister(name: str) -> None:
    """Forget the registered robot ``name`` (no error if it is not registered; built-ins stay)."""
    with _registered_lock:
        _registered.pop(name, None)


def registered() -> dict[str, str]:
    """Registered (non built-in) robot names -> where each came from."""
    with _registered_lock:
        return {name: where for name, (_robot, where) in sorted(_registered.items())}


def load(name: str) -> Robot:
    """The robot called ``name``: a built-in one (cached: the same object each time) or one made
    known with :func:`register`.

    Raises ``KeyError`` listing the known names.
    """
    with _registered_lock:
        hit = _registered.get(name)
    if hit is not None:
        return hit[0]
    if name not in builtin_names():
        raise KeyError(f"unknown robot {name!r}; known robots: {', '.join(names())}")
    return _load_builtin(name)


@lru_cache(maxsize=None)
def _load_builtin(name: str) -> Robot:
    return load_file(DATA_DIR / f"{name}.toml")


def load_file(path: str | Path) -> Robot:
    """Load and validate a robot TOML file.  Raises :class:`RobotFileError`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise RobotFileError(path, "file", f"cannot read: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        line = getattr(exc, "lineno", None)  # Python >= 3.14; before, only the message has it
        if line is None:
            found = re.search(r"at line (\d+)", str(exc))
            line = int(found.group(1)) if found else None
        raise RobotFileError(path, "toml", f"not valid TOML: {exc}", line) from None
    return _Loader(path, text, data).robot()


class _Loader:
    """Validates one parsed TOML document; knows how to find the line of a field."""

    def __init__(self, path: Path, text: str, data: dict[str, Any]):
        self.path, self.lines, self.data = path, text.splitlines(), data

    # -- error reporting -------------------------------------------------------------------
    def line_of(self, table: str | None, index: int | None, key: str | None) -> int | None:
        """Best-effort 1-based line of ``[[table]]`` number ``index`` (or ``[table]``), key ``key``."""
        start, end = 0, len(self.lines)
        if table is not None:
            header_hits = [i for i, ln in enumerate(self.lines)
                           if ln.split("#")[0].strip() in (f"[[{table}]]", f"[{table}]")]
            k = index or 0
            if k < len(header_hits):
                start = header_hits[k]
                end = next((i for i in range(start + 1, len(self.lines)) if self.lines[i].lstrip().startswith("[")), len(self.lines))
            else:
                inline = [i for i, ln in enumerate(self.lines) if ln.split("=")[0].strip() == table]
                return inline[0] + 1 if inline else None
        if key is None:
            return start + 1 if table is not None else None
        for i in range(start, end):
            if self.lines[i].split("=")[0].strip() == key:
                return i + 1
        return start + 1 if table is not None else None

    def fail(self, field: str, message: str, table: str | None = None, index: int | None = None, key: str | None = None):
        raise RobotFileError(self.path, field, message, self.line_of(table, index, key))

    # -- field readers ---------------------------------------------------------------------
    def require(self, table: dict, key: str, field: str, kind: type | tuple, where=(None, None)):
        if key not in table:
            self.fail(field, "missing (required)", where[0], where[1], None)
        value = table[key]
        if not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
            names_ = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
            self.fail(field, f"expected {names_}, got {type(value).__name__} {value!r}", where[0], where[1], key)
        return value

    def formula(self, raw: Any, field: str, allowed: set[str], where=(None, None, None)) -> tuple[Formula, str]:
        """A number or a formula text over ``allowed`` names; NaN/inf refused."""
        table, index, key = where
        if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
            self.fail(field, f"expected a number or a formula text, got {type(raw).__name__} {raw!r}", table, index, key)
        if isinstance(raw, float) and not math.isfinite(raw):
            self.fail(field, f"must be a finite number, got {raw}", table, index, key)
        text = str(raw) if isinstance(raw, str) else repr(raw)
        try:
            f = parse(text, allowed)
        except FormulaError as exc:
            self.fail(field, str(exc), table, index, key)
        return f, text

    def number(self, raw: Any, field: str, values: dict[str, float], allowed: set[str], where=(None, None, None), scale: float = 1.0) -> tuple[float, str]:
        f, text = self.formula(raw, field, allowed, where)
        try:
            value = float(f.evaluate(values)) * scale
        except FormulaError as exc:
            self.fail(field, str(exc), *where)
        if not math.isfinite(value):
            self.fail(field, f"evaluates to {value}, expected a finite number", *where)
        return value, text

    # -- the document ----------------------------------------------------------------------
    def robot(self) -> Robot:
        d = self.data
        unknown = set(d) - _TOP_FIELDS
        if unknown:
            self.fail(sorted(unknown)[0], f"unknown field (known: {', '.join(sorted(_TOP_FIELDS))})", None, None, sorted(unknown)[0])
        name = self.require(d, "name", "name", str)
        if not name.isidentifier():
            self.fail("name", f"must be a plain identifier like 'my_arm', got {name!r}", None, None, "name")
        title = d.get("title", name)
        unit = self.require(d, "angle_unit", "angle_unit", str)
        if unit not in ("deg", "rad"):
            self.fail("angle_unit", f"must be \"deg\" or \"rad\", got {unit!r}", None, None, "angle_unit")
        angle = math.pi / 180 if unit == "deg" else 1.0
        convention = d.get("convention", "standard")
        if convention not in CONVENTIONS:
            self.fail("convention", f"must be \"standard\" (Spong) or \"modified\" (Craig), got {convention!r}",
                      None, None, "convention")

        params_raw = d.get("parameters", {})
        if not isinstance(params_raw, dict):
            self.fail("parameters", "must be a table of name = number", "parameters")
        parameters: dict[str, float] = {}
        for key, value in params_raw.items():
            if not key.isidentifier() or key.startswith("_") or key in ("pi", "e") or key.startswith("q") and key[1:].isdigit():
                self.fail(f"parameters.{key}", "must be an identifier that is not pi, e or a joint name q1, q2, ...", "parameters", None, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                self.fail(f"parameters.{key}", f"default must be a finite number, got {value!r}", "parameters", None, key)
            parameters[key] = float(value)
        allowed = set(parameters)

        rows_raw = d.get("dh")
        if not isinstance(rows_raw, list) or not rows_raw:
            self.fail("dh", "at least one [[dh]] row is required", None, None, None)
        rows: list[DHRow] = []
        for i, row in enumerate(rows_raw):
            where = ("dh", i)
            label = f"dh[{i + 1}]"
            if not isinstance(row, dict):
                self.fail(label, "each row must be a table", *where)
            for key in set(row) - _ROW_FIELDS:
                self.fail(f"{label}.{key}", f"unknown field (known: {', '.join(sorted(_ROW_FIELDS))})", *where, key)
            jt = self.require(row, "joint", f"{label}.joint", str, where)
            if jt not in _JOINTS:
                self.fail(f"{label}.joint", f"unknown joint type {jt!r} (use \"R\", \"P\" or \"fixed\")", *where, "joint")
            entries, source = {}, {}
            for key in ("theta", "d", "a", "alpha"):
                if key not in row:
                    self.fail(f"{label}.{key}", "missing (required)", *where, None)
                scale = angle if key in ("theta", "alpha") else 1.0
                entries[key], src = self.number(row[key], f"{label}.{key}", parameters, allowed, (*where, key), scale)
                source[key] = src if scale == 1.0 or unit == "rad" else f"({src})*pi/180"
            limits = None
            if "limits" in row:
                lim = row["limits"]
                if not (isinstance(lim, list) and len(lim) == 2):
                    self.fail(f"{label}.limits", "must be [lower, upper]", *where, "limits")
                scale = angle if jt == "R" else 1.0
                lo = self.number(lim[0], f"{label}.limits", parameters, allowed, (*where, "limits"), scale)[0]
                hi = self.number(lim[1], f"{label}.limits", parameters, allowed, (*where, "limits"), scale)[0]
                if not lo < hi:
                    self.fail(f"{label}.limits", f"lower must be below upper, got {lim}", *where, "limits")
                if _JOINTS[jt] is None:
                    self.fail(f"{label}.limits", "a fixed row has no limits", *where, "limits")
                limits = (lo, hi)
            rows.append(DHRow(entries["theta"], entries["d"], entries["a"], entries["alpha"], _JOINTS[jt],
                              str(row.get("name", "")), limits, source))
        n = sum(1 for r in rows if r.joint)
        if n == 0:
            self.fail("dh", "the table has no joint (every row is fixed)", "dh", 0, None)

        home = self.vector(d.get("home", [0] * n), "home", n, parameters, allowed, rows, angle)
        gravity = gravity_src = None
        if "gravity" in d:
            g = d["gravity"]
            if not (isinstance(g, list) and len(g) == 3):
                self.fail("gravity", "must be a list of three entries [gx, gy, gz] in frame 0", None, None, "gravity")
            pairs = [self.number(x, "gravity", parameters, allowed, (None, None, "gravity")) for x in g]
            gravity = tuple(p[0] for p in pairs)
            gravity_src = tuple(p[1] for p in pairs)
        links = self.links(d.get("links"), len(rows), parameters, allowed)
        sings = self.singularities(d.get("singularities", []), [r.joint for r in rows if r.joint], parameters, allowed, angle)
        visual = self.visual(d.get("visual", {}), n)
        refs = d.get("references", [])
        if not isinstance(refs, list) or not all(isinstance(r, str) for r in refs):
            self.fail("references", "must be a list of texts", None, None, "references")
        task_rows = d.get("task_rows", ["vx", "vy", "vz", "wx", "wy", "wz"])
        valid_rows = ("vx", "vy", "vz", "wx", "wy", "wz")
        if not (isinstance(task_rows, list) and task_rows and all(r in valid_rows for r in task_rows)
                and len(set(task_rows)) == len(task_rows)):
            self.fail("task_rows", f"must be a list of distinct rows from {list(valid_rows)}", None, None, "task_rows")
        return Robot(name=name, task_rows=tuple(task_rows), title=str(title), description=str(d.get("description", "")), dh=tuple(rows),
                     parameters=parameters, home=home, gravity=gravity, gravity_source=gravity_src, links=links,
                     singularities=sings, visual=visual, references=tuple(refs), path=self.path,
                     convention=convention)

    def vector(self, raw, field, n, parameters, allowed, rows, angle) -> tuple[float, ...]:
        if not isinstance(raw, list) or len(raw) != n:
            self.fail(field, f"must list one value per joint ({n}): angles for revolute joints, metres for prismatic",
                      None, None, field)
        types = [r.joint for r in rows if r.joint]
        return tuple(self.number(x, field, parameters, allowed, (None, None, field), angle if t == "R" else 1.0)[0]
                     for x, t in zip(raw, types))

    def links(self, raw, count, parameters, allowed) -> tuple[LinkInertia, ...] | None:
        if raw is None:
            return None
        if not isinstance(raw, list) or len(raw) != count:
            self.fail("links", f"must have one [[links]] entry per DH row ({count}), got {len(raw) if isinstance(raw, list) else raw!r}", "links", 0, None)
        out = []
        for i, link in enumerate(raw):
            where = ("links", i)
            label = f"links[{i + 1}]"
            if not isinstance(link, dict):
                self.fail(label, "must be a table", *where)
            mass, mass_src = self.number(self.require(link, "mass", f"{label}.mass", (int, float, str), where),
                                         f"{label}.mass", parameters, allowed, (*where, "mass"))
            if mass < 0:
                self.fail(f"{label}.mass", f"must not be negative, got {mass}", *where, "mass")
            com_raw = self.require(link, "com", f"{label}.com", list, where)
            if len(com_raw) != 3:
                self.fail(f"{label}.com", "must be [x, y, z] in frame i", *where, "com")
            com = [self.number(x, f"{label}.com", parameters, allowed, (*where, "com")) for x in com_raw]
            inertia_raw = link.get("inertia", [0, 0, 0, 0, 0, 0])
            if not (isinstance(inertia_raw, list) and len(inertia_raw) == 6):
                self.fail(f"{label}.inertia", "must be [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] about the centre of mass, frame i axes", *where, "inertia")
            ixx, iyy, izz, ixy, ixz, iyz = (self.number(x, f"{label}.inertia", parameters, allowed, (*where, "inertia")) for x in inertia_raw)
            tensor = ((ixx[0], ixy[0], ixz[0]), (ixy[0], iyy[0], iyz[0]), (ixz[0], iyz[0], izz[0]))
            src = {"mass": mass_src, "com": tuple(c[1] for c in com),
                   "inertia": ((ixx[1], ixy[1], ixz[1]), (ixy[1], iyy[1], iyz[1]), (ixz[1], iyz[1], izz[1]))}
            out.append(LinkInertia(mass, tuple(c[0] for c in com), tensor, src))
        return tuple(out)

    def singularities(self, raw, types, parameters, allowed, angle) -> tuple[SingularityFactor, ...]:
        """``types``: "R"/"P" per joint; ``at`` is in the file's angle unit for revolute joints, metres for prismatic."""
        n = len(types)
        if not isinstance(raw, list):
            self.fail("singularities", "must be a list of [[singularities]] tables", None, None, "singularities")
        joint_names = {f"q{k + 1}" for k in range(n)}
        out = []
        for i, s in enumerate(raw):
            where = ("singularities", i)
            label = f"singularities[{i + 1}]"
            if not isinstance(s, dict):
                self.fail(label, "must be a table", *where)
            kind = self.require(s, "kind", f"{label}.kind", str, where)
            factor = self.require(s, "factor", f"{label}.factor", str, where)
            self.formula(factor, f"{label}.factor", allowed | joint_names, (*where, "factor"))
            at = s.get("at")
            if not (isinstance(at, list) and len(at) == n):
                self.fail(f"{label}.at", f"must give a configuration on the singularity ({n} joint values)", *where, "at")
            at_v = tuple(self.number(x, f"{label}.at", parameters, allowed, (*where, "at"), angle if t == "R" else 1.0)[0]
                         for x, t in zip(at, types))
            threshold = self.require(s, "threshold", f"{label}.threshold", (int, float), where)
            if not (math.isfinite(threshold) and threshold > 0):
                self.fail(f"{label}.threshold", f"must be a positive number, got {threshold!r}", *where, "threshold")
            out.append(SingularityFactor(kind=kind, factor=factor, label=str(s.get("label", factor)),
                                         unit=str(s.get("unit", "")), threshold=float(threshold),
                                         description=str(s.get("description", "")), at=at_v))
        return tuple(out)

    def visual(self, raw, n) -> Visual:
        if not isinstance(raw, dict):
            self.fail("visual", "must be a table", "visual")
        urdf = raw.get("urdf")
        radius = raw.get("link_radius", 0.04)
        if isinstance(radius, bool) or not isinstance(radius, (int, float)) or not math.isfinite(radius) or radius <= 0:
            self.fail("visual.link_radius", f"must be a positive number (metres), got {radius!r}", "visual", None, "link_radius")
        if urdf is None:
            return Visual(link_radius=float(radius))
        if not isinstance(urdf, str):
            self.fail("visual.urdf", f"must be a file name, got {urdf!r}", "visual", None, "urdf")
        path = (self.path.parent / urdf).resolve()
        if not path.is_file():
            self.fail("visual.urdf", f"file not found: {path}", "visual", None, "urdf")
        joint_map = raw.get("joints", [])
        if not (isinstance(joint_map, list) and all(isinstance(j, str) for j in joint_map)):
            self.fail("visual.joints", f"must be a list of URDF joint names, got {joint_map!r}", "visual", None, "joints")
        joint_map = tuple(joint_map)
        if len(joint_map) != n:
            self.fail("visual.joints", f"must name the {n} URDF joints in DH order", "visual", None, "joints")
        return Visual(urdf=path, base_link=str(raw.get("base_link", "")), tool_link=str(raw.get("tool_link", "")),
                      joint_map=joint_map)
