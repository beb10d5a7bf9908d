"""Xsens MVNX recordings (versions 3 and 4): a streaming reader and a small writer.

MVNX is XML in the namespace ``http://www.xsens.com/mvn/mvnx``::

    <mvnx version="4">
      <subject frameRate="60" segmentCount="23" ...>
        <segments><segment label="Pelvis" id="1">...</segment>...</segments>
        <frames segmentCount="23" ...>
          <frame time="0" index="-1" ms="..." type="identity">...</frame>   calibration
          <frame time="0" index="0" tc="..." ms="..." type="normal">
            <orientation>w x y z (per segment)</orientation>
            <position>x y z (per segment, m)</position>
            <velocity>(m/s)</velocity> <acceleration>(m/s²)</acceleration>
            <angularVelocity>(rad/s, where present)</angularVelocity> ...

World frame Z up; quaternions (w, x, y, z). Frames of type ``identity``, ``tpose``,
``tpose-isb`` and ``npose`` are calibration poses: they are skipped (and counted) by their type
before anything else of them is read, because the versions disagree on their attributes:

* MVN Studio 4.x, MVNX v3 (e.g. the ``Meri-020.mvnx`` fixture): calibration frames carry negative
  indices (``index="-3" type="npose"``, ``index="-2" type="tpose"``);
* MVN Analyze/Animate 2019+, MVNX v4: calibration frames (``identity``, ``tpose``,
  ``tpose-isb``) carry no ``index`` attribute at all (the Dec-2019 MVNX schema makes it
  optional), and some tools write ``index=""``.

Normal frames need an integer ``index``. The reader parses incrementally (an
``xml.etree.ElementTree.XMLPullParser`` fed line by line, so that every error can name the line
it was found on) and drops each frame once read, so memory does not grow with the length of the
recording.

Sample times: ``index / frameRate`` (the ``time`` attribute is rounded to whole milliseconds,
which at 240 Hz gives uneven steps of 4 and 5 ms); ``time`` and ``ms`` are kept as read.

The subject's ``configuration`` (``FullBody``, ``UpperBody``, …) and ``userScenario``
(``singleLevel``, ``noLevel``, …) are kept: an upper-body suit has no leg trackers to place the
body on the floor, and a no-level scenario assumes no floor contact, so MVN keeps the pelvis
near the origin and the torso positions carry the trunk's motion above the pelvis, not the
whole body's (steps, squats, sway from the ankles). In a public MVN 2019 upper-body export
(60 Hz) the pelvis is 0.7 mm from the origin in the first frame and 6.7 mm at frame 109, 1.8 s
in, and the eight leg segments repeat the pelvis's orientation and velocity.
:attr:`MvnxHeader.translation_note` says so, and ``sracomp replay`` prints it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from array import array
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from sracomp.errors import SracompError
from sracomp.motion.trajectory import BODY_SEGMENTS, TorsoTrajectory, check_samples
from sracomp.spatial import FloatArray

NAMESPACE = "http://www.xsens.com/mvn/mvnx"
_NS = "{" + NAMESPACE + "}"
CALIBRATION_TYPES = ("identity", "tpose", "tpose-isb", "npose")
#: Per-segment value counts of the frame children sracomp reads.
CHANNELS = {
    "orientation": 4,
    "position": 3,
    "velocity": 3,
    "acceleration": 3,
    "angularVelocity": 3,
}
REQUIRED_CHANNELS = ("orientation", "position")
#: The 23 body segments of MVN, in id order (ids 1..23), as MVNX labels them.
MVN_SEGMENTS = (
    "Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head",
    "RightShoulder", "RightUpperArm", "RightForeArm", "RightHand",
    "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand",
    "RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToe",
    "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe",
)  # fmt: skip


class MvnxError(SracompError):
    """A problem in an MVNX file: names the file, the line and the frame (where known) and what
    is wrong, as ``file:line: frame N: reason``."""

    def __init__(
        self,
        path: str | Path,
        reason: str,
        frame: int | str | None = None,
        line: int | None = None,
    ) -> None:
        self.path = str(path)
        self.frame = frame
        self.line = line
        self.reason = reason
        where = self.path + (f":{line}" if line is not None else "") + ": "
        if frame is not None:
            where += f"frame {frame}: "
        super().__init__(where + reason)


@dataclass
class MvnxHeader:
    """What an MVNX file says about itself before its frames."""

    path: str
    version: str
    frame_rate: float
    segment_count: int
    segments: list[tuple[int, str]] = field(default_factory=list)  # (id, label) in file order
    comment: str = ""
    configuration: str = ""  # the subject's suit configuration, e.g. FullBody, UpperBody
    user_scenario: str = ""  # e.g. singleLevel, noLevel

    @property
    def translation_note(self) -> str | None:
        """A note when the file's positions cannot hold the body's translation (see the module
        docstring): an upper-body configuration or a no-level scenario; None otherwise."""
        upper = self.configuration.lower().startswith("upperbody")
        no_level = self.user_scenario.lower() == "nolevel"
        if not (upper or no_level):
            return None
        why = (f"configuration {self.configuration!r}: no leg trackers place the body on the "
               "floor" if upper else
               f"user scenario {self.user_scenario!r}: no floor contact is assumed")  # fmt: skip
        return (
            f"note: {why}, so MVN keeps the pelvis near the origin and these torso positions "
            "carry the trunk's motion above the pelvis, not the whole body's (steps, squats)"
        )

    def segment_index(self, label: str) -> int:
        """Position of segment ``label`` in each frame's value lists."""
        labels = [lab for _, lab in self.segments]
        if label not in labels:
            raise MvnxError(self.path, f"no segment {label!r}; segments: {', '.join(labels)}")
        return labels.index(label)


@dataclass
class MvnxFrame:
    """One frame of type ``normal``: per-segment arrays (segment order of the header)."""

    index: int
    time_ms: int
    ms: int
    orientation: FloatArray  # (S, 4) w, x, y, z
    position: FloatArray  # (S, 3) m
    velocity: FloatArray | None = None  # (S, 3) m/s
    acceleration: FloatArray | None = None  # (S, 3) m/s²
    angular_velocity: FloatArray | None = None  # (S, 3) rad/s


@dataclass
class MvnxStats:
    """What a read saw: normal frames and skipped calibration frames by type."""

    normal: int = 0
    skipped: dict[str, int] = field(default_factory=dict)


@dataclass
class _ParseState:
    """What :meth:`MvnxReader._parse` has read so far of the header."""

    root_seen: bool = False
    finished: bool = False
    version: str = ""
    frame_rate: float = math.nan
    seg_count: int = -1
    segments: list[tuple[int, str]] = field(default_factory=list)
    comment: str = ""
    configuration: str = ""
    user_scenario: str = ""
    frames_parent: ET.Element | None = None
    frame_line: int = 0


#: The longest line an MVNX file may have (bytes): a frame's element is a few kB on a line;
#: a file of one huge line is refused before it is held in memory.
MAX_LINE_BYTES = 16 << 20


class MvnxReader:
    """Streams the frames of an MVNX file.

    Usage::

        reader = MvnxReader("walk.mvnx")
        for frame in reader.frames():    # header is read first, available as reader.header
            ...
        reader.stats.skipped              # {"identity": 1, "tpose": 1, ...}
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.header: MvnxHeader | None = None
        self.stats = MvnxStats()
        self._line = 0  # the line being parsed (1-based), for error messages

    def frames(self) -> Iterator[MvnxFrame]:
        """Normal frames in file order; raises MvnxError on the first problem."""
        try:
            stream: IO[bytes] = self.path.open("rb")
        except FileNotFoundError:
            raise MvnxError(self.path, "file not found") from None
        except OSError as exc:
            raise MvnxError(self.path, f"cannot open: {exc.strerror or exc}") from None
        self._line = 0
        with stream:
            try:
                yield from self._parse(stream)
            except ET.ParseError as exc:
                what = "truncated file" if "no element found" in str(exc) else "not valid XML"
                detail = f"{what} ({exc})"
                if self.header is None:
                    raise MvnxError(self.path, detail) from None
                raise MvnxError(
                    self.path, f"{detail} after {self.stats.normal} normal frames"
                ) from None

    def _events(self, stream: IO[bytes]) -> Iterator[tuple[str, ET.Element]]:
        """Parser events, fed line by line (in pieces of at most 1 MB) so that :attr:`_line`
        is the line being read; a line longer than MAX_LINE_BYTES is refused as it is read,
        before it costs its size in memory (an MVNX line is a frame's one element: kB)."""
        parser = ET.XMLPullParser(events=("start", "end"))
        self._line, length = 1, 0
        for piece in iter(lambda: stream.readline(1 << 20), b""):
            length += len(piece)
            if length > MAX_LINE_BYTES:
                raise MvnxError(
                    self.path, f"line {self._line} is longer than {MAX_LINE_BYTES >> 20} MB: "
                    "not an MVNX file (its lines are one element of a frame each)"
                )  # fmt: skip
            parser.feed(piece)
            yield from parser.read_events()
            if piece.endswith(b"\n"):
                self._line, length = self._line + 1, 0
        parser.close()
        yield from parser.read_events()

    def _parse(self, stream: IO[bytes]) -> Iterator[MvnxFrame]:
        st = _ParseState()
        for event, elem in self._events(stream):
            if event == "start":
                self._on_start(elem, st)
                continue
            frame = self._on_end(elem, st)
            if frame is not None:
                self.stats.normal += 1
                yield frame
        if not st.root_seen:
            raise MvnxError(self.path, "empty file")
        if not st.finished:
            raise MvnxError(self.path, "truncated file")
        if self.header is None:
            raise MvnxError(self.path, "no <frames> element")

    def _on_start(self, elem: ET.Element, st: _ParseState) -> None:
        """An element starts: the root's version, the subject's rate and segment count, the
        frames' header (once every segment is known), a frame's first line."""
        tag = elem.tag
        if not st.root_seen:
            st.root_seen = True
            if tag != _NS + "mvnx":
                raise MvnxError(
                    self.path,
                    f"root element is {tag!r}, expected <mvnx> in namespace {NAMESPACE}",
                    line=self._line,
                )
            st.version = elem.get("version", "")
            if st.version not in ("3", "4"):
                raise MvnxError(
                    self.path, f"unsupported MVNX version {st.version!r} (3, 4)", line=self._line
                )
        elif tag == _NS + "frame":
            st.frame_line = self._line
        elif tag == _NS + "subject":
            st.frame_rate = _float_attr(self.path, elem, "frameRate", self._line)
            st.seg_count = int(_float_attr(self.path, elem, "segmentCount", self._line))
            st.configuration = elem.get("configuration", "")
            st.user_scenario = elem.get("userScenario", "")
        elif tag == _NS + "frames":
            st.frames_parent = elem
            if st.seg_count <= 0:
                raise MvnxError(
                    self.path, "no <subject segmentCount=...> before frames", line=self._line
                )
            if len(st.segments) != st.seg_count:
                raise MvnxError(
                    self.path,
                    f"{len(st.segments)} <segment> entries but segmentCount={st.seg_count}",
                    line=self._line,
                )
            self.header = MvnxHeader(
                str(self.path), st.version, st.frame_rate, st.seg_count, st.segments,
                st.comment, st.configuration, st.user_scenario,
            )  # fmt: skip

    def _on_end(self, elem: ET.Element, st: _ParseState) -> MvnxFrame | None:
        """An element ends: a segment's id and label, the comment, a frame (returned when
        normal; the frames read are cleared, to keep memory flat), the root."""
        tag = elem.tag
        if tag == _NS + "segment":
            label = elem.get("label")
            try:
                seg_id = int(elem.get("id", ""))
            except ValueError:
                raise MvnxError(
                    self.path, f"segment {label!r} has no integer id", line=self._line
                ) from None
            st.segments.append((seg_id, label or f"segment{seg_id}"))
            elem.clear()
        elif tag == _NS + "comment" and not st.comment:
            st.comment = (elem.text or "").strip()
        elif tag == _NS + "frame":
            frame = self._frame(elem, st.seg_count, st.frame_line)
            if st.frames_parent is not None:
                del st.frames_parent[:]  # keep memory flat
            return frame
        elif tag == _NS + "mvnx":
            st.finished = True
        return None

    def _frame(self, elem: ET.Element, seg_count: int, line: int) -> MvnxFrame | None:
        """One ``<frame>`` that started on ``line``; None for a calibration frame.

        The type is read first: calibration frames are skipped whatever their other
        attributes (v4 writes them without an index, see the module docstring).
        """
        ftype = elem.get("type", "normal")
        if ftype in CALIBRATION_TYPES:
            self.stats.skipped[ftype] = self.stats.skipped.get(ftype, 0) + 1
            return None
        raw_index = elem.get("index")
        if ftype != "normal":
            raise MvnxError(
                self.path,
                f"unknown frame type {ftype!r} (expected normal or one of "
                f"{', '.join(CALIBRATION_TYPES)})",
                raw_index,
                line,
            )
        try:
            index = int(raw_index)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            got = "no index attribute" if raw_index is None else f"index={raw_index!r}"
            raise MvnxError(
                self.path,
                f"normal frame with {got}: expected an integer index "
                f"(after {self.stats.normal} normal frames)",
                line=line,
            ) from None
        values: dict[str, FloatArray] = {}
        for child in elem:
            name = child.tag[len(_NS) :] if child.tag.startswith(_NS) else child.tag
            if name not in CHANNELS:
                continue
            per = CHANNELS[name]
            try:
                arr = np.array((child.text or "").split(), dtype=np.float64)
            except ValueError:
                raise MvnxError(
                    self.path, f"{name} holds a value that is not a number", index, line
                ) from None
            if arr.size != per * seg_count:
                raise MvnxError(
                    self.path,
                    f"{name} has {arr.size} values, expected {per * seg_count} "
                    f"({per} × segmentCount {seg_count})",
                    index,
                    line,
                )
            if not np.all(np.isfinite(arr)):
                raise MvnxError(self.path, f"{name} holds a non-finite value", index, line)
            values[name] = arr.reshape(seg_count, per)
        for name in REQUIRED_CHANNELS:
            if name not in values:
                raise MvnxError(self.path, f"normal frame without <{name}>", index, line)
        try:
            time_ms = int(float(elem.get("time", "0")))
            ms = int(float(elem.get("ms", "0")))
        except ValueError:
            raise MvnxError(
                self.path, "time or ms attribute is not a number", index, line
            ) from None
        return MvnxFrame(
            index=index,
            time_ms=time_ms,
            ms=ms,
            orientation=values["orientation"],
            position=values["position"],
            velocity=values.get("velocity"),
            acceleration=values.get("acceleration"),
            angular_velocity=values.get("angularVelocity"),
        )


def _float_attr(path: Path, elem: ET.Element, name: str, line: int) -> float:
    try:
        value = float(elem.get(name, ""))
    except ValueError:
        raise MvnxError(path, f"<subject> needs a numeric {name} attribute", line=line) from None
    if not (math.isfinite(value) and value > 0):
        raise MvnxError(path, f"<subject> {name} must be > 0, got {value}", line=line)
    return value


@dataclass
class MvnxTorso:
    """A segment's trajectory read from an MVNX file, with what the read saw."""

    trajectory: TorsoTrajectory
    header: MvnxHeader
    stats: MvnxStats
    segment: str


def read_torso(path: str | Path, segment: str = "T8") -> MvnxTorso:
    """The trajectory of ``segment`` (default T8) from an MVNX file, t from 0 s.

    Raises:
        MvnxError: for any problem in the file, naming the file and the frame.
    """
    reader = MvnxReader(path)
    # Flat arrays of doubles: rows of the selected segment only, so nothing else of a frame is
    # kept alive (a numpy row view would keep the whole frame's arrays).
    chunks = {name: array("d") for name in ("p", "q", "v", "w", "body", "head_q")}
    indices = array("q")
    col = -1
    body_cols: list[int] = []  # the wearer's other segments (BODY_SEGMENTS), where present
    head = -1
    has_v = has_w = True
    for frame in reader.frames():
        if col < 0:
            assert reader.header is not None
            col = reader.header.segment_index(segment)
            labels = [lab for _, lab in reader.header.segments]
            body_cols = [labels.index(n) if n in labels else -1 for n in BODY_SEGMENTS]
            head = labels.index("Head") if "Head" in labels else -1
        indices.append(frame.index)
        chunks["p"].extend(frame.position[col])
        chunks["q"].extend(frame.orientation[col])
        for c in body_cols:
            chunks["body"].extend(frame.position[c] if c >= 0 else _NAN3)
        if head >= 0:
            chunks["head_q"].extend(frame.orientation[head])
        has_v = has_v and frame.velocity is not None
        has_w = has_w and frame.angular_velocity is not None
        if has_v:
            chunks["v"].extend(frame.velocity[col])  # type: ignore[index]
        if has_w:
            chunks["w"].extend(frame.angular_velocity[col])  # type: ignore[index]
    header = reader.header
    assert header is not None
    if col < 0:
        header.segment_index(segment)  # a missing segment is the first thing to report
    if len(indices) < 2:
        raise MvnxError(path, f"needs at least 2 normal frames, has {len(indices)}")
    idx = np.frombuffer(indices, dtype=np.int64).astype(np.float64)
    steps = np.diff(idx)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0)) + 1
        raise MvnxError(
            path,
            f"frame index does not increase ({indices[bad - 1]} then {indices[bad]})",
            indices[bad],
        )
    t = (idx - idx[0]) / header.frame_rate

    def rows(name: str, width: int) -> FloatArray:
        return np.frombuffer(chunks[name], dtype=np.float64).reshape(-1, width).copy()

    p, q = rows("p", 3), rows("q", 4)
    problem = check_samples(t, p, q)
    if problem is not None:
        raise MvnxError(path, f"segment {segment}: {problem[1]}", indices[problem[0]])
    traj = TorsoTrajectory(
        t,
        p,
        q,
        rows("v", 3) if has_v else None,
        rows("w", 3) if has_w else None,
        name=Path(path).stem,
        source=f"{path} (segment {segment}, {header.frame_rate:g} Hz, MVNX v{header.version})",
        recorded=True,
    )
    if any(c >= 0 for c in body_cols):
        segments = rows("body", 3).reshape(len(t), len(BODY_SEGMENTS), 3)
        traj.with_body(segments, rows("head_q", 4) if head >= 0 else None)
    return MvnxTorso(traj, header, reader.stats, segment)


_NAN3 = (math.nan, math.nan, math.nan)


# ---------------------------------------------------------------------------------- writing


def _fmt(values: FloatArray) -> str:
    return " ".join(f"{v:.6f}" for v in np.asarray(values).reshape(-1))


def write_mvnx(
    out: IO[str],
    frames: Iterable[MvnxFrame],
    *,
    frame_rate: float,
    segments: Iterable[str] = MVN_SEGMENTS,
    version: int = 4,
    calibration: Iterable[str] = ("identity", "tpose", "tpose-isb"),
    comment: str = "written by sracomp",
) -> int:
    """Write an MVNX file (version 3 or 4) to the text stream ``out``; returns normal frames.

    Values are written with 6 decimals, as MVN does. ``calibration`` frames (all-identity
    orientations, zero positions) are written first in each version's own shape: with negative
    indices in v3 (as MVN Studio 4.x does), without an ``index`` attribute in v4 (as MVN
    2019+ does).
    """
    labels = list(segments)
    n = len(labels)
    out.write('<?xml version="1.0" encoding="UTF-8"?>\n')
    out.write(f'<mvnx xmlns="{NAMESPACE}" version="{version}">\n')
    out.write(f'  <mvn version="sracomp" build="0"/>\n  <comment>{comment}</comment>\n')
    out.write(f'  <subject label="sracomp" frameRate="{frame_rate:g}" segmentCount="{n}">\n')
    out.write("    <segments>\n")
    for i, label in enumerate(labels):
        out.write(f'      <segment label="{label}" id="{i + 1}"><points/></segment>\n')
    out.write("    </segments>\n")
    out.write(f'    <frames segmentCount="{n}">\n')
    ident = _fmt(np.tile([1.0, 0.0, 0.0, 0.0], n))
    zeros = _fmt(np.zeros(3 * n))
    cal = list(calibration)
    for k, ctype in enumerate(cal):
        index = f' index="{k - len(cal)}"' if version < 4 else ""
        out.write(f'      <frame time="0"{index} ms="0" type="{ctype}">\n')
        out.write(f"        <orientation>{ident}</orientation>\n")
        out.write(f"        <position>{zeros}</position>\n      </frame>\n")
    count = 0
    for fr in frames:
        out.write(
            f'      <frame time="{fr.time_ms}" index="{fr.index}" tc="00:00:00:00" '
            f'ms="{fr.ms}" type="normal">\n'
        )
        out.write(f"        <orientation>{_fmt(fr.orientation)}</orientation>\n")
        out.write(f"        <position>{_fmt(fr.position)}</position>\n")
        for tag, arr in (
            ("velocity", fr.velocity),
            ("acceleration", fr.acceleration),
            ("angularVelocity", fr.angular_velocity),
        ):
            if arr is not None:
                out.write(f"        <{tag}>{_fmt(arr)}</{tag}>\n")
        out.write("      </frame>\n")
        count += 1
    out.write("    </frames>\n  </subject>\n</mvnx>\n")
    return count


#: Where each segment of the stand-in body sits relative to T8 (m; MVN's axes: x forward, y
#: left, z up): rough proportions of a 1.75 m adult standing, feet on the floor when T8 is at
#: 1.3 m — a stand-in for the segments a player must send besides the torso, not a body model.
STAND_IN_BODY: dict[str, np.ndarray] = {name: np.array(xyz, dtype=np.float64) for name, xyz in {
    "Pelvis": (0.0, 0.0, -0.35), "L5": (0.0, 0.0, -0.25), "L3": (0.0, 0.0, -0.17),
    "T12": (0.0, 0.0, -0.09), "T8": (0.0, 0.0, 0.0), "Neck": (0.0, 0.0, 0.22),
    "Head": (0.0, 0.0, 0.32),
    "RightShoulder": (0.0, -0.07, 0.16), "RightUpperArm": (0.0, -0.18, 0.16),
    "RightForeArm": (0.0, -0.18, -0.12), "RightHand": (0.0, -0.18, -0.38),
    "LeftShoulder": (0.0, 0.07, 0.16), "LeftUpperArm": (0.0, 0.18, 0.16),
    "LeftForeArm": (0.0, 0.18, -0.12), "LeftHand": (0.0, 0.18, -0.38),
    "RightUpperLeg": (0.0, -0.09, -0.40), "RightLowerLeg": (0.0, -0.09, -0.85),
    "RightFoot": (0.0, -0.09, -1.25), "RightToe": (0.15, -0.09, -1.30),
    "LeftUpperLeg": (0.0, 0.09, -0.40), "LeftLowerLeg": (0.0, 0.09, -0.85),
    "LeftFoot": (0.0, 0.09, -1.25), "LeftToe": (0.15, 0.09, -1.30),
}.items()}  # fmt: skip


def frames_from_trajectory(
    traj: TorsoTrajectory,
    *,
    rate: float = 60.0,
    segment: str = "T8",
    segments: Iterable[str] = MVN_SEGMENTS,
) -> Iterator[MvnxFrame]:
    """MVNX frames of a body that moves rigidly with ``traj`` (resampled at ``rate`` Hz).

    ``segment`` carries the trajectory exactly; every other segment is a stand-in placed at a
    fixed offset from it (:data:`STAND_IN_BODY`) with the same orientation and velocities
    (enough for tests and demos, not a body model).
    """
    labels = list(segments)
    n = len(labels)
    col = labels.index(segment)
    here = STAND_IN_BODY.get(labels[col], np.zeros(3))
    offsets = np.array([STAND_IN_BODY.get(name, here) - here for name in labels])
    times = np.arange(0.0, traj.duration + 0.5 / rate, 1.0 / rate)
    p, q, v, w = traj.interpolate(traj.t[0] + times)
    acc = np.gradient(v, times, axis=0) if len(times) > 1 else np.zeros_like(v)
    for k, t in enumerate(times):
        pos = p[k] + offsets
        yield MvnxFrame(
            index=k,
            time_ms=round(1000.0 * t),
            ms=round(1000.0 * t),
            orientation=np.tile(q[k], (n, 1)),
            position=pos,
            velocity=np.tile(v[k], (n, 1)),
            acceleration=np.tile(acc[k], (n, 1)),
            angular_velocity=np.tile(w[k], (n, 1)),
        )
