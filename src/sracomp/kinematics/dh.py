"""URDFs from Denavit–Hartenberg tables, for arms whose makers publish DH parameters.

Standard (distal) DH: link i's frame follows from link i−1's by ``Rz(θ_i) Tz(d_i) Tx(a_i)
Rx(α_i)``. In a URDF the joint rotates about its own z axis, so joint i+1 sits at
``Tz(d_i) Tx(a_i) Rx(α_i)`` in link i — origin ``xyz = (a_i, 0, d_i)``, ``rpy = (α_i, 0, 0)`` —
and the tool frame at the last row's transform. Lengths in m, angles in rad.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class DhRow:
    """One revolute joint: ``d``, ``a`` (m), ``alpha`` (rad), its limits (rad, rad/s) and the
    mass of the link it moves (kg, for the physics engine; inertias are small spheres)."""

    d: float
    a: float
    alpha: float
    lower: float
    upper: float
    velocity: float
    mass: float = 1.0


def urdf_from_dh(name: str, rows: Sequence[DhRow], effort: float = 50.0) -> str:
    """The URDF text of a serial arm with revolute joints ``joint_1``… and links
    ``base_link``, ``link_1``…, ``tool0`` (the EE, at the last row's transform)."""

    def link(lname: str, mass: float) -> str:
        i = 0.002 * max(mass, 1e-3)
        return (
            f'  <link name="{lname}"><inertial><mass value="{mass:.6g}"/><origin xyz="0 0 0"/>'
            f'<inertia ixx="{i:.6g}" iyy="{i:.6g}" izz="{i:.6g}" ixy="0" ixz="0" iyz="0"/>'
            "</inertial></link>\n"
        )

    parts = [f'<robot name="{name}">\n', link("base_link", 1.0)]
    prev = None
    for k, row in enumerate(rows, 1):
        parts.append(link(f"link_{k}", row.mass))
        xyz = "0 0 0" if prev is None else f"{prev.a:.9g} 0 {prev.d:.9g}"
        rpy = "0 0 0" if prev is None else f"{prev.alpha:.9g} 0 0"
        parent = "base_link" if k == 1 else f"link_{k - 1}"
        parts.append(
            f'  <joint name="joint_{k}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link_{k}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="0 0 1"/>'
            f'<limit lower="{row.lower:.9g}" upper="{row.upper:.9g}" velocity="{row.velocity:.9g}" '
            f'effort="{effort:g}"/></joint>\n'
        )
        prev = row
    assert prev is not None
    parts.append(link("tool0", 0.1))
    parts.append(
        f'  <joint name="tool_joint" type="fixed"><parent link="link_{len(rows)}"/>'
        f'<child link="tool0"/><origin xyz="{prev.a:.9g} 0 {prev.d:.9g}" '
        f'rpy="{prev.alpha:.9g} 0 0"/></joint>\n'
    )
    parts.append("</robot>\n")
    return "".join(parts)


#: Universal Robots UR3 (CB3/e-Series) DH parameters as published by Universal Robots
#: ("DH parameters for calculations of kinematics and dynamics"), its ±2π joint ranges, and
#: its joint speeds (base, shoulder, elbow 180°/s; wrists 360°/s) and link masses.
UR3_DH = (
    DhRow(0.1519, 0.0, 1.5707963267948966, -6.283, 6.283, 3.1416, 2.0),
    DhRow(0.0, -0.24365, 0.0, -6.283, 6.283, 3.1416, 3.42),
    DhRow(0.0, -0.21325, 0.0, -6.283, 6.283, 3.1416, 1.26),
    DhRow(0.11235, 0.0, 1.5707963267948966, -6.283, 6.283, 6.2832, 0.8),
    DhRow(0.08535, 0.0, -1.5707963267948966, -6.283, 6.283, 6.2832, 0.8),
    DhRow(0.0819, 0.0, 0.0, -6.283, 6.283, 6.2832, 0.35),
)
