"""Torso trajectories from BVH motion files (Biovision hierarchy: exported by Xsens MVN, Vicon,
OptiTrack Motive, Rokoko, Blender, the CMU database, …).

A BVH file is a joint hierarchy (``ROOT``/``JOINT`` with an ``OFFSET`` from the parent and
``CHANNELS``) followed by ``MOTION``: ``Frames: N``, ``Frame Time: dt`` and one row of channel
values per frame. Each joint's pose in its parent is the translation ``OFFSET`` (+ its position
channels, where it has them, as the Biovision format defines; a root whose channels repeat its
offset is read as absolute, see :func:`root_position_absolute`) followed by its rotation channels
composed in the order listed (``Zrotation Xrotation Yrotation`` means ``R = Rz · Rx · Ry``,
degrees). The torso is one joint's global pose (``Spine2``, ``Chest``, ``T8`` … as the file
names it).

Units: BVH has no unit field. ``units`` (m, cm, mm, in) or, when not given, the one that makes
the rest-pose skeleton 1–2.5 m tall (cm for the CMU files, inches for some Motion Builder
exports, metres for others). Up axis: BVH is Y-up by convention, but some exports are Z-up: the
axis the rest-pose skeleton stands along (root to head) is taken, or ``up`` when given. Y-up
data are turned into the Z-up world Σ_I by the proper rotation ``(x, y, z) → (z, x, y)``,
applied to the world *and* to the joint's axes, so a joint aligned with the BVH world at rest is
aligned with Σ_I (x forward, z up) too. MVN's BVH export writes a rest pose (every rotation
channel 0) as its first frame: it is left out.

Why not a package: the maintained reader on PyPI (bvhio) pins an exact PyGLM release and works
in GLM types frame by frame; this parser is a few dozen lines, reads the channels into one numpy
array and composes the chain with SciPy's vectorised rotations, so a long file is read at
tens of MB/s.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np
from scipy.spatial.transform import Rotation

from sracomp.errors import SracompError, name_list
from sracomp.motion.trajectory import BODY_SEGMENTS, TorsoTrajectory
from sracomp.spatial import FloatArray

UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
_AXES = {"Xposition": 0, "Yposition": 1, "Zposition": 2}


class BvhError(SracompError):
    """A problem in a BVH file: names the file, the line (where known) and what is wrong."""

    def __init__(self, path: str | Path, reason: str, line: int | None = None) -> None:
        self.line = line
        super().__init__(f"{path}{f':{line}' if line is not None else ''}: {reason}")


@dataclass
class BvhJoint:
    """One joint of the hierarchy."""

    name: str
    parent: int  # index in the joint list, -1 for the root
    offset: FloatArray  # (3,) in file units
    channels: list[str] = field(default_factory=list)
    first_channel: int = 0  # column of its first channel in a frame row


@dataclass
class BvhMotion:
    """A parsed BVH file: the hierarchy and the channel values (N frames × channels)."""

    joints: list[BvhJoint]
    frame_time: float
    values: FloatArray

    def joint(self, name: str, path: str | Path) -> int:
        """Index of the joint ``name`` (BvhError listing the joints if absent)."""
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        listed = name_list([j.name for j in self.joints])
        raise BvhError(path, f"no joint {name!r}; joints: {listed}")


def _hierarchy(path: Path, lines: list[str]) -> tuple[list[BvhJoint], int, int]:
    """The HIERARCHY section: its joints (end sites skipped), the motion rows' column count,
    and the index of the line after ``MOTION``."""
    joints: list[BvhJoint] = []
    stack: list[int] = []
    column = 0
    pending: str | None = None  # a ROOT/JOINT/End name waiting for its "{"
    in_end = 0
    k = 0
    while k < len(lines):
        raw = lines[k]
        k += 1
        words = raw.split()
        if not words:
            continue
        key = words[0]
        if k == 1 and key != "HIERARCHY":
            raise BvhError(path, "does not start with HIERARCHY: not a BVH file", 1)
        if key in ("ROOT", "JOINT"):
            if len(words) < 2:
                raise BvhError(path, f"{key} without a name", k)
            pending = " ".join(words[1:])
        elif key == "End":
            pending = "End"
        elif key == "{":
            if pending is None:
                raise BvhError(path, "'{' without ROOT, JOINT or End Site before it", k)
            if pending == "End" or in_end:
                in_end += 1
            else:
                if len(joints) == MAX_JOINTS:
                    raise BvhError(path, f"more than {MAX_JOINTS} joints: not a body's skeleton", k)
                joints.append(BvhJoint(pending, stack[-1] if stack else -1, np.zeros(3)))
                stack.append(len(joints) - 1)
            pending = None
        elif key == "}":
            if in_end:
                in_end -= 1
            elif stack:
                stack.pop()
            else:
                raise BvhError(path, "unbalanced '}'", k)
        elif key == "OFFSET" and not in_end:
            if not stack or len(words) != 4:
                raise BvhError(path, "OFFSET needs three numbers inside a joint", k)
            joints[stack[-1]].offset = _numbers(path, words[1:], k)
        elif key == "CHANNELS" and not in_end:
            if not stack:
                raise BvhError(path, "CHANNELS outside a joint", k)
            column += _channels(path, words, k, joints[stack[-1]], column)
        elif key == "MOTION":
            break
    else:
        raise BvhError(path, "no MOTION section")
    if not joints or stack:
        raise BvhError(path, "the hierarchy is empty or not closed", k)
    return joints, column, k


def _channels(path: Path, words: list[str], k: int, joint: BvhJoint, column: int) -> int:
    """A CHANNELS line (``words``, line ``k``) of ``joint``, whose first channel is motion
    column ``column``: checked and recorded; the channel count."""
    try:
        count = int(words[1])
    except (IndexError, ValueError):
        raise BvhError(path, "CHANNELS needs a count", k) from None
    names = words[2:]
    if len(names) != count:
        raise BvhError(path, f"CHANNELS {count} lists {len(names)} channels", k)
    bad = [c for c in names if c not in _AXES and not (c[1:] == "rotation"
                                                       and c[0] in "XYZ")]  # fmt: skip
    if bad:
        raise BvhError(path, f"unknown channel {bad[0]!r} (expected X/Y/Z position "
                       "or rotation)", k)  # fmt: skip
    axes = "".join(c[0] for c in names if c not in _AXES)
    if len(axes) > 3 or any(a == b for a, b in itertools.pairwise(axes)):
        listed = " ".join(n for n in names if n not in _AXES)
        raise BvhError(path, f"rotation channels {listed}: expected up to three, no "
                       "axis twice in a row", k)  # fmt: skip
    joint.channels, joint.first_channel = names, column
    return count


#: The most joints a BVH skeleton may have (motion-capture bodies have tens to a few hundred,
#: fingers and faces included): a file with more is refused as its hierarchy is read.
MAX_JOINTS = 10_000
#: The most lines read before the motion rows (a joint's block is about five lines).
MAX_HEAD_LINES = 8 * MAX_JOINTS
#: The frame times a BVH may give (s): 0.1 ms to 10 s (10 kHz to 0.1 Hz).
FRAME_TIME_RANGE = (1e-4, 10.0)


def parse_bvh(path: str | Path) -> BvhMotion:
    """Read the hierarchy and motion of a BVH file (end sites are skipped). The motion rows
    are streamed into one float array, sized from ``Frames:`` once the file is known to hold
    that many rows (at least two characters per value): a large take costs its values, not
    its text."""
    path = Path(path)
    if path.is_dir():
        raise BvhError(path, "is a folder, not a BVH file")
    try:
        size = path.stat().st_size
        with path.open(encoding="utf-8-sig", errors="replace") as fh:
            head = _head_lines(fh)
            joints, column, k = _hierarchy(path, head)
            frames, frame_time, k = _motion_header(path, head, k)
            room = size - sum(len(ln) for ln in head)
            if frames > room // max(2 * column, 1) + 1:
                raise BvhError(
                    path, f"Frames: {frames} but the file's {room} bytes of motion hold at most "
                    f"{room // max(2 * column, 1) + 1} rows of {column} values"
                )  # fmt: skip
            values = _motion_rows(path, fh, frames, column, k)
    except FileNotFoundError:
        raise BvhError(path, "file not found") from None
    except OSError as exc:
        raise BvhError(path, f"cannot read: {exc.strerror or exc}") from None
    if not np.all(np.isfinite(values)):
        row = int(np.argmax(~np.all(np.isfinite(values), axis=1)))
        raise BvhError(path, f"non-finite value in motion frame {row}")
    return BvhMotion(joints, frame_time, values)


def _head_lines(fh: TextIO) -> list[str]:
    """The lines up to the motion rows: the hierarchy, ``MOTION`` and the two lines after it
    (``Frames:``, ``Frame Time:``); the whole file when it has no ``MOTION``."""
    head: list[str] = []
    after = -1  # non-empty lines seen after MOTION
    for line in iter(fh.readline, ""):
        head.append(line)
        if len(head) > MAX_HEAD_LINES:  # a hierarchy of more joints than MAX_JOINTS
            break
        text = line.strip()
        if after < 0:
            after = 0 if text == "MOTION" else -1
        elif text:
            after += 1
            if after == 2:
                break
    return head


def _motion_rows(path: Path, fh: TextIO, frames: int, column: int, k: int) -> FloatArray:
    """``frames`` rows of ``column`` numbers from ``fh`` (blank lines skipped; ``k``: the
    lines read before them, for the line numbers of errors)."""
    values = np.empty((frames, column))
    i, line = 0, k
    for raw in fh:
        line += 1
        if i == frames:
            break
        words = raw.split()
        if not words:
            continue
        if len(words) != column:
            raise BvhError(
                path, f"a motion row has {len(words)} values, the channels say {column}", line
            )
        try:
            values[i] = [float(w) for w in words]
        except ValueError as exc:
            raise BvhError(path, f"motion data is not numbers ({exc})", line) from None
        i += 1
    if i < frames:
        raise BvhError(path, f"Frames: {frames} but only {i} rows of motion")
    return values


def _numbers(path: Path, words: list[str], line: int) -> FloatArray:
    try:
        return np.array([float(w) for w in words])
    except ValueError:
        raise BvhError(path, f"expected numbers, got {' '.join(words)!r}", line) from None


def _motion_header(path: Path, lines: list[str], k: int) -> tuple[int, float, int]:
    """``Frames:`` and ``Frame Time:`` after MOTION; returns them and the first data line."""
    found: dict[str, str] = {}
    while k < len(lines) and len(found) < 2:
        text = lines[k].strip()
        k += 1
        if not text:
            continue
        name, _, value = text.partition(":")
        if name.strip() not in ("Frames", "Frame Time"):
            raise BvhError(path, f"expected 'Frames:' and 'Frame Time:', got {text!r}", k)
        found[name.strip()] = value.strip()
    try:
        frames = int(found.get("Frames", ""))
        frame_time = float(found.get("Frame Time", ""))
    except ValueError:
        raise BvhError(path, "'Frames:' or 'Frame Time:' is not a number", k) from None
    if frames < 2:
        raise BvhError(path, f"needs >= 2 frames (got {frames})")
    lo, hi = FRAME_TIME_RANGE
    if not (math.isfinite(frame_time) and lo <= frame_time <= hi):
        raise BvhError(
            path, f"Frame Time: {frame_time:.6g} s is not a frame time ({lo:g}-{hi:g} s, "
            f"{1 / hi:g} Hz to {1 / lo:g} Hz)", k,
        )  # fmt: skip
    return frames, frame_time, k


def global_pose(
    motion: BvhMotion, index: int, root_absolute: bool = False
) -> tuple[FloatArray, FloatArray]:
    """Positions (N, 3, file units) and rotation matrices (N, 3, 3) of joint ``index`` in the
    BVH world, composing the chain from the root. ``root_absolute``: the root's position
    channels are its position, not added to its ``OFFSET`` (see :func:`root_position_absolute`)."""
    chain = []
    j = index
    while j >= 0:
        chain.append(motion.joints[j])
        j = motion.joints[j].parent
    n = len(motion.values)
    pos = np.zeros((n, 3))
    rot = Rotation.identity(n)
    for joint in reversed(chain):  # root first: x_parent = R_local x_child + t_local
        t_local = np.tile(joint.offset, (n, 1))
        replace = root_absolute and joint.parent < 0
        order, angles = "", []
        for c, name in enumerate(joint.channels):
            col = motion.values[:, joint.first_channel + c]
            if name in _AXES:
                if replace:
                    t_local[:, _AXES[name]] = col
                else:
                    t_local[:, _AXES[name]] += col
            else:
                order += name[0].upper()
                angles.append(col)
        pos = pos + rot.apply(t_local)
        if order:
            # intrinsic rotations in the listed order: R = R_c1 · R_c2 · R_c3
            rot = rot * Rotation.from_euler(order, np.column_stack(angles), degrees=True)
    return pos, rot.as_matrix()


def rest_height(motion: BvhMotion, axis: int = 1) -> float:
    """Extent of the rest-pose skeleton along the file's ``axis`` (1: Y, the BVH up axis;
    2: Z), in file units."""
    heights = np.zeros(len(motion.joints))
    for i, joint in enumerate(motion.joints):  # parents come before their children
        heights[i] = joint.offset[axis] + (heights[joint.parent] if joint.parent >= 0 else 0.0)
    return float(np.ptp(heights))


#: The root's position channels read as its position when, along the up axis, their median is
#: within this fraction of its OFFSET (see :func:`root_position_absolute`).
ROOT_ABSOLUTE_TOL = 0.1


def root_position_absolute(motion: BvhMotion, axis: int) -> bool:
    """Whether the file's root position channels hold the root's position rather than a
    displacement from its ``OFFSET``.

    The Biovision format adds the root's channels to its offset (Meredith & Maddock, *Motion
    capture file formats explained*, 2001: "for the root object, the translation data will be
    the sum of the offset data and the translation data from the motion section"), and most
    files have a zero root offset, where both readings agree. Some exporters write the rest
    pose's hip height as the offset *and* the absolute position in the channels: the sum would
    put the hips at twice their height (a walking take's pelvis at 1.8 m, feet in the air).
    Along the up axis ``axis``, a root offset of at least a quarter of the skeleton's rest
    height whose channels' median is within :data:`ROOT_ABSOLUTE_TOL` of it is read as
    absolute channels — the reading that keeps the hips at their rest height."""
    root = motion.joints[0]
    name = "XYZ"[axis] + "position"
    if name not in root.channels:
        return False
    off = float(root.offset[axis])
    if abs(off) < 0.25 * rest_height(motion, axis):
        return False
    col = motion.values[:, root.first_channel + root.channels.index(name)]
    return abs(float(np.median(col)) - off) <= ROOT_ABSOLUTE_TOL * abs(off)


def guess_units(height: float) -> str | None:
    """The unit that makes a skeleton of rest height ``height`` 1–2.5 m tall (None: none)."""
    for unit in ("m", "in", "cm", "mm"):
        if 1.0 <= height * UNIT_SCALE[unit] <= 2.5:
            return unit
    return None


@dataclass
class BvhTorso:
    """A joint's trajectory read from a BVH file, with what the read decided."""

    trajectory: TorsoTrajectory
    joint: str
    frames: int
    rate: float
    units: str
    units_guessed: bool
    up: str
    up_detected: bool = False
    skipped_rest: bool = False
    root_absolute: bool = False
    body: list[str] = field(default_factory=list)  # the wearer's segments found (BODY_SEGMENTS)

    @property
    def report(self) -> str:
        """One line for the CLI."""
        how = "from the skeleton's height" if self.units_guessed else "as given"
        up_how = " (detected)" if self.up_detected else ""
        rest = "; the rest-pose first frame skipped" if self.skipped_rest else ""
        root = ("; root positions read as absolute (the file repeats the root's rest offset "
                "in them)" if self.root_absolute else "")  # fmt: skip
        body = f"; the wearer's {', '.join(self.body)} from their joints" if self.body else ""
        return (
            f"BVH, {self.rate:g} Hz, {self.frames} frames, units {self.units} ({how}), "
            f"{self.up} up{up_how}; torso = joint {self.joint}{rest}{root}{body}"
        )


#: Torso joint names, best first (compared without case and without a ``prefix:``): MVN's BVH
#: names T8 ``Chest4`` (its chain Chest … Chest4), Mixamo/Rokoko/Blender ``Spine2``, the CMU
#: and mocap-bank files ``Spine1``/``Spine``, others ``Chest``/``UpperChest``/``Thorax``.
TORSO_JOINTS = ("T8", "Chest4", "Spine2", "Chest3", "UpperChest", "Spine3", "Chest2",
                "Spine1", "Chest", "Thorax", "Spine")  # fmt: skip


def pick_torso_joint(names: list[str]) -> str | None:
    """The joint of ``names`` that best stands for the T8 torso (:data:`TORSO_JOINTS`), or
    None when none matches."""
    bare = {n.split(":")[-1].lower(): n for n in reversed(names)}
    for want in TORSO_JOINTS:
        if want.lower() in bare:
            return bare[want.lower()]
    return None


def detect_up(motion: BvhMotion, index: int) -> str:
    """The file's up axis, ``y`` or ``z``: the larger component of the rest-pose chain from the
    root to the ``Head`` joint (or to ``index``, the torso, where there is no head) — a person
    stands along it."""
    names = [j.name.split(":")[-1].lower() for j in motion.joints]
    j = names.index("head") if "head" in names else index
    v = np.zeros(3)
    while motion.joints[j].parent >= 0:
        v += motion.joints[j].offset
        j = motion.joints[j].parent
    return "z" if abs(v[2]) > abs(v[1]) else "y"


#: A rest-pose first frame jumps to the take by more than this (deg) and ten times the take's
#: own typical step.
REST_JUMP_DEG = 5.0


def rest_first_frame(motion: BvhMotion) -> bool:
    """True when frame 0 is a rest pose written before the take (MVN's BVH export: every
    rotation channel exactly 0, then a jump to the take's first pose) — not a take that merely
    starts at zero angles and moves on smoothly."""
    rot = [j.first_channel + c for j in motion.joints for c, name in enumerate(j.channels)
           if name not in _AXES]  # fmt: skip
    if not rot or len(motion.values) < 4:
        return False
    v = motion.values[:, rot]
    if not np.all(v[0] == 0.0):
        return False
    steps = np.max(np.abs(np.diff(v, axis=0)), axis=1)
    return bool(steps[0] > max(REST_JUMP_DEG, 10.0 * float(np.median(steps[1:]))))


def read_bvh_torso(
    path: str | Path, joint: str | None = None, *, units: str | None = None,
    up: str | None = None,
) -> BvhTorso:
    """The global pose of ``joint`` (None: chosen by :func:`pick_torso_joint`) over a BVH
    file, in Σ_I (m, Z up), t from 0 s; ``up`` None: detected (:func:`detect_up`). A rest-pose
    first frame (:func:`rest_first_frame`) is left out."""  # fmt: skip
    if units is not None and units not in UNIT_SCALE:
        raise BvhError(path, f"--units {units!r}: expected one of {', '.join(UNIT_SCALE)}")
    if up not in (None, "y", "z"):
        raise BvhError(path, f"--up {up!r}: expected y or z")
    motion = parse_bvh(path)
    if joint is None:
        names = [j.name for j in motion.joints]
        joint = pick_torso_joint(names)
        if joint is None:
            raise BvhError(
                path, f"no joint looks like the torso (T8, Chest4, Spine2, …): give --joint; "
                f"joints: {', '.join(names)}"
            )
    index = motion.joint(joint, path)
    up_detected = up is None
    up = detect_up(motion, index) if up is None else up
    skipped_rest = rest_first_frame(motion)
    if skipped_rest:
        motion = BvhMotion(motion.joints, motion.frame_time, motion.values[1:])
    guessed = units is None
    if units is None:
        height = rest_height(motion, 1 if up == "y" else 2)
        units = guess_units(height)
        if units is None:
            raise BvhError(
                path, f"cannot tell the units (rest-pose height {height:g}): give --units"
            )
    root_absolute = root_position_absolute(motion, 1 if up == "y" else 2)
    p, q = _in_sigma_i(motion, index, root_absolute, UNIT_SCALE[units], up)
    t = np.arange(len(p)) * motion.frame_time
    traj = TorsoTrajectory(
        t,
        p,
        q,
        name=Path(path).stem,
        source=f"{path} (joint {joint}, units {units}, {up} up)",
        recorded=True,
    )
    segments, head_q, found = body_segments(motion, root_absolute, UNIT_SCALE[units], up)
    if found:
        traj.with_body(segments, head_q)
    return BvhTorso(traj, joint, len(p), 1.0 / motion.frame_time, units, guessed, up,
                    up_detected, skipped_rest, root_absolute, found)  # fmt: skip


def _in_sigma_i(motion: BvhMotion, index: int, root_absolute: bool, scale: float,
                up: str) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """Joint ``index``'s positions (N, 3; m) and orientations (N, 4; w, x, y, z) in Σ_I (Z up):
    the file's units scaled, a Y-up file's world and joint axes re-expressed."""
    p, r = global_pose(motion, index, root_absolute)
    p = p * scale
    if up == "y":
        m = Y_UP_TO_Z_UP
        p = p @ m.T
        r = m @ r @ m.T  # world and joint axes both re-expressed in Σ_I
    quat_xyzw = Rotation.from_matrix(r).as_quat()
    return p, np.column_stack((quat_xyzw[:, 3], quat_xyzw[:, :3]))


#: The joints standing for each of :data:`~sracomp.motion.trajectory.BODY_SEGMENTS` (whose
#: origin is its proximal joint), best first, compared like :data:`TORSO_JOINTS` with
#: ``Right``/``Left`` for ``{side}``: Mixamo, Rokoko and the CMU files name the upper arm
#: ``{side}Arm`` (their ``{side}Shoulder`` is the clavicle), MVN Studio's BVH export names the
#: shoulder joint ``{side}Shoulder`` after a ``{side}Collar`` (the clavicle), its elbow
#: ``{side}Elbow`` and wrist ``{side}Wrist``; Biovision's own ``{side}UpArm``/``{side}LowArm``.
BODY_JOINTS = {
    "Neck": ("Neck",),
    "Head": ("Head",),
    "UpperArm": ("{side}UpperArm", "{side}Arm", "{side}UpArm", "{side}Shoulder"),
    "ForeArm": ("{side}ForeArm", "{side}Forearm", "{side}LowArm", "{side}Elbow"),
    "Hand": ("{side}Hand", "{side}Wrist"),
}


def body_joint(names: list[str], segment: str) -> str | None:
    """The joint of ``names`` standing for ``segment`` (one of BODY_SEGMENTS), or None;
    ``{side}Shoulder`` only where a ``{side}Collar`` shows it is the shoulder joint itself."""
    bare = {n.split(":")[-1].lower(): n for n in reversed(names)}
    side = next((s for s in ("Right", "Left") if segment.startswith(s)), "")
    for want in BODY_JOINTS[segment[len(side):]]:
        name = want.format(side=side)
        if name.endswith("Shoulder") and f"{side}collar".lower() not in bare:
            continue
        if name.lower() in bare:
            return bare[name.lower()]
    return None


def body_segments(motion: BvhMotion, root_absolute: bool, scale: float,
                  up: str) -> tuple[FloatArray, FloatArray | None, list[str]]:  # fmt: skip
    """The wearer's segment origins ((N, 8, 3) m in Σ_I, NaN rows where the file has no joint
    for one; :func:`body_joint`), the head joint's orientation ((N, 4) w, x, y, z, or None) and
    the segments found. In the rest pose every BVH joint's axes are the file's, as the Xsens
    segments' are the torso's in N-pose, so the head's turn relative to the torso carries over;
    its forward is the file's forward (+Z in Y-up files)."""
    names = [j.name for j in motion.joints]
    n = len(motion.values)
    segments = np.full((n, len(BODY_SEGMENTS), 3), np.nan)
    head_q, found = None, []
    for k, segment in enumerate(BODY_SEGMENTS):
        joint = body_joint(names, segment)
        if joint is None:
            continue
        p, q = _in_sigma_i(motion, names.index(joint), root_absolute, scale, up)
        segments[:, k] = p
        found.append(segment)
        if segment == "Head":
            head_q = q
    return segments, head_q, found


def write_bvh(
    out: Path,
    joints: list[tuple[str, int, FloatArray]],
    positions: FloatArray,
    euler_zxy_deg: FloatArray,
    frame_time: float,
) -> None:
    """Write a BVH file: ``joints`` as (name, parent index, offset), the root's position
    channels (N, 3) and every joint's ``Zrotation Xrotation Yrotation`` (N, J, 3) (tests)."""
    lines = ["HIERARCHY"]

    def emit(i: int, depth: int) -> None:
        name, parent, offset = joints[i]
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if parent < 0 else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {offset[0]:.6f} {offset[1]:.6f} {offset[2]:.6f}")
        chans = "Zrotation Xrotation Yrotation"
        if parent < 0:
            lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition {chans}")
        else:
            lines.append(f"{pad}  CHANNELS 3 {chans}")
        children = [c for c, (_, p, _) in enumerate(joints) if p == i]
        for c in children:
            emit(c, depth + 1)
        if not children:
            lines.extend(
                [f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0 0.1 0", f"{pad}  }}"]
            )
        lines.append(pad + "}")

    emit(0, 0)
    n = len(positions)
    lines += ["MOTION", f"Frames: {n}", f"Frame Time: {frame_time:.8f}"]
    for k in range(n):
        vals = list(positions[k]) + list(np.asarray(euler_zxy_deg[k]).reshape(-1))
        lines.append(" ".join(f"{v:.6f}" for v in vals))
    out.write_text("\n".join(lines) + "\n")
