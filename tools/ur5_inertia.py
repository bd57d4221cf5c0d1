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

Caveat printed with the block: ur_description's wrist tensors come from cylinders of radius 0.6 m
(the other links use 0.06 m), so they are about 100 times those of a real UR5 wrist.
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
    return robots.urdf._inverse(T_i) @ robots.urdf.urdf_frames(arm, arm.home)[link]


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
        I_urdf = origin[:3, :3] @ np.asarray(inertial.inertia, dtype=float) @ origin[:3, :3].T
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
    return "0" if x == 0 else repr(float(x))


def toml_block(rows: list[dict]) -> str:
    lines = [
        "# Mass properties of the body on DH frame i, in frame-i coordinates (printed by tools/ur5_inertia.py).",
        "# mass, com: Universal Robots, \"DH parameters for calculations of kinematics and dynamics\" (UR5 CB3).",
        "# inertia [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] about the centre of mass, kg m^2: UR publishes none for the",
        "# CB3 UR5; these are ros-industrial ur_description's <inertial> tensors (cylinder approximations,",
        "# robots/meshes/ur5/ur5_robot.urdf) rotated into DH frame axes (I_dh = R I_urdf R^T, R = R_0i^T R_0link).",
        "# Caveat: ur_description's wrist cylinders have radius 0.6 m (the other links 0.06 m), so the three",
        "# wrist tensors are ~100x a real UR5 wrist's. They are used as published, not corrected.",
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
