"""sracomp evaluate: a folder of recordings × arms × methods, the same numbers one after the
other, on two processes and on a Dask cluster; and the real takes in ../shared, where the
default method must not lose to the paper's RJM, recomputed from the files a run writes."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sracomp.cli.main import main
from sracomp.evaluation.indices import orientation_error_deg
from sracomp.motion.trajectory import TorsoTrajectory

REAL = Path(__file__).resolve().parents[2] / "shared" / "fixtures" / "real"
RATE = 60.0


def corpus(tmp_path: Path) -> Path:
    folder = tmp_path / "takes"
    folder.mkdir()
    t = np.arange(0.0, 5.0, 1.0 / RATE)
    for name, x in (
        ("start.csv", 0.3 * np.minimum(t, 0.5) + np.where(t > 2, 0.02 * np.sin(3 * t), 0.0)),
        ("sway.csv", np.where(t > 1.5, 0.03 * np.sin(2.0 * (t - 1.5)), 0.0)),
    ):
        traj = TorsoTrajectory(t, np.column_stack((x, 0 * t, 1.3 + 0 * t)),
                               np.tile([1.0, 0, 0, 0], (t.size, 1)))  # fmt: skip
        data = np.column_stack((traj.t, traj.p, traj.q))
        np.savetxt(folder / name, data, delimiter=",", header="t,px,py,pz,qw,qx,qy,qz",
                   comments="")  # fmt: skip
    (folder / "notes.txt").write_text("not a recording")
    return folder


def evaluate(folder: Path, out: Path, *extra: str) -> dict:
    code = main(["evaluate", str(folder), "--methods", "none,rjm", "--out", str(out), *extra])
    assert code == 0
    return json.loads((out / "evaluate.json").read_text())


def numbers(data: dict) -> list[tuple]:
    return [(o["recording"], o["arm"], o["method"], o["rms_pos"], o["rms_rot_deg"], o["t_home"])
            for o in data["outcomes"]]  # fmt: skip


def test_evaluate_gives_the_same_numbers_on_one_and_two_processes(tmp_path, capsys):
    folder = corpus(tmp_path)
    one = evaluate(folder, tmp_path / "one", "--jobs", "1")
    two = evaluate(folder, tmp_path / "two", "--jobs", "2")
    assert numbers(one) == numbers(two)
    assert len(one["outcomes"]) == 4 and all(o["failed"] is None for o in one["outcomes"])
    summary = {r["method"]: r for r in one["summary"]}
    assert summary["rjm"]["rms_mm_mean"] < 0.2 * summary["none"]["rms_mm_mean"]
    text = (tmp_path / "one" / "evaluate.md").read_text()
    assert "| start.csv | gen3lite | rjm |" in text and "first still" in text
    assert (tmp_path / "one" / "evaluate.png").stat().st_size > 10_000


def test_evaluate_on_a_local_dask_cluster(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    folder = corpus(tmp_path)
    local = evaluate(folder, tmp_path / "local", "--jobs", "1")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:  # fmt: skip
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        remote = evaluate(folder, tmp_path / "dask", "--cluster", cluster.scheduler_address)
    assert numbers(remote) == numbers(local)


def test_evaluate_errors_are_one_line(tmp_path, capsys):
    code = main(["evaluate", str(tmp_path), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "no recordings" in err[0]
    code = main(["evaluate", str(corpus(tmp_path)), "--cluster", "http://x", "--out",
                 str(tmp_path / "o")])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "tcp://" in err[0]


@pytest.mark.skipif(not REAL.is_dir(), reason="../shared/fixtures/real is not beside the checkout")
def test_on_the_real_takes_ours_never_loses_to_rjm(tmp_path, capsys):
    """The dancer (T8 positions, 240 Hz) and the MVN 2019 v4 upper-body take, Gen3 lite,
    recorded conditions. Without the wearer's clearance (--clearance 0, the paper's arm):
    ours ≤ rjm on both, every method from the same reference. With it (the default) every
    method keeps every moved link ≥ 5 cm from the takes' own body, evaluate's runs built by
    the one builder (it used to skip the clearance: the arm −28 mm in the dancer's arm);
    ours ≤ rjm on v4 — the dancer's forearm sweeps through the held EE and both yield."""
    folder = tmp_path / "real"
    folder.mkdir()
    for name in ("dancer_xsens_positions.csv", "upper_body_mvn2019.mvnx"):
        (folder / name).symlink_to(REAL / name)

    def outcomes(*extra):
        out = tmp_path / ("e" + "".join(extra))
        code = main(["evaluate", str(folder), "--methods", "none,rjm,ours", "--out", str(out),
                     *extra])  # fmt: skip
        assert code == 0
        data = json.loads((out / "evaluate.json").read_text())
        return {(o["recording"], o["method"]): o for o in data["outcomes"]}

    by = outcomes("--clearance", "0")
    for rec in ("dancer_xsens_positions.csv", "upper_body_mvn2019.mvnx"):
        assert by[(rec, "ours")]["rms_pos"] <= by[(rec, "rjm")]["rms_pos"]
        assert by[(rec, "rjm")]["rms_pos"] < 0.7 * by[(rec, "none")]["rms_pos"]
        assert by[(rec, "ours")]["t_home"] == by[(rec, "none")]["t_home"]
    assert by[("dancer_xsens_positions.csv", "ours")]["clearance"] < 0.0  # through her arm
    clear = outcomes()
    for (rec, method), o in clear.items():
        assert o["clearance"] >= 0.05, (rec, method, o["clearance"], o["clearance_part"])
    v4 = "upper_body_mvn2019.mvnx"
    assert clear[(v4, "ours")]["rms_pos"] <= clear[(v4, "rjm")]["rms_pos"]


@pytest.mark.skipif(not REAL.is_dir(), reason="../shared/fixtures/real is not beside the checkout")
def test_a_real_takes_indices_recompute_from_its_trajectory_csv(tmp_path, capsys):
    out = tmp_path / "r"
    code = main(["replay", str(REAL / "dancer_xsens_positions.csv"), "--method", "ours",
                 "--conditions", "recorded", "--out", str(out), "--no-figure"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    metrics = json.loads((out / "metrics.json").read_text())
    with open(out / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    used = np.array([r["evaluated"] == "1" for r in rows])
    ee = np.array([[float(r[f"ee_p{a}"]) for a in "xyz"] for r in rows])[used]
    ref = np.array([float(rows[0][f"ref_p{a}"]) for a in "xyz"])
    ee_q = np.array([[float(r[f"ee_q{a}"]) for a in "wxyz"] for r in rows])[used]
    ref_q = np.array([float(rows[0][f"ref_q{a}"]) for a in "wxyz"])
    rms = math.sqrt(np.mean(np.sum((ee - ref) ** 2, axis=1)))
    rot = math.sqrt(np.mean(orientation_error_deg(ee_q, ref_q) ** 2))
    assert rms == pytest.approx(metrics["indices"]["rms_pos"], rel=1e-6)
    assert rot == pytest.approx(metrics["indices"]["rms_rot_deg"], rel=1e-5, abs=1e-6)
    assert metrics["reference"]["ee_p"] == pytest.approx(ref.tolist(), abs=1e-8)


def test_run_many_on_two_processes_gives_the_records_run_one_by_one(setup):
    """The benchmarks' batches: run_many's records on two processes equal run_experiment's one
    after the other (RMS to the last digit), in the items' order."""
    from sracomp.evaluation.experiments import run_experiment, run_many
    from sracomp.motion.presets import make_trajectory
    from sracomp.sim.conditions import get_conditions

    paper = get_conditions("paper")
    cells = (("ud", "rjm", 0), ("lr", "ours", 1), ("ud", "ours", 2))
    items = [(setup, method, make_trajectory(p), paper, seed) for p, method, seed in cells]
    pooled = run_many(items, workers=2)
    alone = [run_experiment(s, m, t, c, seed=k) for s, m, t, c, k in items]
    assert [r.method for r in pooled] == ["rjm", "ours", "ours"]
    assert [r.run.rms_pos for r in pooled] == [r.run.rms_pos for r in alone]
    assert [r.run.rms_rot_deg for r in pooled] == [r.run.rms_rot_deg for r in alone]


def test_paths_are_absolute_before_dispatch(tmp_path, monkeypatch):
    """A cluster's workers open files in their own working directories: recordings and URDF
    arms are absolute before the jobs leave (the issue: 'file not found' for every run)."""
    from sracomp.evaluation.corpus import ArmSpec, find_recordings

    (tmp_path / "takes").mkdir()
    (tmp_path / "takes" / "a.csv").write_text("t,px\n")
    (tmp_path / "arm.urdf").write_text("<robot/>")
    monkeypatch.chdir(tmp_path)
    found, _ = find_recordings("takes")
    assert found == [tmp_path / "takes" / "a.csv"] and found[0].is_absolute()
    assert ArmSpec.parse("arm.urdf").robot == str(tmp_path / "arm.urdf")
    assert ArmSpec.parse("arm.urdf:base:tool").robot == str(tmp_path / "arm.urdf")
    assert ArmSpec.parse("gen3lite").robot == "gen3lite"


def test_takes_mostly_out_of_reach_are_summarised_apart():
    """A take out of reach 92 % of the time (the issue: 1086 ± 4634 mm mixed with the rest)
    gets its own summary row; the others' row shows their in-reach RMS and reach."""
    from sracomp.evaluation.corpus import EvalOutcome, markdown, summary_rows

    def take(name, rms, out):
        o = EvalOutcome(name, "gen3lite", "ours")
        o.rms_pos, o.rms_pos_in_reach, o.fraction_out_of_reach = rms, rms / 2, out
        o.max_pos, o.rms_rot_deg, o.t_home = rms, 1.0, 0.5
        return o

    outcomes = [take("a", 0.001, 0.0), take("b", 0.002, 0.1), take("walk", 4.0, 0.92)]
    rows = {r["reach"]: r for r in summary_rows(outcomes)}
    assert rows["in reach"]["recordings"] == 2 and rows["mostly out of reach"]["recordings"] == 1
    assert rows["in reach"]["rms_mm_mean"] == pytest.approx(1.5)
    assert rows["in reach"]["out_of_reach"] == pytest.approx(0.05)
    text = markdown(outcomes)
    assert "| gen3lite | ours | mostly out of reach | 1 |" in text
    assert "RMS mm in reach" in text.splitlines()[2]
