"""Robot files: bad tables are refused with a RobotFileError naming file, line and field; good ones load.

Each bad case is a small TOML text whose offending line is marked ``# <-``: the error must name
that line (``path:line: field: ...``).  A hypothesis test throws random values into every field
and checks that nothing but RobotFileError ever escapes the loader.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robots
from robots import RobotFileError

DATA = Path(__file__).parent / "data"

GOOD = """\
name = "arm"
angle_unit = "deg"
home = [0, 0.1]

[parameters]
l1 = 0.5

[[dh]]
joint = "R"
theta = 0
d = 0
a = "l1"
alpha = 0
limits = [-90, 90]

[[dh]]
joint = "P"
theta = 0
d = 0
a = 0
alpha = -90
limits = [0, 0.5]
"""


def write(tmp_path: Path, text: str, name: str = "robot.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def marked_line(text: str) -> int | None:
    for i, line in enumerate(text.splitlines(), start=1):
        if "# <-" in line:
            return i
    return None


def replace(old: str, new: str, text: str = GOOD, count: int = 1) -> str:
    assert old in text, old
    return text.replace(old, new, count)


def drop(line: str, text: str = GOOD) -> str:
    assert line + "\n" in text, line
    return text.replace(line + "\n", "", 1)


# (id, text, field named in the error, words the message must contain)
BAD = [
    ("type-name", replace('name = "arm"', 'name = 3  # <-'), "name", "expected str"),
    ("type-entry", replace('a = "l1"', "a = true  # <-"), "dh[1].a", "expected a number or a formula"),
    ("type-entry-list", replace('a = "l1"', "a = [1, 2]  # <-"), "dh[1].a", "expected a number or a formula"),
    ("type-joint", replace('joint = "R"', "joint = 1  # <-"), "dh[1].joint", "expected str"),
    ("type-parameter", replace("l1 = 0.5", 'l1 = "long"  # <-'), "parameters.l1", "finite number"),
    ("type-row", replace("home = [0, 0.1]", "home = [0, 0.1]\ndh = [1, 2]  # <-", GOOD.split("[[dh]]")[0]), "dh[1]", "must be a table"),
    ("missing-alpha", GOOD.replace('[[dh]]\njoint = "R"', '[[dh]]  # <-\njoint = "R"', 1)
     .replace("alpha = 0\nlimits = [-90, 90]", "limits = [-90, 90]"), "dh[1].alpha", "missing"),
    ("missing-joint", GOOD.replace('[[dh]]\njoint = "P"\n', '[[dh]]  # <-\n'), "dh[2].joint", "missing"),
    ("nan-entry", replace("d = 0", "d = nan  # <-"), "dh[1].d", "finite"),
    ("inf-entry", replace("d = 0", "d = -inf  # <-"), "dh[1].d", "finite"),
    ("nan-parameter", replace("l1 = 0.5", "l1 = nan  # <-"), "parameters.l1", "finite"),
    ("nan-home", replace("home = [0, 0.1]", "home = [nan, 0.1]  # <-"), "home", "finite"),
    ("overflow-formula", replace('a = "l1"', 'a = "exp(1000)"  # <-'), "dh[1].a", ""),
    ("division-by-zero", replace('a = "l1"', 'a = "l1/0"  # <-'), "dh[1].a", "cannot evaluate"),
    ("unknown-joint-type", replace('joint = "R"', 'joint = "S"  # <-'), "dh[1].joint", "unknown joint type 'S'"),
    ("unknown-name", replace('a = "l1"', 'a = "L1"  # <-'), "dh[1].a", "unknown name 'L1'"),
    ("unknown-name-q", replace('a = "l1"', 'a = "q1"  # <-'), "dh[1].a", "unknown name 'q1'"),
    ("unknown-function", replace('a = "l1"', 'a = "cosh2(l1)"  # <-'), "dh[1].a", "unknown function"),
    ("attribute", replace('a = "l1"', 'a = "l1.real"  # <-'), "dh[1].a", "attribute"),
    ("dunder", replace('a = "l1"', "a = \"__import__('os')\"  # <-"), "dh[1].a", "'_'"),
    ("syntax", replace('a = "l1"', 'a = "l1 +"  # <-'), "dh[1].a", "not a formula"),
    ("limits-reversed", replace("limits = [-90, 90]", "limits = [90, -90]  # <-"), "dh[1].limits", "lower must be below upper"),
    ("limits-equal", replace("limits = [0, 0.5]", "limits = [0.5, 0.5]  # <-"), "dh[2].limits", "lower must be below upper"),
    ("limits-short", replace("limits = [-90, 90]", "limits = [90]  # <-"), "dh[1].limits", "[lower, upper]"),
    ("limits-type", replace("limits = [-90, 90]", 'limits = "wide"  # <-'), "dh[1].limits", "[lower, upper]"),
    ("limits-nan", replace("limits = [-90, 90]", "limits = [nan, 90]  # <-"), "dh[1].limits", "finite"),
    ("limits-name", replace("limits = [-90, 90]", 'limits = ["-big", 90]  # <-'), "dh[1].limits", "unknown name 'big'"),
    ("home-short", replace("home = [0, 0.1]", "home = [0]  # <-"), "home", "one value per joint (2)"),
    ("home-long", replace("home = [0, 0.1]", "home = [0, 0, 0]  # <-"), "home", "one value per joint (2)"),
    ("home-type", replace("home = [0, 0.1]", 'home = "zero"  # <-'), "home", "one value per joint (2)"),
    ("unknown-top-field", replace('name = "arm"', 'name = "arm"\ncolour = "red"  # <-'), "colour", "unknown field"),
    ("unknown-row-field", replace('a = "l1"', 'a = "l1"\noffset = 3  # <-'), "dh[1].offset", "unknown field"),
    ("bad-name", replace('name = "arm"', 'name = "my arm"  # <-'), "name", "identifier"),
    ("angle-unit", replace('angle_unit = "deg"', 'angle_unit = "grad"  # <-'), "angle_unit", '"deg" or "rad"'),
    ("parameter-named-pi", replace("l1 = 0.5", "l1 = 0.5\npi = 3  # <-"), "parameters.pi", "not pi"),
    ("parameter-named-q2", replace("l1 = 0.5", "l1 = 0.5\nq2 = 3  # <-"), "parameters.q2", "joint name"),
    ("all-fixed", GOOD.replace('joint = "R"', 'joint = "fixed"').replace('joint = "P"', 'joint = "fixed"')
     .replace("limits = [-90, 90]\n", "").replace("limits = [0, 0.5]\n", "").replace("home = [0, 0.1]\n", "")
     .replace("[[dh]]", "[[dh]]  # <-", 1), "dh", "no joint"),
    ("limits-on-fixed", replace('joint = "P"', 'joint = "fixed"').replace("home = [0, 0.1]", "home = [0]")
     .replace("limits = [0, 0.5]", "limits = [0, 0.5]  # <-"), "dh[2].limits", "fixed row"),
    ("gravity-short", replace("home = [0, 0.1]", "home = [0, 0.1]\ngravity = [0, -9.81]  # <-"), "gravity", "three entries"),
    ("task-rows", replace("home = [0, 0.1]", 'home = [0, 0.1]\ntask_rows = ["vx", "vq"]  # <-'), "task_rows", "distinct rows"),
    ("links-count", GOOD + '\n[[links]]  # <-\nmass = 1\ncom = [0, 0, 0]\n', "links", "one [[links]] entry per DH row (2)"),
    ("links-negative-mass", GOOD + '\n[[links]]\nmass = 1\ncom = [0, 0, 0]\n\n[[links]]\nmass = -2  # <-\ncom = [0, 0, 0]\n', "links[2].mass", "negative"),
    ("links-com", GOOD + '\n[[links]]\nmass = 1\ncom = [0, 0]  # <-\n\n[[links]]\nmass = 2\ncom = [0, 0, 0]\n', "links[1].com", "[x, y, z]"),
    ("links-missing-mass", GOOD + '\n[[links]]  # <-\ncom = [0, 0, 0]\n\n[[links]]\nmass = 2\ncom = [0, 0, 0]\n', "links[1].mass", "missing"),
    ("links-inertia", GOOD + '\n[[links]]\nmass = 1\ncom = [0, 0, 0]\ninertia = [1, 1, 1]  # <-\n\n[[links]]\nmass = 2\ncom = [0, 0, 0]\n', "links[1].inertia", "Ixx, Iyy, Izz"),
    ("links-name", GOOD + '\n[[links]]\nmass = "m1"  # <-\ncom = [0, 0, 0]\n\n[[links]]\nmass = 2\ncom = [0, 0, 0]\n', "links[1].mass", "unknown name 'm1'"),
    ("singularity-at", GOOD + '\n[[singularities]]\nkind = "elbow"\nfactor = "sin(q2)"\nthreshold = 0.1\nat = [0]  # <-\n', "singularities[1].at", "2 joint values"),
    ("singularity-factor", GOOD + '\n[[singularities]]\nkind = "elbow"\nfactor = "sin(q3)"  # <-\nthreshold = 0.1\nat = [0, 0]\n', "singularities[1].factor", "unknown name 'q3'"),
    ("singularity-not-table", replace("home = [0, 0.1]", "home = [0, 0.1]\nsingularities = [1]  # <-"), "singularities[1]", "must be a table"),
    ("singularity-threshold", GOOD + '\n[[singularities]]\nkind = "elbow"\nfactor = "sin(q2)"\nthreshold = nan  # <-\nat = [0, 0]\n', "singularities[1].threshold", "positive"),
    ("links-not-table", replace("home = [0, 0.1]", "home = [0, 0.1]\nlinks = [1, 2]  # <-"), "links[1]", "must be a table"),
    ("visual-radius", GOOD + '\n[visual]\nlink_radius = "thick"  # <-\n', "visual.link_radius", "positive number"),
    ("visual-urdf", GOOD + '\n[visual]\nurdf = "nowhere.urdf"  # <-\n', "visual.urdf", "file not found"),
    ("toml-syntax", replace("l1 = 0.5", "l1 = 0.5 0.6  # <-"), "toml", "not valid TOML"),
]


@pytest.mark.parametrize("text, field, words", [case[1:] for case in BAD], ids=[case[0] for case in BAD])
def test_bad_table_is_refused_naming_file_line_and_field(tmp_path, text, field, words):
    path = write(tmp_path, text)
    with pytest.raises(RobotFileError) as info:
        robots.load_file(path)
    err = info.value
    assert err.field == field, str(err)
    assert words in err.message, str(err)
    assert err.path == path
    line = marked_line(text)
    if line is not None:
        assert err.line == line, str(err)
        assert str(err).startswith(f"{path}:{line}: {field}: "), str(err)
    else:
        assert str(err).startswith(f"{path}: {field}: "), str(err)


def test_missing_top_level_fields_are_named(tmp_path):
    for line, field in (('name = "arm"', "name"), ('angle_unit = "deg"', "angle_unit")):
        path = write(tmp_path, drop(line))
        with pytest.raises(RobotFileError, match=rf"robot\.toml: {field}: missing"):
            robots.load_file(path)
    path = write(tmp_path, GOOD.split("[[dh]]")[0].replace("home = [0, 0.1]\n", ""))
    with pytest.raises(RobotFileError, match=r"robot\.toml: dh: at least one \[\[dh\]\] row"):
        robots.load_file(path)


def test_unreadable_file_is_named(tmp_path):
    path = tmp_path / "absent.toml"
    with pytest.raises(RobotFileError, match="absent.toml: file: cannot read"):
        robots.load_file(path)


def test_the_good_base_text_loads(tmp_path):
    arm = robots.load_file(write(tmp_path, GOOD))
    assert arm.name == "arm" and arm.joint_types == ("R", "P")
    assert arm.dh[0].a == 0.5 and arm.dh[0].source["a"] == "l1"
    assert arm.dh[0].limits == pytest.approx((-math.pi / 2, math.pi / 2))
    assert arm.dh[1].limits == (0.0, 0.5)  # prismatic limits are metres, not scaled as angles
    assert arm.dh[1].alpha == pytest.approx(-math.pi / 2)
    assert arm.home == pytest.approx((0.0, 0.1))  # prismatic home in metres


def test_minimal_revolute_file():
    arm = robots.load_file(DATA / "minimal_revolute.toml")
    assert (arm.n, arm.home, arm.links, arm.gravity, arm.singularities) == (1, (0.0,), None, None, ())
    assert arm.dh[0] == robots.DHRow(0.0, 0.0, 0.5, 0.0, "R")
    assert arm.title == "one_link" and arm.task_rows == ("vx", "vy", "vz", "wx", "wy", "wz")


def test_prismatic_offsets_limits_and_parameters():
    arm = robots.load_file(DATA / "cylindrical_rpp.toml")
    assert arm.joint_types == ("R", "P", "P")
    assert arm.dh[0].theta == pytest.approx(math.radians(15)) and arm.dh[0].source["theta"] == "(15)*pi/180"
    assert arm.dh[1].d == 0.05 and arm.dh[2].d == pytest.approx(0.1)
    assert arm.dh[2].limits == pytest.approx((0.1, 0.6))  # "2*d1" with d1 = 0.3
    assert arm.home == pytest.approx((math.radians(10), 0.2, 0.3))
    assert arm.gravity == (0.0, 0.0, -9.81) and arm.gravity_source == ("0", "0", "-g")
    assert arm.task_rows == ("vx", "vy", "vz")


def test_fixed_rows_and_formula_angles():
    arm = robots.load_file(DATA / "stanford.toml")
    assert arm.n == 6 and len(arm.dh) == 7 and arm.dh[-1].joint is None
    assert arm.joint_rows == (0, 1, 2, 3, 4, 5)
    assert arm.dh[0].alpha == pytest.approx(-math.pi / 2) and arm.dh[6].theta == pytest.approx(math.pi / 4)
    assert robots.fk(arm, arm.home).shape == (8, 4, 4)


def test_builtin_robots_load_and_are_cached():
    assert set(robots.names()) >= {"ur5", "planar2r", "three_link"}
    for name in robots.names():
        assert robots.load(name) is robots.load(name)
    with pytest.raises(KeyError, match="known robots"):
        robots.load("nope")


# -- fuzz: random values in every field ----------------------------------------------------------
def toml_value(x) -> str:
    """A TOML literal for the values hypothesis draws (scalars, lists, inline tables)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf") if math.isinf(x) else repr(x)
    if isinstance(x, str):
        return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(x, list):
        return "[" + ", ".join(toml_value(v) for v in x) + "]"
    return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in x.items()) + "}"


scalars = st.one_of(st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from(["l1", "q1", "pi/2", "x.y", "1/0", "sin(l1)", "", "R", "P", "fixed", "deg", "__class__"]),
                    st.text(alphabet="abl1q+-*/()., ", max_size=12))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.sampled_from(["a", "b"]), inner, max_size=2)),
                      max_leaves=6)
FUZZ_BASE = GOOD + """
[[links]]
mass = "l1"
com = [0, 0, 0]
inertia = [1, 1, 1, 0, 0, 0]

[[links]]
mass = 2
com = [0, "l1/2", 0]

[[singularities]]
kind = "stretched"
factor = "sin(q2)*l1"
label = "sin q2"
threshold = 0.1
at = [0, 0]

[visual]
link_radius = 0.05
"""
FIELDS = [line.split("=")[0].strip() for line in FUZZ_BASE.splitlines() if "=" in line]
EXTRA = ["gravity", "task_rows", "title", "description", "references"]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.integers(0, 100), field=st.sampled_from(FIELDS + EXTRA), value=values)
def test_random_field_values_only_raise_robot_file_error(tmp_path, which, field, value):
    lines = FUZZ_BASE.splitlines()
    hits = [i for i, line in enumerate(lines) if line.split("=")[0].strip() == field]
    literal = f"{field} = {toml_value(value)}"
    if hits:
        lines[hits[which % len(hits)]] = literal
    else:
        lines.insert(0, literal)
    path = write(tmp_path, "\n".join(lines) + "\n")
    try:
        arm = robots.load_file(path)
    except RobotFileError as exc:
        assert str(exc).startswith(str(path))
    else:
        assert isinstance(arm, robots.Robot)
        assert all(math.isfinite(x) for row in arm.dh for x in (row.theta, row.d, row.a, row.alpha))
