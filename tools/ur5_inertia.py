"""Print the UR5 ``[[links]]`` TOML block (mass, centre of mass, inertia in DH frame axes).

    /work/venv/bin/python tools/ur5_inertia.py

Provenance of the numbers:
- masses and centres of mass (DH frame i coordinates): Universal Robots, "DH parameters for
  calculations of kinematics and dynamics" (UR5 CB3);
- inertia tensors: UR does not publish them for the CB3 UR5, so they are the ``<inertial>`` tensors
  of ros-industrial ``ur_description`` (robots/meshes/ur5/ur5_robot.urdf; cylinder approximations,
  diagonal in the URDF link frame), rotated into DH frame axes: I_dh = R I_urdf R^T with
  R = R_0_i^T R_0_link, the constant rotation between the URDF link and DH frame i, computed by
  :mod:`robots.urdf` (checked constant over random configurations below).

Correction: ur_description's three wrist tensors come from cylinders of radius 0.6 m, a typo (every
other link uses 0.06 m, and a 0.6 m radius is ten times the real wrist), which makes them ~100 times
too large. :func:`corrected_wrist_tensor` keeps each wrist cylinder's mass and length (solved from the
URDF's own Ixx and Izz) and recomputes the tensor with radius 0.06 m; Universal Robots' later
descriptions list the same corrected wrist values (Ixx = Iyy = 0.0025599, Izz = 0.0021942 kg m^2).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import robots  # noqa: E402
import robots.urdf  # noqa: E402

#: Universal Robots' published UR5 (CB3) masses (kg) and centres of mass (DH frame i, m).
UR_MASSES = (3.7, 8.393, 2.275, 1.219, 1.219, 0.1879)
UR_COMS = ((0.0, -0.02561, 0.00193), (0.2125, 0.0, 0.11336), (0.15, 0.0, 0.0265),
           (0.0, -0.0018, 0.01634), (0.0, 0.0018, 0.01634), (0.0, 0.0, -0.001159))
#: The URDF link carrying the body of DH frame i (i = 1..6).
URDF_LINKS = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link")
#: The links whose URDF cylinder radius is the 0.6 m typo, and the radius used instead (metres).
WRIST_LINKS = ("wrist_1_link", "wrist_2_link", "wrist_3_link")
WRIST_RADIUS_URDF, WRIST_RADIUS = 0.6, 0.06


def corrected_wrist_tensor(diagonal: np.ndarray, mass: float) -> np.ndarray:
    """(3, 3) diagonal cylinder tensor with radius 0.06 m instead of the URDF's 0.6 m.

    The URDF cylinder has axis z: Izz = m r^2 / 2 and Ixx = Iyy = m (3 r^2 + h^2) / 12, so
    h^2 = 12 Ixx / m - 3 r^2 with r = 0.6; the corrected tensor uses the same m and h with r = 0.06.

    >>> corrected_wrist_tensor(np.array([0.111172755531, 0.111172755531, 0.21942]), 1.219).diagonal().round(7).tolist()
    [0.0025599, 0.0025599, 0.0021942]
    """
    ixx, iyy, izz = (float(x) for x in diagonal)
    if not (np.isclose(ixx, iyy) and np.isclose(izz, mass * WRIST_RADIUS_URDF**2 / 2, rtol=1e-3)):
        raise ValueError(f"not the 0.6 m cylinder the correction is for: {diagonal}, m = {mass}")
    h2 = 12 * ixx / mass - 3 * WRIST_RADIUS_URDF**2
    side = mass * (3 * WRIST_RADIUS**2 + h2) / 12
    return np.diag([side, side, mass * WRIST_RADIUS**2 / 2])


def rotation_dh_link(arm: robots.Robot, i: int, link: str, samples: int = 20) -> np.ndarray:
    """(3, 3) R_i_link: the URDF link's axes in DH frame i; raises if it is not constant in q."""
    rng = np.random.default_rng(i)
    rotations = []
    for q in [arm.home, *rng.uniform(-np.pi, np.pi, (samples, arm.n))]:
        T_i = robots.fk(arm, q)[i]
        T_link = robots.urdf.urdf_frames(arm, q)[link]
        rotations.append(T_i[:3, :3].T @ T_link[:3, :3])
    spread = max(float(abs(R - rotations[0]).max()) for R in rotations)
    if spread > 1e-9:
        raise RuntimeError(f"{link} does not move rigidly with DH frame {i} (spread {spread:g})")
    # The URDF writes pi/2 as 1.57079632679, so R is a signed permutation up to ~1e-11: snap it.
    R = np.round(rotations[0])
    if abs(R - rotations[0]).max() > 1e-9:
        raise RuntimeError(f"R_{i}_{link} is not a signed permutation: {rotations[0]}")
    return R


def link_offset(arm: robots.Robot, i: int, link: str) -> np.ndarray:
    """(4, 4) T_i_link at the home configuration (constant: checked by tests/test_urdf.py)."""
    T_i = robots.fk(arm, arm.home)[i]
    return robots.rigid_inverse(T_i) @ robots.urdf.urdf_frames(arm, arm.home)[link]


def dh_inertias(arm: robots.Robot | None = None) -> list[dict]:
    """One dict per DH row: mass, com, inertia [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (DH axes), R, urdf data."""
    arm = arm or robots.load("ur5")
    urdf = robots.urdf.load_urdf(arm)
    by_name = {link.name: link for link in urdf.robot.links}
    out = []
    for i, (link, mass, com) in enumerate(zip(URDF_LINKS, UR_MASSES, UR_COMS), start=1):
        inertial = by_name[link].inertial
        R = rotation_dh_link(arm, i, link)
        origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
        tensor = np.asarray(inertial.inertia, dtype=float)
        if link in WRIST_LINKS:
            tensor = corrected_wrist_tensor(np.diag(tensor), float(inertial.mass))
        I_urdf = origin[:3, :3] @ tensor @ origin[:3, :3].T
        I = R @ I_urdf @ R.T
        I[I == 0.0] = 0.0  # no "-0.0" in the file
        out.append({
            "frame": i, "link": link, "mass": mass, "com": com,
            "inertia": [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]],
            "R": R, "urdf_mass": float(inertial.mass),
            "urdf_com_in_dh": (link_offset(arm, i, link) @ origin[:, 3])[:3].tolist(),
            "urdf_diag": np.diag(np.asarray(inertial.inertia, dtype=float)).tolist(),
        })
    return out


def _num(x: float) -> str:
    return "0" if x == 0 else repr(float(f"{x:.12g}"))


def toml_block(rows: list[dict]) -> str:
    lines = [
        "# Mass properties of the body on DH frame i, in frame-i coordinates (printed by tools/ur5_inertia.py).",
        "# mass, com: Universal Robots, \"DH parameters for calculations of kinematics and dynamics\" (UR5 CB3).",
        "# inertia [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] about the centre of mass, kg m^2: UR publishes none for the",
        "# CB3 UR5; these are ros-industrial ur_description's <inertial> tensors (cylinder approximations,",
        "# robots/meshes/ur5/ur5_robot.urdf) rotated into DH frame axes (I_dh = R I_urdf R^T, R = R_0i^T R_0link).",
        "# Correction: ur_description's three wrist cylinders have radius 0.6 m, a typo (the other links use",
        "# 0.06 m); their tensors are recomputed with 0.06 m, same mass and length (tools/ur5_inertia.py).",
    ]
    for r in rows:
        R = r["R"].astype(int).tolist()
        lines += [
            "",
            "[[links]]",
            f"# frame {r['frame']}: URDF {r['link']}; R_dh_urdf = {R}",
            f"mass = {_num(r['mass'])}",
            f"com = [{', '.join(_num(c) for c in r['com'])}]",
            f"inertia = [{', '.join(_num(c) for c in r['inertia'])}]",
        ]
    return "\n".join(lines)


def main() -> None:
    rows = dh_inertias()
    print(toml_block(rows))
    print("\n# Check, not part of the block: URDF mass and inertial origin (in DH frame i coordinates) per link")
    for r in rows:
        print(f"#   frame {r['frame']} {r['link']}: urdf mass {r['urdf_mass']} (UR {r['mass']}), "
              f"urdf com {np.round(r['urdf_com_in_dh'], 5).tolist()} (UR {list(r['com'])})")


if __name__ == "__main__":
    main()
