"""The mount: the fixed transform from the torso frame Σ_H to the arm base frame Σ_B.

The paper's assumption P2: the soft shoulder support keeps Σ_B rigidly attached to Σ_H with the
same orientation, and its adjustable interface lets the user shift the installation position and
switch shoulders. A :class:`Mount` is ``p_HB^H`` (position of Σ_B's origin in Σ_H, m) and
``R_B^H`` (orientation of Σ_B in Σ_H; identity under P2).

Torso frame Σ_H is the Xsens T8 segment frame: x forward, y to the user's left, z up (MVN's
segment axes in the neutral pose). The presets put the arm base on top of the shoulder:
0.18 m to the side of T8, 0.20 m above it and 0.05 m behind it (an adult's shoulder relative to
the T8 vertebra, rounded; adjust with ``offset`` for a given user).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sracomp.config import option
from sracomp.errors import ConfigError
from sracomp.spatial import FloatArray, quat_from_rotvec, quat_to_matrix, rpy_to_matrix

#: Position of the arm base in Σ_H for the two shoulder presets (m).
SHOULDER_PRESETS: dict[str, tuple[float, float, float]] = {
    "right": (-0.05, -0.18, 0.20),
    "left": (-0.05, 0.18, 0.20),
}


@dataclass(frozen=True)
class Mount:
    """Fixed torso → arm-base transform (assumption P2).

    Attributes:
        p_hb: position of Σ_B's origin in Σ_H (m).
        r_hb: rotation matrix R_B^H (Σ_B axes in Σ_H coordinates).
        side: ``"right"``, ``"left"`` or ``"custom"``.
    """

    p_hb: FloatArray
    r_hb: FloatArray
    side: str = "custom"

    def __post_init__(self) -> None:
        p = np.array(self.p_hb, dtype=np.float64).reshape(3)
        r = np.array(self.r_hb, dtype=np.float64).reshape(3, 3)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(r))):
            raise ConfigError("mount transform must be finite")
        if not np.allclose(r.T @ r, np.eye(3), atol=1e-9) or np.linalg.det(r) < 0:
            raise ConfigError("mount rotation must be a proper rotation matrix")
        p.setflags(write=False)
        r.setflags(write=False)
        object.__setattr__(self, "p_hb", p)
        object.__setattr__(self, "r_hb", r)

    @classmethod
    def preset(
        cls,
        side: str = "right",
        offset: FloatArray | tuple[float, float, float] = (0.0, 0.0, 0.0),
        rpy: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> Mount:
        """Shoulder preset ``side`` shifted by ``offset`` (m, in Σ_H) and rotated by ``rpy`` (rad).

        A non-zero ``rpy`` departs from P2's equal orientation; the controller handles it by
        expressing every torso quantity in Σ_B.
        """
        if side not in SHOULDER_PRESETS:
            raise ConfigError(f"unknown mount {side!r}; known: {', '.join(SHOULDER_PRESETS)}")
        p = np.array(SHOULDER_PRESETS[side]) + np.asarray(offset, dtype=np.float64)
        return cls(p, rpy_to_matrix(*rpy), side)

    def perturbed(self, error: FloatArray | tuple[float, ...]) -> Mount:
        """This mount moved by ``error`` = (dx, dy, dz, rx, ry, rz): a shift of Σ_B's origin by
        (dx, dy, dz) m in Σ_H and a rotation of Σ_B by the rotation vector (rx, ry, rz) rad in
        Σ_H (R_B^H ← exp([r]×) R_B^H). The simulator's *true* mount under a mount error."""
        e = np.asarray(error, dtype=np.float64).reshape(6)
        return Mount(
            self.p_hb + e[:3], quat_to_matrix(quat_from_rotvec(e[3:])) @ self.r_hb, self.side
        )

    def base_in_world(self, p_h: FloatArray, r_h: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Pose of Σ_B in Σ_I given the torso pose (``p_H`` in m, ``R_H^I``)."""
        return p_h + r_h @ self.p_hb, r_h @ self.r_hb

    def ee_in_world(
        self, p_h: FloatArray, r_h: FloatArray, p_e_b: FloatArray, r_e_b: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Pose of Σ_E in Σ_I from the torso pose and the EE pose in Σ_B (the optical tracker)."""
        p_b, r_b = self.base_in_world(p_h, r_h)
        return p_b + r_b @ p_e_b, r_b @ r_e_b


@dataclass(frozen=True)
class MountConfig:
    """A ``[mount]`` config table: a calibrated (or measured) mount that replaces the shoulder
    preset — ``sracomp calibrate`` writes it; the CLI, the live loop and the ROS node read it."""

    p_hb: tuple[float, float, float] = option(
        (0.0, 0.0, 0.0), "m", "position of Σ_B's origin in Σ_H (the T8 segment frame)"
    )
    q_hb: tuple[float, float, float, float] = option(
        (1.0, 0.0, 0.0, 0.0), "", "orientation R_B^H as a unit quaternion w, x, y, z"
    )
    side: str = option("custom", "", "label: right, left or custom")
    std_mm: tuple[float, float, float] = option(
        (0.0, 0.0, 0.0), "mm", "calibration: 1-σ uncertainty of p_hb (information only)"
    )
    std_deg: tuple[float, float, float] = option(
        (0.0, 0.0, 0.0), "deg", "calibration: 1-σ uncertainty of the rotation (information only)"
    )
    procedure: str = option("", "", "calibration procedure (information only)")
    samples: int = option(0, "", "calibration samples (information only)")

    def mount(self) -> Mount:
        """The :class:`Mount` (raises ConfigError for a quaternion that is not unit)."""
        q = np.array(self.q_hb, dtype=np.float64)
        if not abs(float(np.linalg.norm(q)) - 1.0) < 1e-6:
            raise ConfigError(f"[mount] q_hb must be a unit quaternion (w, x, y, z), got {q}")
        # normalised: a quaternion written with 8 decimals is unit to 1e-8 only, and its matrix
        # would miss the proper-rotation check (1e-9) that the Mount applies
        q = q / np.linalg.norm(q)
        return Mount(np.array(self.p_hb, dtype=np.float64), quat_to_matrix(q), self.side)
