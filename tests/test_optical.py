"""Optical motion capture inputs: C3D marker files and BVH files, written from known motions
in the test and read back; the expected poses are computed here by hand (rotation matrices
composed explicitly), not by the readers' own code."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sracomp.cli.main import main
from sracomp.io.bvh import BvhError, read_bvh_torso, write_bvh
from sracomp.spatial import quat_to_matrix

c3d = pytest.importorskip("c3d", reason="the c3d package (extra 'mocap') is not installed")

from sracomp.io.c3d_markers import C3dError, kabsch, read_c3d_torso, write_c3d_markers  # noqa: E402


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def body_motion(n: int, rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A torso that sways, squats and turns: times, positions (m), rotations."""
    t = np.arange(n) / rate
    p = np.column_stack(
        (0.05 * np.sin(0.7 * t), 0.08 * np.sin(0.4 * t), 1.3 + 0.04 * np.sin(0.9 * t))
    )
    r = np.array(
        [rz(0.3 * math.sin(0.5 * tk)) @ ry(0.2 * math.sin(0.8 * tk)) @ rx(0.1 * tk) for tk in t]
    )
    return t, p, r


# ------------------------------------------------------------------------------ C3D
# RBAK on the subject's right (−y), LBAK on the left: the names give heading 0 at rest
BACK = np.array([[0.0, -0.1, 0.05], [0.0, 0.1, 0.05], [-0.05, 0.0, -0.1], [-0.04, 0.05, 0.12]])
LABELS = ["RBAK", "LBAK", "T10", "C7", "STRN"]


def write_markers(path: Path, n: int = 300, rate: float = 100.0, **kw) -> tuple:
    t, p, r = body_motion(n, rate)
    markers = p[:, None, :] + np.einsum("nij,mj->nmi", r, BACK)
    stray = np.tile([[1.0, 2.0, 0.5]], (n, 1, 1))  # a marker the torso fit must not use
    write_c3d_markers(path, np.concatenate((markers, stray), axis=1), LABELS, rate, **kw)
    return t, p, r


def expected_torso(p: np.ndarray, r: np.ndarray, ref: int = 0) -> tuple[np.ndarray, np.ndarray]:
    centroid = BACK.mean(axis=0)
    return p + r @ centroid, np.einsum("nij,kj->nik", r, r[ref])  # R_t R_ref^T


@pytest.mark.parametrize("units", ["mm", "m"])
def test_c3d_round_trip_recovers_the_rigid_motion(tmp_path, units):
    path = tmp_path / "walk.c3d"
    _t, p, r = write_markers(path, units=units)
    torso = read_c3d_torso(path, LABELS[:4])
    want_p, want_r = expected_torso(p, r)
    traj = torso.trajectory
    assert torso.units == units and torso.rate == 100.0 and torso.used == 300
    assert np.max(np.linalg.norm(traj.p - want_p, axis=1)) < 2e-6  # float32 storage
    got_r = np.array([quat_to_matrix(q) for q in traj.q])
    assert np.max(np.abs(got_r - want_r)) < 1e-5
    assert torso.residual_max < 2e-6
    assert traj.t == pytest.approx(np.arange(300) / 100.0)


def test_c3d_strings_padded_with_nuls_are_read(tmp_path):
    """OptiTrack Motive pads C3D strings with NUL bytes (POINT:UNITS 'm\\x00\\x00\\x00'), Vicon
    with spaces: both are the unit m."""
    from sracomp.io.c3d_markers import bare, c3d_text

    path = tmp_path / "motive.c3d"
    _t, p, r = write_markers(path, units="m", padding="\x00")
    torso = read_c3d_torso(path, LABELS[:4])
    assert torso.units == "m"
    want_p, _ = expected_torso(p, r)
    assert np.max(np.linalg.norm(torso.trajectory.p - want_p, axis=1)) < 2e-6
    assert c3d_text("m\x00\x00\x00") == "m" and c3d_text("  mm ") == "mm"
    assert bare("Subject01:C7\x00\x00") == "C7"


def test_c3d_occluded_markers_and_noise(tmp_path):
    n = 200
    _t, p, r = body_motion(n, 100.0)
    rng = np.random.default_rng(3)
    markers = p[:, None, :] + np.einsum("nij,mj->nmi", r, BACK)
    noisy = markers + rng.normal(scale=0.001, size=markers.shape)
    missing = np.zeros((n, 4), dtype=bool)
    missing[50:80, 1] = True  # one marker hidden: three remain, the fit goes on
    missing[120:130, 0:2] = True  # two hidden: those frames are left out
    path = tmp_path / "occluded.c3d"
    write_c3d_markers(path, noisy, LABELS[:4], 100.0, missing=missing)
    torso = read_c3d_torso(path, LABELS[:4])
    assert torso.used == n - 10
    want_p, _ = expected_torso(p, r)
    kept = np.ones(n, dtype=bool)
    kept[120:130] = False
    err = np.linalg.norm(torso.trajectory.p - want_p[kept], axis=1)
    assert np.sqrt(np.mean(err**2)) < 0.0015  # about the marker noise / sqrt(markers)
    # 1 mm per axis, 12 values fitted with 6 degrees of freedom: sqrt(3 · 6/12) ≈ 1.22 mm
    assert 0.001 < torso.residual_rms < 0.0014  # the fit reports the noise it saw
    assert "10 without 3 of the markers" in torso.report


def test_c3d_y_up_becomes_z_up(tmp_path):
    n = 50
    t = np.arange(n) / 50.0
    rise = np.column_stack((0 * t, 0.1 * t, 0 * t))  # up, in a Y-up capture
    markers = rise[:, None, :] + BACK[None, :, :]
    path = tmp_path / "yup.c3d"
    write_c3d_markers(path, markers, LABELS[:4], 50.0)
    traj = read_c3d_torso(path, LABELS[:4], up="y").trajectory
    dp = traj.p[-1] - traj.p[0]
    assert dp == pytest.approx([0.0, 0.0, 0.1 * t[-1]], abs=1e-6)  # rising along Σ_I's z


def test_c3d_torso_faces_where_the_subject_faces(tmp_path):
    """A subject facing the lab's −x (markers turned 180° about z): the torso's x axis points
    along −x at the first frame (from the LBAK/RBAK pair), so the right-shoulder arm is on the
    subject's right; --heading overrides; unprefixed names find Vicon's Subject:NAME."""
    n = 60
    t = np.arange(n) / 60.0
    turn = rz(math.pi)
    p = np.column_stack((-0.05 * t, 0 * t, 1.3 + 0 * t))  # walking forward, i.e. along −x
    markers = p[:, None, :] + (BACK @ turn.T)[None]
    path = tmp_path / "facing.c3d"
    write_c3d_markers(path, markers, [f"Subject:{lab}" for lab in LABELS[:4]], 60.0)
    torso = read_c3d_torso(path, LABELS[:4])
    r0 = quat_to_matrix(torso.trajectory.q[0])
    assert r0 @ [1.0, 0.0, 0.0] == pytest.approx([-1.0, 0.0, 0.0], abs=1e-5)
    assert r0 @ [0.0, 0.0, 1.0] == pytest.approx([0.0, 0.0, 1.0], abs=1e-5)
    assert "heading 180°" in torso.report and "LBAK-RBAK" in torso.report
    # the walk is forward in the torso frame: +x of Σ_H
    assert r0.T @ (torso.trajectory.p[-1] - torso.trajectory.p[0]) == pytest.approx(
        [0.05 * t[-1], 0.0, 0.0], abs=1e-5
    )
    given = read_c3d_torso(path, LABELS[:4], heading=math.radians(90.0))
    r0 = quat_to_matrix(given.trajectory.q[0])
    assert r0 @ [1.0, 0.0, 0.0] == pytest.approx([0.0, 1.0, 0.0], abs=1e-5)
    assert "given" in given.report
    with pytest.raises(C3dError, match="no marker 'XYZ'"):
        read_c3d_torso(path, ["RBAK", "LBAK", "XYZ"])


def test_c3d_frame_count_differing_from_the_header_is_said(tmp_path):
    path = tmp_path / "short.c3d"
    write_markers(path, n=29)
    data = bytearray(path.read_bytes())
    data[8:10] = (1149).to_bytes(2, "little")  # header word 5: the last frame
    path.write_bytes(bytes(data))
    torso = read_c3d_torso(path, LABELS[:4])
    assert "the header says 1149 frames" in torso.report


def test_kabsch_is_a_proper_rotation_under_reflection_like_data():
    ref = BACK - BACK.mean(axis=0)
    mirrored = ref * np.array([1.0, -1.0, 1.0])  # no rotation maps ref onto this exactly
    rot, _ = kabsch(ref, mirrored[None])
    assert np.linalg.det(rot[0]) == pytest.approx(1.0)


def test_c3d_errors(tmp_path):
    path = tmp_path / "m.c3d"
    write_markers(path, n=20)
    with pytest.raises(C3dError, match="no marker 'XYZ'; markers: RBAK, LBAK, T10, C7, STRN"):
        read_c3d_torso(path, ["RBAK", "LBAK", "XYZ"])
    with pytest.raises(C3dError, match="three or more"):
        read_c3d_torso(path, ["RBAK", "LBAK"])
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(b"\x02\x50" + bytes(600))
    with pytest.raises(C3dError, match="not a readable C3D file"):
        read_c3d_torso(bad, LABELS[:3])


def test_replay_c3d_cli(tmp_path, capsys):
    path = tmp_path / "sway.c3d"
    write_markers(path, n=600, rate=60.0)
    out = tmp_path / "r"
    code = main(
        ["replay", str(path), "--markers", "RBAK,LBAK,T10,C7", "--out", str(out), "--no-figure"]
    )
    err = capsys.readouterr().err
    assert code == 0, err
    assert "torso fitted to RBAK, LBAK, T10, C7" in err and (out / "metrics.json").exists()
    other = tmp_path / "other.c3d"  # names of no standard set
    _, p, r = body_motion(300, 60.0)
    write_c3d_markers(other, p[:, None, :] + np.einsum("nij,mj->nmi", r, BACK),
                      ["M1", "M2", "BackPlate", "M4"], 60.0)  # fmt: skip
    assert main(["replay", str(other), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "give --markers" in err and "look like trunk markers: BackPlate" in err


# one rigid torso, the four trunk markers of each standard set on it (back, back, front, top)
SETS = {
    "Plug-in Gait": ["Sub01:RBAK", "Sub01:T10", "Sub01:CLAV", "Sub01:C7"],
    "ISB": ["T8", "C7", "IJ", "PX"],
    "Qualisys": ["TV8", "CV7", "SJN", "SXS"],
    "OptiTrack": ["Skeleton1:BackRight", "Skeleton1:BackLeft", "Skeleton1:Chest",
                  "Skeleton1:BackTop"],
}  # fmt: skip
EXTRA = {  # head and arm markers each set names, off the torso
    "Plug-in Gait": ["Sub01:LFHD", "Sub01:RFHD", "Sub01:LSHO", "Sub01:RELB", "Sub01:RWRA"],
    "ISB": ["RAC", "REL", "RRS"],
    "Qualisys": ["HeadL", "HeadTop", "R_SAE", "R_HLE"],
    "OptiTrack": ["Skeleton1:HeadTop", "Skeleton1:RShoulderTop", "Skeleton1:RElbowOut"],
}


@pytest.mark.parametrize("name", list(SETS))
def test_c3d_trunk_found_from_each_standard_marker_set(tmp_path, name):
    """Without --markers, each standard set's trunk markers (subject prefix or not) are found
    by name, the choice said, the head and arm markers told apart, and the fit recovers the
    torso's motion as with the markers given by hand."""
    from sracomp.io.marker_sets import detect_marker_set

    _, p, r = body_motion(300, 100.0)
    torso = p[:, None, :] + np.einsum("nij,mj->nmi", r, BACK)
    extra = np.tile(np.array([[1.0, 2.0, 1.8]]), (300, len(EXTRA[name]), 1))
    path = tmp_path / "take.c3d"
    write_c3d_markers(path, np.concatenate((torso, extra), axis=1), SETS[name] + EXTRA[name],
                      100.0)  # fmt: skip
    found = detect_marker_set(SETS[name] + EXTRA[name])
    assert found is not None and found.set_name == name and set(found.trunk) == set(SETS[name])
    assert set(found.head) | {m for ms in found.arms.values() for m in ms} == set(EXTRA[name])
    auto = read_c3d_torso(path, None)
    given = read_c3d_torso(path, SETS[name])
    assert any(f"trunk markers of the {name} set" in n for n in auto.notes)
    assert np.allclose(auto.trajectory.p, given.trajectory.p, atol=1e-9)
    want, _ = expected_torso(p, r)
    assert np.max(np.linalg.norm(auto.trajectory.p - auto.trajectory.p[0] + want[0] - want,
                                 axis=1)) < 1e-3  # fmt: skip


# ------------------------------------------------------------------------------ BVH
# A small skeleton in cm: Hips → Spine → Spine2 → Neck, and a leg (rest height 155 cm)
SKELETON = [
    ("Hips", -1, np.array([0.0, 0.0, 0.0])),
    ("Spine", 0, np.array([0.0, 10.0, 0.0])),
    ("Spine2", 1, np.array([0.0, 15.0, 2.0])),
    ("Neck", 2, np.array([0.0, 20.0, 0.0])),
    ("RightUpLeg", 0, np.array([-10.0, -5.0, 0.0])),
    ("RightLeg", 4, np.array([0.0, -45.0, 0.0])),
    ("RightFoot", 5, np.array([0.0, -45.0, 0.0])),
]


def bvh_motion(n: int, scale: float = 1.0):
    """Root positions (file units) and per-joint Z, X, Y angles (degrees)."""
    t = np.arange(n) / 60.0
    root = np.column_stack((10 * np.sin(t), 95 + 5 * np.sin(2 * t), 30 * t)) * scale
    angles = np.zeros((n, len(SKELETON), 3))
    angles[:, 0] = np.column_stack((5 * np.sin(t), 10 * np.sin(0.5 * t), 40 * t))  # Hips
    angles[:, 1] = np.column_stack((0 * t, 15 * np.sin(t), 0 * t))  # Spine bends forward
    angles[:, 2] = np.column_stack((3 * np.sin(3 * t), 0 * t, 20 * np.sin(t)))  # Spine2 twists
    return root, angles


def expected_spine2(root, angles, scale: float = 1.0):
    """Spine2's global pose in the BVH world, composed by hand (R = Rz Rx Ry per joint)."""
    out_p, out_r = [], []

    def local(k, j):
        z, x, y = np.radians(angles[k, j])
        return rz(z) @ rx(x) @ ry(y)

    for k in range(len(root)):
        r = local(k, 0)
        p = root[k] + SKELETON[0][2] * scale
        for j in (1, 2):
            p = p + r @ (SKELETON[j][2] * scale)
            r = r @ local(k, j)
        out_p.append(p)
        out_r.append(r)
    return np.array(out_p), np.array(out_r)


M = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # Y-up → Z-up


@pytest.mark.parametrize(("unit", "scale"), [("cm", 1.0), ("in", 1 / 2.54), ("m", 0.01)])
def test_bvh_round_trip_with_units_detected(tmp_path, unit, scale):
    root, angles = bvh_motion(120, scale)
    joints = [(name, parent, off * scale) for name, parent, off in SKELETON]
    path = tmp_path / "walk.bvh"
    write_bvh(path, joints, root, angles, 1 / 60)
    torso = read_bvh_torso(path, "Spine2")
    assert torso.units == unit and torso.units_guessed and torso.rate == pytest.approx(60.0)
    p_bvh, r_bvh = expected_spine2(root, angles, scale)
    to_m = {"cm": 0.01, "in": 0.0254, "m": 1.0}[unit]
    want_p = p_bvh * to_m @ M.T
    want_r = np.einsum("ij,njk,lk->nil", M, r_bvh, M)
    traj = torso.trajectory
    assert np.max(np.linalg.norm(traj.p - want_p, axis=1)) < 1e-6
    got_r = np.array([quat_to_matrix(q) for q in traj.q])
    assert np.max(np.abs(got_r - want_r)) < 1e-5


def test_bvh_axes_map_to_sigma_i(tmp_path):
    """Physically: rising along BVH's +Y is rising along Σ_I's z, and a turn about BVH's
    vertical is a turn about Σ_I's z."""
    n = 30
    root = np.column_stack((np.zeros(n), 100 + np.arange(n), np.zeros(n)))
    angles = np.zeros((n, len(SKELETON), 3))
    angles[:, 0, 2] = np.linspace(0, 30, n)  # Hips Yrotation: a turn about the vertical
    path = tmp_path / "turn.bvh"
    write_bvh(path, SKELETON, root, angles, 1 / 30)
    traj = read_bvh_torso(path, "Hips", units="cm").trajectory
    assert traj.p[-1] - traj.p[0] == pytest.approx([0, 0, 0.01 * (n - 1)], abs=1e-9)
    r_end = quat_to_matrix(traj.q[-1])
    assert r_end[:, 2] == pytest.approx([0, 0, 1], abs=1e-9)  # z stays up
    assert math.degrees(math.atan2(r_end[1, 0], r_end[0, 0])) == pytest.approx(30.0)


def test_bvh_errors(tmp_path):
    root, angles = bvh_motion(10)
    path = tmp_path / "a.bvh"
    write_bvh(path, SKELETON, root, angles, 1 / 60)
    with pytest.raises(BvhError, match="no joint 'Chest'; joints: Hips, Spine, Spine2"):
        read_bvh_torso(path, "Chest")
    text = path.read_text().splitlines()
    text[-1] = text[-1] + " 1.0"
    (tmp_path / "b.bvh").write_text("\n".join(text))
    with pytest.raises(
        BvhError, match=r"b\.bvh:\d+: a motion row has 25 values, the channels say 24"
    ):
        read_bvh_torso(tmp_path / "b.bvh", "Spine2")
    (tmp_path / "c.bvh").write_text("not a bvh\n")
    with pytest.raises(BvhError, match=r"c\.bvh:1: does not start with HIERARCHY"):
        read_bvh_torso(tmp_path / "c.bvh", "Spine2")
    with pytest.raises(BvhError, match="--units 'ft'"):
        read_bvh_torso(path, "Spine2", units="ft")


def test_replay_bvh_cli(tmp_path, capsys):
    root, angles = bvh_motion(400)
    angles[:200] = 0.0  # stand still first, then move
    root[:200] = root[200]
    path = tmp_path / "walk.bvh"
    write_bvh(path, SKELETON, root * 0.2, angles * 0.2, 1 / 60)
    out = tmp_path / "r"
    code = main(["replay", str(path), "--joint", "Spine2", "--out", str(out), "--no-figure"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "torso = joint Spine2" in err and "units cm" in err


def test_bvh_up_axis_is_detected_from_the_skeleton(tmp_path):
    """A Z-up export (the skeleton stands along its z, as some Blender and MotionBuilder files
    do): detected without --up, and rising along the file's z is rising along Σ_I's z; the
    Y-up file of the other tests stays Y-up."""
    to_z = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # file y → z
    joints = [(name, parent, to_z @ off) for name, parent, off in SKELETON]
    n = 30
    root = np.column_stack((np.zeros(n), np.zeros(n), 100 + np.arange(n)))
    path = tmp_path / "zup.bvh"
    write_bvh(path, joints, root, np.zeros((n, len(SKELETON), 3)), 1 / 30)
    torso = read_bvh_torso(path, "Spine2", units="cm")
    assert torso.up == "z" and torso.up_detected and "z up (detected)" in torso.report
    assert torso.trajectory.p[-1] - torso.trajectory.p[0] == pytest.approx(
        [0, 0, 0.01 * (n - 1)], abs=1e-9
    )
    path = tmp_path / "yup.bvh"
    write_bvh(path, SKELETON, *bvh_motion(10), 1 / 60)
    assert read_bvh_torso(path, "Spine2").up == "y"


def test_bvh_rest_pose_first_frame_and_torso_joint_by_name(tmp_path):
    """MVN's BVH starts with a rest pose (every rotation 0): it is left out; without --joint
    the torso is chosen by name (Spine2 here) and said."""
    root, angles = bvh_motion(60)
    angles[1:, 1, 1] += 25.0  # the take starts bent forward 25°; frame 0 is the rest pose
    angles[0] = 0.0
    path = tmp_path / "mvn.bvh"
    write_bvh(path, SKELETON, root, angles, 1 / 60)
    torso = read_bvh_torso(path)
    assert torso.skipped_rest and torso.frames == 59 and "rest-pose first frame" in torso.report
    assert torso.joint == "Spine2" and "torso = joint Spine2" in torso.report
    p_bvh, _ = expected_spine2(root, angles)
    assert torso.trajectory.p[0] == pytest.approx(p_bvh[1] * 0.01 @ M.T, abs=1e-6)


def test_bvh_root_offset_repeated_in_the_channels_is_not_counted_twice(tmp_path):
    """The root's rest offset is the hip height (95 cm). One file follows the Biovision sum
    (channels = displacement from the offset), the other writes the absolute position in the
    channels as some exporters do: both describe the same motion — Spine2 where the hand-composed
    chain from the true root positions puts it — and only the second is said to be absolute."""
    root, angles = bvh_motion(60)  # the true root positions: hips at 95 ± 5 cm
    offset = np.array([5.0, 95.0, -3.0])
    joints = [("Hips", -1, offset), *SKELETON[1:]]
    p_bvh, _ = expected_spine2(root, angles)  # SKELETON's root offset is zero
    want = p_bvh * 0.01 @ M.T
    for name, channels, absolute in (("sum", root - offset, False), ("abs", root, True)):
        path = tmp_path / f"{name}.bvh"
        write_bvh(path, joints, channels, angles, 1 / 60)
        torso = read_bvh_torso(path, "Spine2")
        assert torso.root_absolute is absolute
        assert ("root positions read as absolute" in torso.report) is absolute
        assert np.max(np.linalg.norm(torso.trajectory.p - want, axis=1)) < 1e-6


def test_bvh_bad_rotation_channels_are_one_line_errors(tmp_path):
    path = tmp_path / "a.bvh"
    write_bvh(path, SKELETON, *bvh_motion(10), 1 / 60)
    text = path.read_text()
    for bad, why in (("Zrotation Xrotation Yrotation", "unknown channel 'Wrotation'"),
                     ("Xrotation Xrotation Yrotation", "no axis twice")):  # fmt: skip
        broken = text.replace("CHANNELS 3 Zrotation Xrotation Yrotation",
                              "CHANNELS 3 " + bad.replace("Zrotation", "Wrotation"), 1)  # fmt: skip
        (tmp_path / "b.bvh").write_text(broken)
        with pytest.raises(BvhError, match=why):
            read_bvh_torso(tmp_path / "b.bvh", "Spine2")
    four = text.replace("CHANNELS 3 Zrotation Xrotation Yrotation",
                        "CHANNELS 4 Zrotation Xrotation Yrotation Xrotation", 1)  # fmt: skip
    (tmp_path / "c.bvh").write_text(four)
    with pytest.raises(BvhError, match=r"up to three|values"):
        read_bvh_torso(tmp_path / "c.bvh", "Spine2")


def test_c3d_header_frame_count_beyond_the_data_reads_no_padding(tmp_path):
    """A header whose last frame says 65 535 (a saturated 16-bit count) over a 301-frame file:
    the c3d reader then reads the last block's zero padding as frames at the origin (the
    issue: RMS 57.18 mm instead of 0.13) — they are left out, the note says so, and the torso
    is the one written."""
    import struct

    path = tmp_path / "long.c3d"
    _, p, r = write_markers(path, n=301)
    raw = bytearray(path.read_bytes())
    raw[8:10] = struct.pack("<H", 65535)  # header word 5: the last frame
    raw += bytes(512)  # one more block of zeros, as a writer pads
    path.write_bytes(bytes(raw))
    torso = read_c3d_torso(path, LABELS[:4])
    assert len(torso.trajectory.t) == 301
    assert any("padding frames" in n for n in torso.notes)
    want, _ = expected_torso(p, r)
    got = torso.trajectory.p - torso.trajectory.p[0] + want[0]
    assert np.max(np.linalg.norm(got - want, axis=1)) < 1e-3


def test_c3d_head_and_arm_markers_of_a_standard_set_become_the_wearers_segments(tmp_path):
    """Plug-in Gait trunk markers with the head band (LFHD, RFHD, LBHD, RBHD), the right
    shoulder, elbow and both wrist markers, the shoulder occluded for a stretch: the trajectory
    carries the head's C1 (the band's centroid less the head's offset, turned with the torso),
    C7 as the neck, the right arm's joints (the gap filled linearly), and no left arm."""
    from sracomp.body.model import HEAD_OFFSET
    from sracomp.motion.trajectory import BODY_SEGMENTS
    from sracomp.spatial import quat_to_matrix

    _, p, r = body_motion(300, 100.0)
    torso = p[:, None, :] + np.einsum("nij,mj->nmi", r, BACK)
    band = np.array([[0.08, 0.05, 0.45], [0.08, -0.05, 0.45], [-0.08, 0.05, 0.45],
                     [-0.08, -0.05, 0.45]])  # fmt: skip
    arm = np.array([[0.0, -0.2, 0.2], [0.0, -0.22, -0.1], [0.02, -0.22, -0.35],
                    [-0.02, -0.22, -0.35]])  # fmt: skip
    extra = p[:, None, :] + np.einsum("nij,mj->nmi", r, np.vstack((band, arm)))
    labels = SETS["Plug-in Gait"] + ["Sub01:LFHD", "Sub01:RFHD", "Sub01:LBHD", "Sub01:RBHD",
                                     "Sub01:RSHO", "Sub01:RELB", "Sub01:RWRA", "Sub01:RWRB"]
    missing = np.zeros((300, len(labels)), dtype=bool)
    missing[100:130, labels.index("Sub01:RSHO")] = True
    path = tmp_path / "take.c3d"
    write_c3d_markers(path, np.concatenate((torso, extra), axis=1), labels, 100.0,
                      missing=missing)  # fmt: skip
    traj = read_c3d_torso(path, None).trajectory
    seg = {name: traj.segments[:, i] for i, name in enumerate(BODY_SEGMENTS)}
    rot = np.array([quat_to_matrix(q) for q in traj.q])
    centre = extra[:, :4].mean(axis=1)
    assert np.allclose(seg["Head"] + rot @ np.asarray(HEAD_OFFSET), centre, atol=2e-3)
    assert np.allclose(seg["Neck"], torso[:, SETS["Plug-in Gait"].index("Sub01:C7")], atol=1e-3)
    assert np.allclose(seg["RightUpperArm"], extra[:, 4], atol=2e-3)  # the gap interpolated
    assert np.allclose(seg["RightForeArm"], extra[:, 5], atol=1e-3)
    assert np.allclose(seg["RightHand"], extra[:, 6:8].mean(axis=1), atol=1e-3)
    assert np.isnan(seg["LeftHand"]).all()
    # the trunk given by hand (--markers): the set's head and arm markers are still read
    given = read_c3d_torso(path, SETS["Plug-in Gait"][:4]).trajectory
    assert np.allclose(given.segments[:, BODY_SEGMENTS.index("RightForeArm")], extra[:, 5],
                       atol=1e-3)  # fmt: skip


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


#: An MVN-Studio-named BVH skeleton (cm, Y up, facing +Z: the wearer's right is −X).
MVN_SKELETON = [
    ("Hips", -1, np.zeros(3)), ("Chest", 0, np.array([0.0, 30.0, 0.0])),
    ("Neck", 1, np.array([0.0, 20.0, 0.0])), ("Head", 2, np.array([0.0, 10.0, 0.0])),
    ("RightCollar", 1, np.array([-5.0, 15.0, 0.0])),
    ("RightShoulder", 4, np.array([-15.0, 0.0, 0.0])),
    ("RightElbow", 5, np.array([-30.0, 0.0, 0.0])), ("RightWrist", 6, np.array([-25.0, 0, 0])),
]  # fmt: skip


def test_bvh_joints_become_the_wearers_segments(tmp_path):
    """Closed form: the hips turned θ about the vertical, the head nodded φ: each segment's
    origin is the hips plus R_y(θ) times its rest offset from them (Y up → Σ_I), the head's
    orientation R_y(θ) R_x(φ); the right arm is on the wearer's right (Σ_I −y when facing
    +x); a skeleton without a left arm or with Mixamo names reads what it has."""
    from sracomp.io.bvh import body_joint
    from sracomp.motion.trajectory import BODY_SEGMENTS

    n, theta, phi = 40, np.linspace(0.0, 0.6, 40), np.linspace(0.0, -0.3, 40)
    root = np.column_stack((np.zeros(n), 100.0 + np.zeros(n), np.arange(n, dtype=float)))
    angles = np.zeros((n, len(MVN_SKELETON), 3))  # Z, X, Y rotation per joint (deg)
    angles[:, 0, 2], angles[:, 3, 1] = np.degrees(theta), np.degrees(phi)
    path = tmp_path / "mvn.bvh"
    write_bvh(path, MVN_SKELETON, root, angles, 1 / 60)
    torso = read_bvh_torso(path, "Chest", units="cm")
    traj = torso.trajectory
    seg = {name: traj.segments[:, i] for i, name in enumerate(BODY_SEGMENTS)}
    rest = {"Neck": [0, 50, 0], "Head": [0, 60, 0], "RightUpperArm": [-20, 45, 0],
            "RightForeArm": [-50, 45, 0], "RightHand": [-75, 45, 0]}  # fmt: skip
    for name, offset in rest.items():
        want = np.array([M @ (0.01 * (root[k] + _ry(theta[k]) @ offset)) for k in range(n)])
        assert np.allclose(seg[name], want, atol=1e-9), name
    assert seg["RightUpperArm"][0, 1] < -0.15  # the right arm on the right
    assert all(np.isnan(seg[s]).all() for s in ("LeftUpperArm", "LeftForeArm", "LeftHand"))
    want_r = np.array([M @ _ry(theta[k]) @ _rx(phi[k]) @ M.T for k in range(n)])
    got_r = np.array([quat_to_matrix(q) for q in traj.head_q])
    assert np.allclose(got_r, want_r, atol=1e-9)
    assert "RightUpperArm" in torso.report
    mixamo = ["mixamorig:Hips", "mixamorig:RightShoulder", "mixamorig:RightArm",
              "mixamorig:RightForeArm", "mixamorig:RightHand"]  # fmt: skip
    assert body_joint(mixamo, "RightUpperArm") == "mixamorig:RightArm"  # not the clavicle
    assert body_joint(["Hips", "RightShoulder"], "RightUpperArm") is None  # a clavicle, maybe
    assert body_joint(mixamo, "RightHand") == "mixamorig:RightHand"


def test_the_real_walk_bvh_carries_the_head_and_both_arms():
    """../shared/fixtures/real/walk.bvh (Spine, Head, {side}Shoulder → {side}Arm → …, no
    neck): in the torso frame the head is above the shoulders, the right arm on the right."""
    from conftest import SHARED
    from sracomp.body.measured import measured_capsules

    path = SHARED / "fixtures" / "real" / "walk.bvh"
    if not path.exists():
        pytest.skip("../shared/fixtures/real/walk.bvh is not here")
    traj = read_bvh_torso(path).trajectory
    caps = measured_capsules(traj.p[0], traj.q[0], traj.segments[0], traj.head_q[0])
    head, neck, r_upper, l_upper = caps[0], caps[1], caps[2], caps[5]
    assert np.isnan(neck).all()  # no Neck joint: the standard neck stays
    assert r_upper[1] < -0.1 < 0.1 < l_upper[1]
    assert head[2] > r_upper[2] + 0.1 and head[2] > l_upper[2] + 0.1
