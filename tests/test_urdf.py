"""The UR5's URDF against its DH table, the per-frame meshes, and the UR5 mass data.

References: the URDF's own joint origins (a second derivation of the kinematics, written by
ros-industrial, not by us), yourdfpy's scene graph (a third), Universal Robots' published masses
and centres of mass (typed here from the UR article), and D(q) assembled from scratch.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import robots
import robots.urdf as urdf

ROOT = Path(__file__).resolve().parents[1]
RNG_SEED = 20261213


@pytest.fixture(scope="module")
def ur5():
    return robots.load("ur5")


def random_q(n: int, count: int, seed: int = RNG_SEED) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-2 * np.pi, 2 * np.pi, (count, n))


def test_module_import_does_not_load_trimesh_or_yourdfpy():
    code = "import sys, robots.urdf; print(sorted(m for m in ('trimesh', 'yourdfpy', 'scipy') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


def test_urdf_tool0_equals_dh_fk_at_200_random_q(ur5):
    worst = 0.0
    for q in random_q(6, 200):
        T_urdf = urdf.urdf_frames(ur5, q)[ur5.visual.tool_link]
        T_dh = robots.fk(ur5, q)[6]
        worst = max(worst, float(abs(T_urdf - T_dh).max()))
    assert worst < 1e-9


def test_urdf_frames_agree_with_yourdfpy_scene_graph(ur5):
    import yourdfpy

    graph = yourdfpy.URDF.load(str(ur5.visual.urdf), load_meshes=False, build_scene_graph=True)
    for q in random_q(6, 10, seed=1):
        graph.update_cfg(dict(zip(ur5.visual.joint_map, q)))
        ours = urdf.urdf_frames(ur5, q)
        for link in ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_3_link", "tool0"):
            theirs = graph.get_transform(frame_to=link, frame_from=ur5.visual.base_link)
            np.testing.assert_allclose(ours[link], theirs, atol=1e-12)


def test_base_is_base_link_turned_by_pi(ur5):
    T = urdf.urdf_frames(ur5, ur5.home)["base_link"]
    np.testing.assert_allclose(T, np.diag([-1.0, -1.0, 1.0, 1.0]), atol=1e-10)


def test_each_link_moves_with_its_dh_frame(ur5):
    expected = {"base_link": 0, "base": 0, "shoulder_link": 1, "upper_arm_link": 2, "forearm_link": 3,
                "wrist_1_link": 4, "wrist_2_link": 5, "wrist_3_link": 6, "ee_link": 6, "tool0": 6}
    assert {link: urdf.frame_of_link(ur5, link) for link in expected} == expected


def test_mesh_offsets_are_constant_over_random_q(ur5):
    parts = urdf.visual_meshes(ur5)
    links = {link.name: link for link in urdf.load_urdf(ur5).robot.links}
    for q in random_q(6, 60, seed=2):
        frames = robots.fk(ur5, q)
        poses = urdf.urdf_frames(ur5, q)
        for part in parts:
            visual = links[part.link].visuals[0]
            origin = np.eye(4) if visual.origin is None else visual.origin
            T_0_mesh = poses[part.link] @ origin
            np.testing.assert_allclose(frames[part.frame_index] @ part.T_frame_mesh, T_0_mesh, atol=1e-9)


def test_meshes_load_once_with_colours_and_sit_on_the_arm(ur5):
    parts = urdf.visual_meshes(ur5)
    assert urdf.visual_meshes(ur5) is parts  # cached: loaded once
    assert {p.link for p in parts} == {"base_link", "shoulder_link", "upper_arm_link", "forearm_link",
                                       "wrist_1_link", "wrist_2_link", "wrist_3_link"}
    assert sorted({p.frame_index for p in parts}) == list(range(7))
    assert len({p.name for p in parts}) == len(parts)
    for p in parts:
        assert len(p.mesh.faces) > 50 and p.mesh.vertices.shape[1] == 3
        R = p.T_frame_mesh[:3, :3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        assert p.color is not None and p.color[3] == 255
    # the UR look: dark/light grey bodies and the blue-grey joint caps
    greys = [c for c in (p.color[:3] for p in parts) if max(c) - min(c) < 5]
    blues = [c for c in (p.color[:3] for p in parts) if c[2] > c[0] + 20]
    assert greys and blues
    # placement: at q = 0 every wrist 3 vertex is within 8 cm of the tool flange frame origin,
    # and the whole arm lies within the stretched reach (|a2| + |a3| + margins)
    q0 = np.zeros(6)
    frames = robots.fk(ur5, q0)
    for p in parts:
        pts = (frames[p.frame_index] @ p.T_frame_mesh @ np.c_[p.mesh.vertices, np.ones(len(p.mesh.vertices))].T)[:3].T
        assert np.linalg.norm(pts, axis=1).max() < 1.0
        if p.link == "wrist_3_link":
            assert np.linalg.norm(pts - frames[6][:3, 3], axis=1).max() < 0.08


def test_robot_without_urdf_is_refused():
    with pytest.raises(ValueError, match="no URDF"):
        urdf.visual_meshes(robots.load("planar2r"))


# -- the UR5 mass data -------------------------------------------------------------------------
# Universal Robots, "DH parameters for calculations of kinematics and dynamics", UR5 (CB3).
UR5_MASSES = [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879]
UR5_COMS = [[0, -0.02561, 0.00193], [0.2125, 0, 0.11336], [0.15, 0, 0.0265],
            [0, -0.0018, 0.01634], [0, 0.0018, 0.01634], [0, 0, -0.001159]]


def test_ur5_links_are_the_published_masses_and_centres_of_mass(ur5):
    assert [link.mass for link in ur5.links] == UR5_MASSES
    np.testing.assert_array_equal([link.com for link in ur5.links], UR5_COMS)


def test_ur5_inertia_is_the_urdf_tensor_in_dh_axes(ur5):
    """The file's tensors are what tools/ur5_inertia.py prints, and they are the URDF diagonal
    tensors up to a permutation of axes (same eigenvalues, the URDF masses agree with UR's), except
    the wrist links, whose 0.6 m cylinder radius (a typo for 0.06 m) is corrected."""
    spec = importlib.util.spec_from_file_location("ur5_inertia", ROOT / "tools" / "ur5_inertia.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    rows = tool.dh_inertias(ur5)
    links = {link.name: link for link in urdf.load_urdf(ur5).robot.links}
    for link, row in zip(ur5.links, rows):
        I = np.array(link.inertia)
        ixx, iyy, izz, ixy, ixz, iyz = row["inertia"]
        np.testing.assert_allclose(I, [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], rtol=0, atol=1e-15)
        urdf_I = np.asarray(links[row["link"]].inertial.inertia)
        if row["link"] in tool.WRIST_LINKS:
            # Solid cylinder about its centre, axis z: Izz = m r^2 / 2, Ixx = Iyy = m (3 r^2 + h^2) / 12;
            # same m and h as the URDF's (r = 0.6 m) cylinder, radius 0.06 m.
            m = link.mass
            h2 = 12 * urdf_I[0, 0] / m - 3 * 0.6**2
            urdf_I = np.diag([m * (3 * 0.06**2 + h2) / 12] * 2 + [m * 0.06**2 / 2])
        np.testing.assert_allclose(np.linalg.eigvalsh(I), np.linalg.eigvalsh(urdf_I), rtol=1e-12)
        assert links[row["link"]].inertial.mass == link.mass


def _mass_matrix(arm, q) -> np.ndarray:
    """D(q) = sum_i m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i, built here from fk alone:
    Jv_i by central differences of the centre-of-mass position, Jw_i from the joint axes z_{j-1}."""
    n, h = arm.n, 1e-6
    frames = robots.fk(arm, q)

    def com_positions(qq):
        F = robots.fk(arm, qq)
        return np.array([F[i + 1][:3, :3] @ link.com + F[i + 1][:3, 3] for i, link in enumerate(arm.links)])

    Jv = np.zeros((len(arm.links), 3, n))
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = h
        Jv[:, :, j] = (com_positions(q + dq) - com_positions(q - dq)) / (2 * h)
    D = np.zeros((n, n))
    for i, link in enumerate(arm.links):
        Jw = np.zeros((3, n))
        for k, row in enumerate(arm.joint_rows):
            if row <= i and arm.dh[row].joint == "R":
                Jw[:, k] = frames[row][:3, 2]
        R = frames[i + 1][:3, :3]
        D += link.mass * Jv[i].T @ Jv[i] + Jw.T @ R @ np.array(link.inertia) @ R.T @ Jw
    return D


def test_ur5_wrist_tensors_match_universal_robots_later_values(ur5):
    """Universal Robots' own later description lists Ixx = Iyy = 0.0025599, Izz = 0.0021942 kg m^2 for
    the UR5 wrists 1 and 2 (radius 0.06 m), not the kinetic ur_description's 0.111 / 0.219."""
    for link in ur5.links[3:5]:
        np.testing.assert_allclose(sorted(np.linalg.eigvalsh(np.array(link.inertia))),
                                   [0.0021942, 0.0025599, 0.0025599], rtol=1e-4)


def test_ur5_mass_matrix_is_symmetric_positive_definite(ur5):
    for q in random_q(6, 50, seed=3):
        D = _mass_matrix(ur5, q)
        np.testing.assert_allclose(D, D.T, atol=1e-12)
        eig = np.linalg.eigvalsh((D + D.T) / 2)
        assert eig.min() > 1e-4, (q, eig)


def test_mass_matrix_helper_matches_the_planar_2r_closed_form():
    """The helper above is itself checked on the 2R arm: D11 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 c2)
    + I1 + I2, D12 = m2 (lc2^2 + l1 lc2 c2) + I2, D22 = m2 lc2^2 + I2 (Spong 7.4.2)."""
    arm = robots.load("planar2r")
    p = arm.parameters
    for q in random_q(2, 10, seed=4):
        c2 = np.cos(q[1])
        d11 = p["m1"] * p["lc1"] ** 2 + p["m2"] * (p["l1"] ** 2 + p["lc2"] ** 2 + 2 * p["l1"] * p["lc2"] * c2) + p["I1"] + p["I2"]
        d12 = p["m2"] * (p["lc2"] ** 2 + p["l1"] * p["lc2"] * c2) + p["I2"]
        d22 = p["m2"] * p["lc2"] ** 2 + p["I2"]
        np.testing.assert_allclose(_mass_matrix(arm, q), [[d11, d12], [d12, d22]], atol=1e-8)
