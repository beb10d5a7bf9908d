"""Big and broken files fail fast, in one readable line (issue 35)."""

from __future__ import annotations

import numpy as np
import pytest

from sracomp.errors import MAX_ERROR_CHARS, SracompError, one_line
from sracomp.evaluation.corpus import find_recordings
from sracomp.io.bvh import BvhError, parse_bvh, read_bvh_torso
from sracomp.io.mvnx import MAX_LINE_BYTES, MvnxError, read_torso
from sracomp.io.recordings import load_recording

HEAD = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zposition\n"
TAIL = "  End Site\n  {\n    OFFSET 0 10 0\n  }\n}\n"


def bvh(frames: int, frame_time: str, rows: int | None = None) -> str:
    rows = frames if rows is None else rows
    motion = "".join(f"{k} 100 0\n" for k in range(rows))
    return f"{HEAD}{TAIL}MOTION\nFrames: {frames}\nFrame Time: {frame_time}\n{motion}"


@pytest.mark.parametrize("frame_time", ["1e-300", "0.00001", "100", "1e300", "nan"])
def test_bvh_frame_times_off_any_real_rate_are_one_line_errors(tmp_path, frame_time):
    path = tmp_path / "t.bvh"
    path.write_text(bvh(10, frame_time))
    with pytest.raises(BvhError, match="is not a frame time") as err:
        parse_bvh(path)
    assert len(str(err.value)) < 200 and "\n" not in str(err.value)


def test_bvh_frames_beyond_what_the_file_holds_fail_before_allocating(tmp_path):
    """``Frames: 10⁹`` over 10 rows: refused from the file's size (no 24 GB array)."""
    path = tmp_path / "t.bvh"
    path.write_text(bvh(10**9, "0.01", rows=10))
    with pytest.raises(BvhError, match="hold at most"):
        parse_bvh(path)
    path.write_text(bvh(12, "0.01", rows=10))  # a few missing: the count is told
    with pytest.raises(BvhError, match="Frames: 12 but only 10 rows"):
        parse_bvh(path)


def _many_joints(path, n: int) -> None:
    joints = "".join(f"  JOINT j{k}\n  {{\n    OFFSET 0 1 0\n    CHANNELS 0\n  }}\n"
                     for k in range(n))  # fmt: skip
    path.write_text(f"{HEAD}{joints}{TAIL}MOTION\nFrames: 2\nFrame Time: 0.01\n0 100 0\n1 100 0\n")


def test_bvh_with_thousands_of_joints_names_a_few_in_its_error(tmp_path):
    """5 000 joints (the issue's file had 10⁶, and an 8.9 MB error line): the missing-joint
    error names 40 of them; more than 10 000 is refused as the hierarchy is read."""
    path = tmp_path / "many.bvh"
    _many_joints(path, 5_000)
    with pytest.raises(BvhError) as err:
        read_bvh_torso(path, "Chest")
    assert "(4961 more)" in str(err.value) and len(str(err.value)) < 1000
    _many_joints(path, 10_001)
    with pytest.raises(BvhError, match="more than 10000 joints"):
        parse_bvh(path)


def test_an_mvnx_of_one_huge_line_is_refused_as_it_is_read(tmp_path):
    """A real header, then a frame whose one line never ends (the issue: 2.3 GB before the
    error): refused once the line passes MAX_LINE_BYTES, naming the line."""
    path = tmp_path / "one.mvnx"
    with path.open("w") as fh:
        fh.write('<?xml version="1.0"?>\n<mvnx xmlns="http://www.xsens.com/mvn/mvnx" '
                 'version="4">\n<subject label="s" frameRate="60" segmentCount="1">\n'
                 '<segments><segment label="T8" id="1"/></segments>\n'
                 '<frames segmentCount="1">\n<frame index="0" ms="0" type="normal">'
                 '<position>')  # fmt: skip
        fh.write("1 " * (MAX_LINE_BYTES // 2 + 10))
    with pytest.raises(MvnxError, match="line 6 is longer than 16 MB"):
        read_torso(path)


def test_name_lists_are_capped():
    from sracomp.errors import name_list

    assert name_list(["a", "b"]) == "a, b"
    names = [f"m{k}" for k in range(45)]
    assert name_list(names) == ", ".join(names[:40]) + ", … (5 more)"
    assert name_list(names[:40]) == ", ".join(names[:40])


def test_error_lines_are_capped():
    text = one_line("x " * 10_000_000)
    assert len(text) <= MAX_ERROR_CHARS and "more characters" in text and "\n" not in text
    assert one_line("a\n b") == "a b"


def test_a_folder_given_as_a_file_is_named_a_folder(tmp_path):
    for name in ("take.mvnx", "take.csv", "take.bvh", "take.c3d"):
        (tmp_path / name).mkdir()
        with pytest.raises(SracompError, match="is a folder"):
            load_recording(str(tmp_path / name), "T8")


def test_evaluate_names_every_file_it_skips(tmp_path):
    (tmp_path / "a.csv").write_text("t,px,py,pz,qw,qx,qy,qz\n0,0,0,1,1,0,0,0\n0.1,0,0,1,1,0,0,0\n")
    bag = tmp_path / "ros2_take"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (tmp_path / "notes.txt").write_text("licence")
    (tmp_path / "take.trc").write_text("markers")
    found, skipped = find_recordings(tmp_path)
    assert found == [tmp_path / "a.csv"]
    reasons = {p.name: why for p, why in skipped}
    assert set(reasons) == {"ros2_take", "take.trc"}
    assert "without its data file" in reasons["ros2_take"]
    assert "not a recording format" in reasons["take.trc"]


def test_a_streamed_csv_keeps_the_columns_not_the_text(tmp_path):
    """A segment-positions table of 71 columns is read to the same torso as before, and a
    row cut off mid-write (no line end) is left out."""
    header = ["frame_idx", "ms"] + [f"S{k}_{a}" for k in range(22) for a in "xyz"]
    header[2:5] = ["T8_x", "T8_y", "T8_z"]
    rng = np.random.default_rng(0)
    rows = rng.normal(size=(300, len(header)))
    rows[:, 1] = np.arange(300) * 10.0
    text = ",".join(header) + "\n" + "".join(",".join(f"{x:.6f}" for x in r) + "\n" for r in rows)
    path = tmp_path / "pos.csv"
    path.write_text(text + "300,3000,1.0,2.0")  # cut off
    traj, _ = load_recording(str(path), "T8")
    assert len(traj.t) == 300
    assert np.allclose(traj.p, np.round(rows[:, 2:5], 6)) and traj.t[-1] == pytest.approx(2.99)


def test_a_long_runs_figure_keeps_every_peak():
    """The run figure's envelope of a 600 000-row line: every bucket's extreme kept (the
    global ones among them), in time order; a short line unchanged."""
    from sracomp.evaluation.figures import envelope

    rng = np.random.default_rng(0)
    t = np.arange(600_000) / 1000.0
    y = rng.standard_normal(600_000)
    y[123_457], y[400_001] = 9.0, -9.0
    te, ye = envelope(t, y, 2000)
    assert len(te) == 4000 and np.all(np.diff(te) >= 0)
    assert ye.max() == 9.0 and ye.min() == -9.0
    assert 123.457 in te and 400.001 in te
    short_t, short_y = envelope(t[:3000], y[:3000], 2000)
    assert np.array_equal(short_t, t[:3000])
    assert np.array_equal(short_y, y[:3000])


def test_a_long_take_logs_fewer_rows_per_step_within_the_budget():
    """Ground-truth rows per control step: 4 for a short take, fewer for a long one, so that
    steps × substeps stays within the budget (down to 1 at the control instants)."""
    from sracomp.evaluation.experiments import LOG_ROWS_BUDGET, log_substeps
    from sracomp.motion.trajectory import TorsoTrajectory

    def take(seconds: float) -> TorsoTrajectory:
        t = np.array([0.0, seconds])
        return TorsoTrajectory(t, np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))

    assert log_substeps(take(60.0), 60.0) == 4
    assert log_substeps(take(631.18), 250.0) == 1  # the 100 MB CSV
    for seconds in (100.0, 1000.0, 1300.0, 1500.0, 2000.0, 5000.0, 10_000.0):
        k = log_substeps(take(seconds), 60.0)
        steps = seconds * 60.0
        assert 1 <= k <= 4 and (k == 1 or steps * k <= LOG_ROWS_BUDGET)
        assert k == 4 or steps * (k + 1) > LOG_ROWS_BUDGET  # no fewer rows than the budget allows


def test_a_run_past_the_log_budget_logs_and_says_fewer_rows(setup, monkeypatch):
    """The budget lowered to 1 500 rows: a 12 s take at 60 Hz (720 steps) logs 2 rows per
    control step, says so in its meta, and its indices are still computed from them."""
    from sracomp.evaluation import experiments
    from sracomp.motion.trajectory import TorsoTrajectory
    from sracomp.sim.conditions import get_conditions

    monkeypatch.setattr(experiments, "LOG_ROWS_BUDGET", 1500)
    t = np.linspace(0.0, 12.0, 721)
    p = np.zeros((t.size, 3))
    p[:, 1] = 0.03 * np.sin(2 * np.pi * 0.5 * np.maximum(t - 2.0, 0.0))
    take = TorsoTrajectory(t, p, np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1)), name="sway")
    rec = experiments.run_experiment(setup, "rjm", take, get_conditions("ideal"))
    steps = len(rec.result.control_t)
    assert rec.result.meta["log_substeps"] == 2
    assert len(rec.result.t) == 2 * steps
    assert np.allclose(np.diff(rec.result.t), 0.5 / 60.0)
    assert 0.0 < rec.run.rms_pos < 0.01
