"""MVNX reader and writer: the real fixture, v3/v4 round trips, typed errors on bad files."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pytest

from conftest import SHARED
from sracomp.cli.main import main
from sracomp.io.mvnx import (
    MVN_SEGMENTS,
    MvnxError,
    MvnxReader,
    frames_from_trajectory,
    read_torso,
    write_mvnx,
)
from sracomp.motion.presets import make_trajectory

FIXTURE = SHARED / "fixtures" / "Meri-020.mvnx"
needs_fixture = pytest.mark.skipif(not FIXTURE.exists(), reason="../shared/fixtures not present")


@needs_fixture
def test_real_fixture_values():
    torso = read_torso(FIXTURE)
    h = torso.header
    assert (h.version, h.frame_rate, h.segment_count) == ("3", 240.0, 23)
    assert [lab for _, lab in h.segments] == list(MVN_SEGMENTS)
    assert torso.stats.normal == 4 and torso.stats.skipped == {"npose": 1, "tpose": 1}
    traj = torso.trajectory
    assert traj.t == pytest.approx([0, 1 / 240, 2 / 240, 3 / 240])
    # T8 is the 5th segment: values as printed in the file
    assert traj.p[0] == pytest.approx([0.191505, 0.089825, 1.308294], abs=1e-9)
    assert traj.p[3] == pytest.approx([0.191534, 0.089797, 1.308295], abs=1e-9)
    assert traj.q[0] == pytest.approx([0.999747, 0.007418, 0.020815, -0.004268], abs=1e-6)
    assert traj.v[1] == pytest.approx([0.001608, -0.001216, -0.002128], abs=1e-9)
    assert traj.w[2] == pytest.approx([0.009874, 0.010279, -0.007674], abs=1e-9)
    pelvis = read_torso(FIXTURE, "Pelvis").trajectory
    assert pelvis.p[0] == pytest.approx([0.212895, 0.092919, 0.930272], abs=1e-9)


@needs_fixture
def test_fixture_frames_keep_their_attributes():
    frames = list(MvnxReader(FIXTURE).frames())
    assert [f.index for f in frames] == [0, 1, 2, 3]
    assert [f.time_ms for f in frames] == [0, 4, 8, 12]
    assert frames[0].ms == 1478188786272
    assert frames[0].acceleration.shape == (23, 3)


def write(tmp_path: Path, text: str, name: str = "f.mvnx") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def generated(tmp_path: Path, version: int = 4, preset: str = "sway", rate: float = 60.0) -> Path:
    traj = make_trajectory(preset)
    buf = io.StringIO()
    write_mvnx(buf, frames_from_trajectory(traj, rate=rate), frame_rate=rate, version=version)
    return write(tmp_path, buf.getvalue(), f"gen_v{version}.mvnx")


@pytest.mark.parametrize("version", [3, 4])
def test_round_trip(tmp_path, version):
    traj = make_trajectory("random3d")
    frames = list(frames_from_trajectory(traj, rate=60.0))
    buf = io.StringIO()
    assert write_mvnx(buf, frames, frame_rate=60.0, version=version) == len(frames)
    path = write(tmp_path, buf.getvalue())
    torso = read_torso(path)
    assert torso.header.version == str(version)
    assert torso.stats.skipped == {"identity": 1, "tpose": 1, "tpose-isb": 1}
    back = torso.trajectory
    ref = np.array([f.position[4] for f in frames])
    assert np.allclose(back.p, ref, atol=5e-7)  # 6 decimals, as MVN writes
    assert np.allclose(back.v, [f.velocity[4] for f in frames], atol=5e-7)
    assert back.t == pytest.approx(np.arange(len(frames)) / 60.0)
    again = list(MvnxReader(path).frames())
    assert all(
        np.allclose(a.orientation, b.orientation, atol=5e-7)
        for a, b in zip(again, frames, strict=True)
    )


BAD = [
    ("not xml at all", "not valid XML"),
    ('<?xml version="1.0"?><mvnx version="4"><subject/></mvnx>', "expected <mvnx> in namespace"),
    ('<mvnx xmlns="http://www.xsens.com/mvn/mvnx" version="9"/>', "unsupported MVNX version"),
]


@pytest.mark.parametrize(("text", "message"), BAD)
def test_bad_headers(tmp_path, text, message):
    with pytest.raises(MvnxError, match=re.escape(message)):
        read_torso(write(tmp_path, text))


def mutate(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    path = generated(tmp_path)
    text = path.read_text()
    assert old in text
    return write(tmp_path, text.replace(old, new, count), "bad.mvnx")


def test_missing_segment(tmp_path):
    with pytest.raises(MvnxError, match="no segment 'Sternum'; segments: Pelvis, L5"):
        read_torso(generated(tmp_path), "Sternum")


def test_value_count_mismatch_names_the_frame(tmp_path):
    path = generated(tmp_path)
    text = path.read_text()
    start = text.index('index="7"')
    pos = text.index("<position>", start) + len("<position>")
    bad = text[:pos] + text[pos:].split(" ", 1)[1]  # drop the first value of frame 7
    with pytest.raises(MvnxError, match=r"frame 7: position has 68 values, expected 69"):
        read_torso(write(tmp_path, bad, "bad.mvnx"))


def test_non_finite_value(tmp_path):
    path = generated(tmp_path)
    text = path.read_text()
    start = text.index('index="3"')
    pos = text.index("<orientation>", start) + len("<orientation>")
    bad = text[:pos] + "nan " + text[pos:].split(" ", 1)[1]
    with pytest.raises(MvnxError, match="frame 3: orientation holds a non-finite value"):
        read_torso(write(tmp_path, bad, "bad.mvnx"))


def test_truncated_file(tmp_path):
    text = generated(tmp_path).read_text()
    path = write(tmp_path, text[: len(text) // 2], "cut.mvnx")
    with pytest.raises(MvnxError, match=r"cut.mvnx: truncated file .* after \d+ normal frames"):
        read_torso(path)


def test_segment_count_mismatch(tmp_path):
    path = mutate(
        tmp_path, 'segmentCount="23">\n    <segments>', 'segmentCount="22">\n    <segments>'
    )
    with pytest.raises(MvnxError, match="23 <segment> entries but segmentCount=22"):
        read_torso(path)


def test_missing_file(tmp_path):
    with pytest.raises(MvnxError, match="file not found"):
        read_torso(tmp_path / "nope.mvnx")


def test_replay_cli(tmp_path, capsys):
    path = generated(tmp_path, version=4, preset="lr")
    out = tmp_path / "r"
    code = main(["replay", str(path), "--method", "rjm", "--out", str(out), "--no-figure"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "MVNX v4" in err and "identity 1, tpose 1, tpose-isb 1" in err
    import json

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["conditions"] == "recorded"
    assert metrics["indices"]["rms_pos"] < 0.005
    # a recording is evaluated from its homing on: the paper's indices (whose reference is the
    # mean over t <= 3 s of a preset that stands still that long) are not computed for it
    assert metrics["paper_indices"] is None
    assert metrics["reference"]["evaluation_from_s"] == pytest.approx(metrics["t_home"])


def test_replay_cli_bad_file(tmp_path, capsys):
    path = generated(tmp_path)
    text = path.read_text()
    bad = write(tmp_path, text[: len(text) // 3], "cut.mvnx")
    out = tmp_path / "r"
    code = main(["replay", str(bad), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "cut.mvnx: truncated file" in err and err.count("\n") == 1
    assert not out.exists()


# ------------------------------------------------------------ each MVN version's real shape
# Calibration frames as each version exports them (the frame's own attributes, values elided):
# MVN Studio 4.x / MVNX v3 gives them negative indices; MVN 2019+ / MVNX v4 gives them no index
# at all (the Dec-2019 schema makes it optional); some tools write index="".
CALIBRATION_SHAPES = {
    "v3_negative": ['index="-3" type="npose"', 'index="-2" type="tpose"'],
    "v4_no_index": ['type="identity"', 'type="tpose"', 'type="tpose-isb"'],
    "empty_index": ['index="" type="identity"', 'index="" type="tpose"'],
}


def with_calibration(tmp_path: Path, shapes: list[str], version: int) -> Path:
    text = generated(tmp_path, version=version).read_text()
    lines = [ln for ln in text.splitlines(keepends=True)]
    # drop the writer's own calibration frames, put the given ones in their place
    start = next(i for i, ln in enumerate(lines) if "<frames " in ln) + 1
    end = next(i for i, ln in enumerate(lines) if 'type="normal"' in ln)
    n = 23
    ident = " ".join(["1.000000 0.000000 0.000000 0.000000"] * n)
    zeros = " ".join(["0.000000"] * (3 * n))
    cal = [
        f'      <frame time="0" tc="00:00:00:00" ms="0" {attrs}>\n'
        f"        <orientation>{ident}</orientation>\n"
        f"        <position>{zeros}</position>\n      </frame>\n"
        for attrs in shapes
    ]
    return write(tmp_path, "".join(lines[:start] + cal + lines[end:]), "shaped.mvnx")


@pytest.mark.parametrize("shape", list(CALIBRATION_SHAPES))
@pytest.mark.parametrize("version", [3, 4])
def test_calibration_frames_of_every_version_are_skipped(tmp_path, shape, version):
    path = with_calibration(tmp_path, CALIBRATION_SHAPES[shape], version)
    torso = read_torso(path)
    types = [a.split('type="')[1].rstrip('"') for a in CALIBRATION_SHAPES[shape]]
    assert torso.stats.skipped == {t: 1 for t in types}
    ref = read_torso(generated(tmp_path, version=version)).trajectory
    assert np.array_equal(torso.trajectory.p, ref.p)
    assert np.array_equal(torso.trajectory.t, ref.t)


def mvn2019_shaped(tmp_path: Path, configuration: str, scenario: str = "singleLevel") -> Path:
    """A generated v4 file in the shape an MVN Analyze 2019 export has (values ours): the DTD
    comment, the schema attributes on the root, a build string, the subject's colour,
    configuration, scenario and dates, the sensor / joint / ergonomic-angle / foot-contact
    definitions before the frames, counts on <frames>, absolute ``ms`` stamps and the extra
    per-frame elements after the pose and velocities."""
    text = generated(tmp_path, version=4).read_text()
    text = text.replace(
        '<mvnx xmlns="http://www.xsens.com/mvn/mvnx" version="4">',
        "<!-- Uncomment this part to use the DTD.\n"
        '<!DOCTYPE mvnx SYSTEM "http://www.xsens.com/mvn/mvnx/schema.dtd">\n-->\n'
        '<mvnx xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xmlns="http://www.xsens.com/mvn/mvnx" xsi:schemaLocation="http://www.xsens.com/mvn/mvnx '
        'http://www.xsens.com/mvn/mvnx/schema.xsd" version="4">',
    )
    text = text.replace(
        '<mvn version="sracomp" build="0"/>',
        '<mvn version="2019.0.0" build="Version 2018.0.0. Build 290. Date 2017-10-30."/>',
    )
    text = text.replace(
        '<subject label="sracomp" frameRate="60" segmentCount="23">',
        '<subject label="MVN System 1" torsoColor="#e96417" frameRate="60" segmentCount="23" '
        f'recDate="Tue Nov 13 05:17:11.827 2018" originalFilename="C:\\take.mvn" '
        f'configuration="{configuration}" userScenario="{scenario}">\n    <comment></comment>',
    )
    definitions = (
        '    <sensors><sensor label="Pelvis"/><sensor label="T8"/></sensors>\n'
        '    <joints><joint label="jL5S1"><connector1>Pelvis/jL5S1</connector1>'
        "<connector2>L5/jL5S1</connector2></joint></joints>\n"
        '    <ergonomicJointAngles><ergonomicJointAngle label="Pelvis_T8" index="0" '
        'parentSegment="Pelvis" childSegment="T8"/></ergonomicJointAngles>\n'
        '    <footContactDefinition><contactDefinition label="LeftFoot_Heel" index="0"/>'
        "</footContactDefinition>\n"
    )
    text = re.sub(r"\n(\s*)<frames[^>]*>",
                  lambda m: f"\n{definitions}{m.group(1)}<frames segmentCount=\"23\" "
                  'sensorCount="11" jointCount="22">', text, count=1)  # fmt: skip
    epoch = 1542082631842  # the absolute ms stamps of a 2018 take
    text = re.sub(r' ms="(\d+)" type="normal"',
                  lambda m: f' ms="{epoch + int(m.group(1))}" type="normal"', text)  # fmt: skip
    extra = (
        "        <footContacts>1 1 1 1</footContacts>\n"
        f"        <sensorFreeAcceleration>{' '.join(['0.01'] * 33)}</sensorFreeAcceleration>\n"
        f"        <jointAngleErgo>{' '.join(['2.5'] * 12)}</jointAngleErgo>\n"
        "        <centerOfMass>0.031696 -0.008734 0.051804</centerOfMass>\n"
    )
    text = text.replace("      </frame>\n", extra + "      </frame>\n")
    return write(tmp_path, text, f"mvn2019_{configuration}.mvnx")


def test_mvn2019_upper_body_export_reads_and_says_what_its_positions_hold(tmp_path, capsys):
    ref = read_torso(generated(tmp_path, version=4)).trajectory
    upper = read_torso(mvn2019_shaped(tmp_path, "UpperBody"))
    assert np.array_equal(upper.trajectory.p, ref.p) and np.array_equal(upper.trajectory.t, ref.t)
    assert np.array_equal(upper.trajectory.v, ref.v)
    assert upper.header.configuration == "UpperBody"
    assert upper.header.user_scenario == "singleLevel"
    assert "pelvis near the origin" in upper.header.translation_note
    full = read_torso(mvn2019_shaped(tmp_path, "FullBody"))
    assert np.array_equal(full.trajectory.p, ref.p) and full.header.translation_note is None
    no_level = read_torso(mvn2019_shaped(tmp_path, "FullBody", "noLevel"))
    assert "user scenario 'noLevel'" in no_level.header.translation_note
    out = tmp_path / "r"
    path = tmp_path / "mvn2019_UpperBody.mvnx"
    code = main(["replay", str(path), "--method", "rjm", "--out", str(out), "--no-figure"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "configuration 'UpperBody'" in err and "not the whole body's" in err


@pytest.mark.parametrize("version", [3, 4])
def test_writer_uses_each_versions_calibration_shape(tmp_path, version):
    text = generated(tmp_path, version=version).read_text()
    cal = [ln for ln in text.splitlines() if 'type="identity"' in ln]
    assert len(cal) == 1
    assert ("index=" in cal[0]) == (version == 3)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('index="5" tc', "tc", r"bad\.mvnx:(\d+): normal frame with no index attribute"),
        ('index="5" tc', 'index="" tc', r":(\d+): normal frame with index=''"),
        ('index="5" tc', 'index="five" tc', r":(\d+): normal frame with index='five'"),
    ],
)
def test_normal_frame_without_index_names_its_line(tmp_path, old, new, message):
    path = mutate(tmp_path, old, new)
    want = next(i for i, ln in enumerate(path.read_text().splitlines(), 1) if 'time="83"' in ln)
    with pytest.raises(MvnxError, match=message) as err:
        read_torso(path)
    assert err.value.line == want
    assert "after 5 normal frames" in str(err.value)


def test_errors_name_line_and_frame(tmp_path):
    path = mutate(
        tmp_path,
        'index="9" tc="00:00:00:00" ms="150" type="normal"',
        'index="9" tc="00:00:00:00" ms="150" type="bogus"',
    )
    want = next(i for i, ln in enumerate(path.read_text().splitlines(), 1) if "bogus" in ln)
    with pytest.raises(MvnxError, match=rf"bad\.mvnx:{want}: frame 9: unknown frame type 'bogus'"):
        read_torso(path)


def test_the_stand_in_body_stands_on_the_floor():
    """A preset's frames: T8 carries the motion exactly, the other segments a body of human
    size around it (feet at the floor, head below 2 m, right arm on the right: MVN's y left)."""
    from sracomp.io.mvnx import MVN_SEGMENTS, frames_from_trajectory
    from sracomp.motion.presets import make_trajectory

    traj = make_trajectory("ud")
    frame = next(frames_from_trajectory(traj))
    z = frame.position[:, 2]
    seg = {name: frame.position[i] for i, name in enumerate(MVN_SEGMENTS)}
    assert np.allclose(seg["T8"], traj.p[0])
    assert -0.05 < z.min() < 0.05 and 1.5 < z.max() < 2.0
    assert seg["RightHand"][1] < seg["T8"][1] < seg["LeftHand"][1]
