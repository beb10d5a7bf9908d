"""Torso trajectories from optical motion capture: C3D files of markers (Vicon, OptiTrack,
Qualisys, …).

The torso pose is the rigid-body fit of three or more named markers (e.g. a cluster on the
wearer's back or the arm's harness): at the first frame where all of them are visible the
marker set is taken as the body's reference shape; the torso frame Σ_H is placed at their
centroid, z up and x along the subject's heading (below); in every other frame the rotation and
translation that carry the reference shape onto the markers seen (least squares,
Kabsch/Umeyama by SVD) give Σ_H in Σ_I. The fit's residual (RMS distance of the fitted to the
measured markers) says how rigid the marker set really was.

Heading: the lab's axes are not the subject's (a subject facing −x would get the "right
shoulder" arm on their left). The torso's forward axis is taken from the markers' names, as
the Plug-in Gait and similar sets name them: left minus right of the L…/R… pairs (``LBAK``/
``RBAK``, ``LSHO``/``RSHO``, …) is the subject's left, or front minus back (``CLAV``, ``STRN``,
``STER``, ``XIPH`` against ``C7``, ``T10``, ``T8``, ``BACK``) its forward, both horizontal at the
first complete frame; ``heading`` (rad about z, the torso's x in the lab) overrides it, and
without either the lab's axes are kept and the report says so.

Marker labels: Vicon writes ``Subject:LABEL``; a label given without the prefix matches the one
file label that ends in ``:LABEL``.

A marker is missing in a frame when the file marks it so (C3D's residual word < 0) or its
coordinates are not finite; a frame with fewer than three of the named markers is left out
(the trajectory interpolates across it) and counted.

Units: the POINT:UNITS parameter (``mm``, ``cm``, ``m``), or ``units`` when given. Up axis: the
POINT:Y_SCREEN parameter (``+Z`` for the Z-up convention of Vicon and Qualisys, ``+Y`` for
Y-up exports such as OptiTrack Motive's), or ``up`` when given; Y-up data are turned into the
Z-up world Σ_I of sracomp by the proper rotation ``(x, y, z) → (z, x, y)``.

Reading uses the ``c3d`` package from PyPI (pure Python over numpy, reads the Intel, DEC and
MIPS processor formats); it is imported only here (``pip install 'sracomp[mocap]'``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sracomp.errors import SracompError, name_list
from sracomp.io.marker_sets import Detected, detect_marker_set, trunk_markers
from sracomp.motion.trajectory import TorsoTrajectory
from sracomp.spatial import FloatArray

UNIT_SCALE = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254}
#: World axes of Σ_I (Z up) from a Y-up capture: x' = z, y' = x, z' = y (a rotation, det +1).
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


class C3dError(SracompError):
    """A problem with a C3D file or the markers asked of it."""


@dataclass
class MarkerTorso:
    """A torso trajectory fitted to markers, with what the fit saw."""

    trajectory: TorsoTrajectory
    markers: list[str]
    rate: float
    units: str
    up: str
    frames: int  # frames in the file
    used: int  # frames with >= 3 of the markers
    residual_rms: float  # m, over the used frames
    residual_max: float  # m
    heading: float = 0.0  # rad, the torso's x axis in the lab at the first complete frame
    heading_from: str = "the lab's axes"
    notes: tuple[str, ...] = ()

    @property
    def report(self) -> str:
        """One line for the CLI (and a line per note)."""
        line = (
            f"C3D, {self.rate:g} Hz, {self.frames} frames ({self.frames - self.used} without 3 "
            f"of the markers), units {self.units}, {self.up} up; torso fitted to "
            f"{', '.join(self.markers)}: residual RMS {1000 * self.residual_rms:.2f} mm, "
            f"max {1000 * self.residual_max:.2f} mm; heading "
            f"{round(np.degrees(self.heading)) % 360}° ({self.heading_from})"
        )
        return "\n".join((line, *self.notes))


FRONT = ("CLAV", "STRN", "STER", "XIPH", "STERNUM", "CHEST")
BACK = ("C7", "T10", "T8", "BACK", "RBAK", "LBAK", "T12")


#: What pads a C3D string: spaces (Vicon) or NUL bytes (OptiTrack Motive, others).
C3D_PADDING = " \x00\t\r\n"


def c3d_text(text: str) -> str:
    """A C3D string parameter or label without its padding (spaces or NULs, at either end)."""
    return str(text).strip(C3D_PADDING)


def bare(label: str) -> str:
    """A marker label without its ``Subject:`` prefix (and the padding)."""
    return c3d_text(c3d_text(label).split(":")[-1])


def resolve_markers(path: Path, asked: list[str], labels: list[str]) -> list[int]:
    """File columns of the ``asked`` labels: exact, or the one label whose unprefixed name
    matches (C3dError listing the file's labels when absent or ambiguous)."""
    cols = []
    for name in asked:
        if name in labels:
            cols.append(labels.index(name))
            continue
        hits = [i for i, lab in enumerate(labels) if bare(lab) == bare(name)]
        if len(hits) != 1:
            why = "no marker" if not hits else "several markers match"
            raise C3dError(f"{path}: {why} {name!r}; markers: " + name_list(labels))
        cols.append(hits[0])
    return cols


def subject_heading(names: list[str], xyz: FloatArray) -> tuple[float, str] | None:
    """The subject's heading (rad about z) from marker names and one frame's positions
    (M, 3, Σ_I): left minus right of the L/R pairs is the subject's y, or front minus back
    its x (horizontal parts); None when the names give neither."""
    names = [bare(n).upper() for n in names]
    pairs = [(names.index("L" + n[1:]), i) for i, n in enumerate(names)
             if n.startswith("R") and "L" + n[1:] in names]  # fmt: skip
    if pairs:
        left = np.mean([xyz[li] - xyz[ri] for li, ri in pairs], axis=0)
        if np.hypot(left[0], left[1]) > 1e-6:
            how = "/".join(f"{names[li]}-{names[ri]}" for li, ri in pairs)
            return float(np.arctan2(-left[0], left[1])), f"from the left-right pairs {how}"
    front = [i for i, n in enumerate(names) if n in FRONT]
    back = [i for i, n in enumerate(names) if n in BACK]
    if front and back:
        fwd = xyz[front].mean(axis=0) - xyz[back].mean(axis=0)
        if np.hypot(fwd[0], fwd[1]) > 1e-6:
            return float(np.arctan2(fwd[1], fwd[0])), "from the front and back markers"
    return None


def _import_c3d() -> Any:
    try:
        import c3d
    except ImportError:
        raise C3dError(
            "reading C3D needs the c3d package: pip install 'sracomp[mocap]' (or pip install c3d)"
        ) from None
    return c3d


def kabsch(ref: FloatArray, pts: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Rotations and translations carrying ``ref`` onto ``pts`` in the least-squares sense.

    ``ref`` is (M, 3) with its centroid at the origin; ``pts`` is (N, M, 3). Returns ``R``
    (N, 3, 3) and ``t`` (N, 3) with ``pts[k] ≈ ref @ R[k].T + t[k]`` (Kabsch 1976; the sign
    correction keeps ``det R = +1``). Batched over frames with numpy's SVD.
    """
    centroid = pts.mean(axis=1)
    h = np.einsum("mi,nmj->nij", ref, pts - centroid[:, None, :])  # Σ ref ⊗ (p - c)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.einsum("nij,njk->nik", u, vt)))
    fix = np.ones((len(pts), 3))
    fix[:, 2] = d
    rot = np.einsum("nji,nj,nkj->nik", vt, fix, u)  # V diag(1, 1, d) Uᵀ
    return rot, centroid


def _param_str(reader: Any, group: str, name: str) -> str:
    param = reader.get(f"{group}:{name}")
    if param is None:
        return ""
    try:
        return c3d_text(param.string_value)
    except (AttributeError, ValueError, UnicodeDecodeError):
        return ""


def read_c3d_torso(
    path: str | Path,
    markers: list[str] | None,
    *,
    units: str | None = None,
    up: str | None = None,
    heading: float | None = None,
) -> MarkerTorso:
    """The torso trajectory of a C3D file, fitted to ``markers`` (≥ 3 labels; None: the trunk
    markers of the standard set the file's labels match, :mod:`sracomp.io.marker_sets`, the
    choice said in the notes); ``heading``
    (rad about z) the torso's forward axis in the lab, default from the marker names (see the
    module docstring).

    Raises:
        C3dError: unreadable file, unknown markers (the message lists the file's labels),
            too few frames with the markers.
    """
    c3d = _import_c3d()
    path = Path(path)
    if markers is not None and (len(markers) < 3 or len(set(markers)) != len(markers)):
        raise C3dError("--markers needs three or more different marker labels")
    if units is not None and units not in UNIT_SCALE:
        raise C3dError(f"--units {units!r}: expected one of {', '.join(UNIT_SCALE)}")
    if up is not None and up not in ("y", "z"):
        raise C3dError(f"--up {up!r}: expected y or z")
    try:
        with path.open("rb") as handle, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "No analog data found": markers are all we read
            reader = c3d.Reader(handle)
            labels = [c3d_text(lab) for lab in reader.point_labels]
            auto = markers is None
            if markers is None:
                detected: Detected | None = trunk_markers(labels, str(path))
                markers = detected.trunk
            else:  # the torso the user's markers; the head and arms a standard set's, if any
                detected = detect_marker_set(labels)
            cols = resolve_markers(path, markers, labels)
            body = body_columns(detected, labels) if detected is not None else {}
            cols = cols + [c for c in dict.fromkeys(i for ids in body.values() for i in ids)
                           if c not in cols]  # fmt: skip
            header_frames = int(reader.last_frame) - int(reader.first_frame) + 1
            rate = float(reader.point_rate)
            file_units = _param_str(reader, "POINT", "UNITS").lower() or "mm"
            y_screen = _param_str(reader, "POINT", "Y_SCREEN").upper()
            frames = [
                points[cols, :4].astype(np.float64)
                for _, points, _ in reader.read_frames(copy=False, check_nan=True)
            ]
    except SracompError:
        raise
    except FileNotFoundError:
        raise C3dError(f"{path}: file not found") from None
    except Exception as exc:  # the c3d package raises ValueError/AssertionError/struct.error
        raise C3dError(f"{path}: not a readable C3D file ({type(exc).__name__}: {exc})") from None
    if not (np.isfinite(rate) and rate > 0):
        raise C3dError(f"{path}: point rate {rate} is not > 0")
    units = units or file_units
    if units not in UNIT_SCALE:
        raise C3dError(f"{path}: POINT:UNITS is {file_units!r}; give --units (mm, cm, m, in)")
    up = up or ("y" if y_screen == "+Y" else "z")
    data = np.array(frames)  # (N, M, 4): x, y, z, residual
    padding = 0
    if data.ndim == 3 and header_frames != len(data):
        data, padding = _without_padding(data)
    if data.ndim != 3 or len(data) < 2:
        raise C3dError(f"{path}: needs at least 2 frames, has {len(data)}")
    xyz = data[:, :, :3] * UNIT_SCALE[units]
    if up == "y":
        xyz = xyz @ Y_UP_TO_Z_UP.T
    seen = (data[:, :, 3] >= 0.0) & np.all(np.isfinite(xyz), axis=2)
    n_trunk = len(markers)
    torso = _fit(path, xyz[:, :n_trunk], seen[:, :n_trunk], [labels[c] for c in cols[:n_trunk]],
                 rate, units, up, heading)  # fmt: skip
    if body:
        where = {c: k for k, c in enumerate(cols)}
        usable = seen[:, :n_trunk].sum(axis=1) >= 3
        segments = body_segments({name: [where[c] for c in ids] for name, ids in body.items()},
                                 xyz[usable], seen[usable], torso.trajectory)  # fmt: skip
        if segments is not None:
            torso.trajectory.with_body(segments)
            torso.notes += (f"the wearer's segments from the markers: {', '.join(body)}",)
    if detected is not None and auto:
        torso.notes += (detected.note(),)
    if header_frames != len(data):
        cut = f" ({padding} all-zero padding frames at its end left out)" if padding else ""
        torso.notes += (
            f"note: the header says {header_frames} frames, the file holds {len(data)}{cut}: "
            "replaying the frames it holds",
        )
    return torso


def body_columns(detected: Detected, labels: list[str]) -> dict[str, list[int]]:
    """The marker columns of the wearer's segments (:data:`~sracomp.motion.trajectory.
    BODY_SEGMENTS`) in a file whose standard set was detected: the head markers (their
    centroid: the head's centre), C7 (the neck's origin), and per side the shoulder (the upper
    arm's origin), elbow (the forearm's) and wrist (the hand's) markers — sides by the names'
    L / R prefix."""
    index = {lab: i for i, lab in enumerate(labels)}
    out: dict[str, list[int]] = {}
    if detected.head:
        out["Head"] = [index[lab] for lab in detected.head]
    neck = [lab for lab in detected.trunk if bare(lab) in ("C7", "CV7")]
    if neck:
        out["Neck"] = [index[neck[0]]]
    for part, segment in (("shoulder", "UpperArm"), ("elbow", "ForeArm"), ("wrist", "Hand")):
        for side, word in (("L", "Left"), ("R", "Right")):
            ids = [index[lab] for lab in detected.arms.get(part, [])
                   if bare(lab).startswith(side)]  # fmt: skip
            if ids:
                out[word + segment] = ids
    return out


def body_segments(columns: dict[str, list[int]], xyz: FloatArray, seen: np.ndarray,
                  torso: TorsoTrajectory) -> FloatArray | None:  # fmt: skip
    """The segments' origins ((N, 8, 3), m) of ``columns`` (segment → marker columns of
    ``xyz``, (N, M, 3), rows of the torso's samples): each the mean of its markers seen in a
    frame, gaps filled linearly in time (a segment never seen stays NaN); the head's origin
    (C1) the markers' centroid less the head's offset turned with the torso, so the head's
    sphere is centred on them."""
    from sracomp.body.model import HEAD_OFFSET
    from sracomp.motion.trajectory import BODY_SEGMENTS
    from sracomp.spatial import quat_to_matrix

    n = len(torso.t)
    out = np.full((n, len(BODY_SEGMENTS), 3), np.nan)
    frames = np.arange(n)
    any_seen = False
    for name, ids in columns.items():
        vis = seen[:, ids]
        pts = np.where(vis[:, :, None], xyz[:, ids], 0.0)
        count = vis.sum(axis=1)
        ok = count > 0
        if ok.sum() < 2:
            continue
        mean = pts.sum(axis=1)[ok] / count[ok][:, None]
        row = np.column_stack([np.interp(frames, frames[ok], mean[:, k]) for k in range(3)])
        if name == "Head":
            rot = np.array([quat_to_matrix(q) for q in torso.q])
            row = row - rot @ np.asarray(HEAD_OFFSET)
        out[:, BODY_SEGMENTS.index(name)] = row
        any_seen = True
    return out if any_seen else None


def _without_padding(data: FloatArray) -> tuple[FloatArray, int]:
    """``data`` (N, M, 4) without its trailing frames whose every value is exactly zero — the
    zero bytes that pad a C3D's last 512-byte block, read as frames when the header's frame
    count (e.g. a saturated 65 535) is more than the file holds — and how many there were."""
    zero = np.all(data == 0.0, axis=(1, 2))
    n = len(data)
    while n > 0 and zero[n - 1]:
        n -= 1
    return data[:n], len(data) - n


def _fit_frames(
    ref: FloatArray, xyz: FloatArray, seen: np.ndarray, usable: np.ndarray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Rigid fit of the shape ``ref`` (M, 3, body frame) in every usable frame, one batched fit
    per visibility pattern (the subset of markers seen). Returns R (N, 3, 3), the origin (N, 3)
    and the residual RMS (N,), NaN where not usable."""
    n = len(xyz)
    rot = np.full((n, 3, 3), np.nan)
    pos = np.full((n, 3), np.nan)
    resid = np.full(n, np.nan)
    patterns, which = np.unique(seen[usable], axis=0, return_inverse=True)
    frames = np.flatnonzero(usable)
    for k, mask in enumerate(patterns):
        idx = frames[which.reshape(-1) == k]
        sub_ref = ref[mask]
        sub_centre = sub_ref.mean(axis=0)
        r, c = kabsch(sub_ref - sub_centre, xyz[idx][:, mask])
        rot[idx] = r
        pos[idx] = c - np.einsum("nij,j->ni", r, sub_centre)
        fitted = np.einsum("mj,nij->nmi", sub_ref, r) + pos[idx][:, None, :]
        resid[idx] = np.sqrt(np.mean(np.sum((fitted - xyz[idx][:, mask]) ** 2, axis=2), axis=1))
    return rot, pos, resid


def _fit(
    path: Path,
    xyz: FloatArray,
    seen: np.ndarray,
    markers: list[str],
    rate: float,
    units: str,
    up: str,
    heading: float | None = None,
) -> MarkerTorso:
    complete = np.all(seen, axis=1)
    if not np.any(complete):
        raise C3dError(f"{path}: no frame shows all of {', '.join(markers)} at once")
    usable = seen.sum(axis=1) >= 3
    used = int(usable.sum())
    if used < 2:
        raise C3dError(f"{path}: only {used} frame(s) show 3 of the markers")
    first = int(np.argmax(complete))
    ref = xyz[first] - xyz[first].mean(axis=0)
    for _ in range(2):
        # Generalised Procrustes: the body's shape is the mean of the complete frames carried
        # back into the body frame, so one noisy reference frame does not bias every fit.
        rot, pos, resid = _fit_frames(ref, xyz, seen, usable)
        body = np.einsum("nji,nmj->nmi", rot[complete], xyz[complete] - pos[complete][:, None])
        ref = body.mean(axis=0)
        ref -= ref.mean(axis=0)
    rot, pos, resid = _fit_frames(ref, xyz, seen, usable)
    from scipy.spatial.transform import Rotation

    found = subject_heading(markers, xyz[first]) if heading is None else None
    how = "given" if heading is not None else (found[1] if found else "the lab's axes: the "
                                                "marker names give no heading; --heading sets it")
    psi = heading if heading is not None else (found[0] if found else 0.0)
    # Σ_H at the first complete frame: z up, x along the heading: R_t ← R_t R_firstᵀ R_z(ψ)
    yaw = Rotation.from_euler("z", psi).as_matrix()
    rot = np.einsum("nij,kj,kl->nil", rot, rot[first], yaw)

    quat_xyzw = Rotation.from_matrix(rot[usable]).as_quat()
    q = np.column_stack((quat_xyzw[:, 3], quat_xyzw[:, :3]))  # to w, x, y, z
    t = np.arange(len(xyz))[usable] / rate
    traj = TorsoTrajectory(
        t - t[0],
        pos[usable],
        q,
        name=path.stem,
        source=f"{path} (markers {', '.join(markers)}, {rate:g} Hz)",
        recorded=True,
    )
    ok = resid[usable]
    return MarkerTorso(
        traj, list(markers), rate, units, up, len(xyz), used, float(np.sqrt(np.mean(ok**2))),
        float(np.max(ok)), psi, how,
    )  # fmt: skip


def write_c3d_markers(
    path: str | Path,
    positions: FloatArray,
    labels: list[str],
    rate: float,
    *,
    units: str = "mm",
    missing: np.ndarray | None = None,
    padding: str = " ",
) -> None:
    """Write marker positions (N, M, 3) in metres as a C3D file in ``units`` (tests, demos).

    ``missing`` (N, M) marks occluded samples (written with residual -1, as C3D does);
    ``padding`` pads POINT:UNITS to 4 characters (a space, as Vicon writes; NUL as OptiTrack).
    """
    c3d = _import_c3d()
    scale = 1.0 / UNIT_SCALE[units]
    writer = c3d.Writer(point_rate=float(rate), point_units=units.ljust(4, padding))
    writer.set_point_labels(labels)
    for k, frame in enumerate(np.asarray(positions, dtype=np.float64)):
        pts = np.zeros((len(labels), 5), dtype=np.float32)
        pts[:, :3] = frame * scale
        if missing is not None:
            pts[missing[k], :3] = 0.0
            pts[missing[k], 3] = -1.0
        writer.add_frames([(pts, np.zeros((0, 0), dtype=np.float32))])
    with Path(path).open("wb") as handle, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No analog data found": a markers-only file
        writer.write(handle)
