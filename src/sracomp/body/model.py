"""The wearer's body as capsules in the torso frame Σ_H (the T8 segment: x forward, y left,
z up; metres), and the head's reachable sweep.

A :class:`Capsule` is a segment swept by a sphere (a sphere: both ends equal). The *standard
body* (:func:`standard_body`) stands for a wearer whose segments the input does not carry: its
proportions are the segment lengths and landmark heights as fractions of body height H of
D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed. (Wiley 2009), Fig.
4.1 (after Drillis and Contini 1966): shoulder height 0.818 H, chin 0.870 H, top of head
1.000 H, greater trochanter 0.530 H, shoulder width 0.259 H, hip width 0.191 H, upper arm
0.186 H, forearm 0.146 H, hand 0.108 H. T8 (the Xsens segment the arm is worn on) is placed
at 0.700 H, so that the shoulder joints lie 0.118 H (0.21 m for 1.75 m) above it, as the
shoulder mount presets assume. The radii are a 1.75 m adult's (head 9.5 cm, thorax 12 cm,
neck 5 cm, upper arm 4.5 cm, forearm 3.5 cm, hand 3 cm), scaled with H.

The head's pose is not measured on T8 alone: :func:`head_sweep` gives the spheres the head
occupies over its reachable range about C1 (yaw ±70°, pitch ±30° by default), the volume to
keep clear. Pure maths: no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sracomp.errors import ConfigError
from sracomp.spatial import FloatArray

#: The body height the radii are given for (m).
REFERENCE_HEIGHT = 1.75
#: Landmark heights as fractions of H (Winter 2009, Fig. 4.1), and T8's (see the docstring).
SHOULDER_HEIGHT, CHIN_HEIGHT, HIP_HEIGHT, T8_HEIGHT = 0.818, 0.870, 0.530, 0.700
#: C1 (the atlas, the head's pivot) and C7 (the neck's base), fractions of H.
C1_HEIGHT, C7_HEIGHT = 0.890, 0.840
SHOULDER_WIDTH, HIP_WIDTH = 0.259, 0.191
UPPER_ARM, FOREARM, HAND = 0.186, 0.146, 0.108
#: The head's centre from C1 in the head's frame (m, for H = 1.75: 2 cm forward, 8 cm up).
HEAD_OFFSET = (0.02, 0.0, 0.08)
#: Radii for H = 1.75 m (m).
RADII = {"head": 0.095, "neck": 0.05, "thorax": 0.12, "lumbar": 0.11, "pelvis": 0.10,
         "upper_arm": 0.045, "forearm": 0.035, "hand": 0.03, "support": 0.04}  # fmt: skip
#: The head's reachable range about C1 used for its sweep (deg).
HEAD_YAW, HEAD_PITCH = 70.0, 30.0


@dataclass(frozen=True)
class Capsule:
    """A body part or link: the segment ``a``–``b`` (m, in the frame it is given in) swept by
    a sphere of ``radius`` (m); ``part`` names what it belongs to (``head``, ``trunk``, …)."""

    name: str
    part: str
    a: FloatArray
    b: FloatArray
    radius: float

    def moved(self, p: FloatArray, r: FloatArray) -> Capsule:
        """This capsule in the frame where its own frame is at ``p`` (m) turned by ``r``."""
        return Capsule(self.name, self.part, p + r @ self.a, p + r @ self.b, self.radius)


def _vec(*x: float) -> FloatArray:
    return np.array(x, dtype=np.float64)


def head_sweep(
    c1: FloatArray,
    radius: float,
    offset: FloatArray,
    yaw_deg: float = HEAD_YAW,
    pitch_deg: float = HEAD_PITCH,
    steps: tuple[int, int] = (5, 3),
) -> list[Capsule]:
    """The head's spheres over its reachable range: its centre ``offset`` (m, head frame) from
    C1 at ``c1`` (m, Σ_H), turned about C1 by every yaw (about z) in ±``yaw_deg`` and pitch
    (about y, nose down positive) in ±``pitch_deg`` on a ``steps`` grid."""
    spheres = []
    for yaw in np.radians(np.linspace(-yaw_deg, yaw_deg, steps[0])):
        for pitch in np.radians(np.linspace(-pitch_deg, pitch_deg, steps[1])):
            cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
            r_yaw = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
            r_pitch = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
            centre = c1 + r_yaw @ r_pitch @ np.asarray(offset, dtype=np.float64)
            name = f"head yaw {math.degrees(yaw):+.0f} pitch {math.degrees(pitch):+.0f}"
            spheres.append(Capsule(name, "head", centre, centre, radius))
    return spheres


def head_pivot(height: float = REFERENCE_HEIGHT) -> tuple[FloatArray, float, FloatArray]:
    """The standard head of a wearer ``height`` m tall: C1 in Σ_H (m), the head's radius (m)
    and its centre's offset from C1 in the head's frame (m), all scaled with the height."""
    k = height / REFERENCE_HEIGHT
    return _vec(0, 0, (C1_HEIGHT - T8_HEIGHT) * height), RADII["head"] * k, \
        k * np.asarray(HEAD_OFFSET)  # fmt: skip


def head_at_rest(height: float = REFERENCE_HEIGHT) -> Capsule:
    """The standard head turned neither way (yaw and pitch 0): one sphere, Σ_H."""
    c1, radius, offset = head_pivot(height)
    return Capsule("head", "head", c1 + offset, c1 + offset, radius)


def standard_body(height: float = REFERENCE_HEIGHT, *, arm_side: str | None = None,
                  mount_p_hb: FloatArray | None = None) -> list[Capsule]:  # fmt: skip
    """The standard body of a wearer ``height`` m tall, in Σ_H (T8 at the origin): pelvis,
    lumbar, thorax, neck, the head's sweep, both upper arms, forearms and hands hanging at the
    sides, and — given the arm's ``mount_p_hb`` (m, Σ_H) and its shoulder ``arm_side`` (right
    | left) — the shoulder support the arm sits on (from that shoulder to the arm's base)."""
    if not (math.isfinite(height) and 1.0 <= height <= 2.5):
        raise ConfigError(f"--wearer-height must be between 1.0 and 2.5 m, got {height:g}")
    k = height / REFERENCE_HEIGHT

    def z(fraction: float) -> float:  # a landmark's height above T8 (m)
        return (fraction - T8_HEIGHT) * height

    r = {name: value * k for name, value in RADII.items()}
    hip_y = HIP_WIDTH * height / 2.0 - r["pelvis"]
    body = [
        Capsule("pelvis", "pelvis", _vec(0, -hip_y, z(HIP_HEIGHT)), _vec(0, hip_y, z(HIP_HEIGHT)),
                r["pelvis"]),
        Capsule("lumbar", "trunk", _vec(0, 0, z(HIP_HEIGHT)), _vec(0, 0, -0.06 * k), r["lumbar"]),
        Capsule("thorax", "trunk", _vec(0, 0, -0.06 * k), _vec(0, 0, z(C7_HEIGHT)), r["thorax"]),
        Capsule("neck", "neck", _vec(0, 0, z(C7_HEIGHT)), _vec(0, 0, z(C1_HEIGHT)), r["neck"]),
    ]  # fmt: skip
    body += head_sweep(*head_pivot(height))
    for side, sign in (("left", 1.0), ("right", -1.0)):
        shoulder = _vec(0, sign * SHOULDER_WIDTH * height / 2.0, z(SHOULDER_HEIGHT))
        elbow = shoulder - _vec(0, 0, UPPER_ARM * height)
        wrist = elbow - _vec(0, 0, FOREARM * height)
        hand = wrist - _vec(0, 0, HAND * height - r["hand"])
        body += [
            Capsule(f"{side} upper arm", "arms", shoulder, elbow, r["upper_arm"]),
            Capsule(f"{side} forearm", "arms", elbow, wrist, r["forearm"]),
            Capsule(f"{side} hand", "arms", wrist, hand, r["hand"]),
        ]
        if mount_p_hb is not None and side == arm_side:
            base = np.asarray(mount_p_hb, dtype=np.float64)
            body.append(Capsule("shoulder support", "support", shoulder, base, r["support"]))
    return body


def in_world(body: list[Capsule], p_h: FloatArray, r_h: FloatArray) -> list[Capsule]:
    """The body given in Σ_H, in the world: the torso at ``p_h`` (m) turned by ``r_h``
    (R_H^I: a vector in Σ_H maps to ``p_h + r_h @ v``)."""
    return [c.moved(np.asarray(p_h, dtype=np.float64), np.asarray(r_h, dtype=np.float64))
            for c in body]  # fmt: skip
