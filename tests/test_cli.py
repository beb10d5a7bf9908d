"""The sracomp CLI: outputs written, bad input → one line on stderr, exit 2, nothing written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sracomp.cli.main import main


def run(capsys, *argv):
    """Exit code, stdout and stderr of ``sracomp argv`` (usage errors exit via SystemExit)."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_writes_outputs(tmp_path, capsys):
    out = tmp_path / "x"
    code, _, err = run(
        capsys,
        "simulate",
        "--preset",
        "ud",
        "--method",
        "rjm",
        "--conditions",
        "paper",
        "--out",
        str(out),
    )
    assert code == 0, err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["method"] == "rjm" and metrics["conditions"] == "paper"
    assert metrics["indices"]["position_violations"] == 0
    assert metrics["paper_indices"]["d_e"] >= 0
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "torso_px", "torso_py", "torso_pz"]
    assert "qdot_joint_6" in header and "ee_pz" in header
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert data.shape[1] == len(header)
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "RMS EE error" in err
    assert not list(out.glob(".*tmp"))


def test_compare_writes_table(tmp_path, capsys):
    out = tmp_path / "c"
    code, _, err = run(
        capsys,
        "compare",
        "--presets",
        "ud,random3d",
        "--methods",
        "none,rjm",
        "--conditions",
        "datasheet",
        "--out",
        str(out),
    )
    assert code == 0, err
    table = (out / "compare.md").read_text()
    assert table.count("\n") == 2 + 4
    rows = json.loads((out / "compare.json").read_text())["rows"]
    assert [(r["preset"], r["method"]) for r in rows] == [
        ("ud", "none"),
        ("ud", "rjm"),
        ("random3d", "none"),
        ("random3d", "rjm"),
    ]
    assert rows[1]["attenuation"] > 5 and rows[0]["attenuation"] == pytest.approx(1.0)
    assert (out / "compare.png").exists()


def test_simulate_custom_trajectory_and_config(tmp_path, capsys):
    traj = tmp_path / "torso.csv"
    t = np.arange(0, 6, 0.01)
    rows = np.column_stack(
        (t, 0.02 * np.sin(t) * (t > 3), 0 * t, 1.3 + 0 * t, 1 + 0 * t, 0 * t, 0 * t, 0 * t)
    )
    np.savetxt(traj, rows, delimiter=",", header="t,px,py,pz,qw,qx,qy,qz", comments="")
    cfg = tmp_path / "c.toml"
    cfg.write_text('[controller]\nk_p = 3.0\n[conditions]\nname = "slow"\nvelocity_limit = 0.5\n')
    out = tmp_path / "r"
    code, _, err = run(
        capsys,
        "simulate",
        "--trajectory",
        str(traj),
        "--conditions",
        "slow",
        "--config",
        str(cfg),
        "--out",
        str(out),
        "--no-figure",
    )
    assert code == 0, err
    meta = json.loads((out / "metrics.json").read_text())["meta"]
    assert meta["controller"]["k_p"] == 3.0 and meta["conditions"]["velocity_limit"] == 0.5
    assert not (out / "figure.png").exists()


@pytest.mark.parametrize("command", ["simulate", "compare"])
def test_config_conditions_table_not_asked_for_is_refused(tmp_path, capsys, command):
    """A config's [conditions] table that --conditions does not name would change nothing:
    one line naming both, exit 2, nothing written (a table never changes a built-in set)."""
    cfg = tmp_path / "c.toml"
    cfg.write_text('[conditions]\nname = "mounted_off"\nmount_error = [0.02, 0, 0, 0, 0, 0]\n')
    out = tmp_path / "r"
    code, _, err = run(capsys, command, "--conditions", "datasheet", "--config", str(cfg),
                       "--out", str(out))  # fmt: skip
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "mounted_off" in lines[0] and "datasheet" in lines[0], err
    assert not out.exists()


def test_velocity_limit_override(tmp_path, capsys):
    out = tmp_path / "v"
    code, _, err = run(
        capsys,
        "simulate",
        "--preset",
        "sway",
        "--conditions",
        "datasheet",
        "--velocity-limit",
        "0.2",
        "--out",
        str(out),
        "--no-figure",
    )
    assert code == 0, err
    indices = json.loads((out / "metrics.json").read_text())["indices"]
    assert indices["peak_joint_speed"] == pytest.approx(0.2)  # saturated, never above
    assert indices["velocity_violations"] == 0


BAD = [
    (["simulate", "--robot", "/nowhere/arm.urdf"], "URDF not found"),
    (["simulate", "--ee-frame", "hand"], "unknown EE frame 'hand'"),
    (["simulate", "--preset", "jump"], "unknown preset 'jump'"),
    (["simulate", "--method", "magic"], "unknown method 'magic'"),
    (["simulate", "--conditions", "moon"], "unknown condition set 'moon'"),
    (["compare", "--methods", "none,pid"], "unknown method 'pid'"),
    (["simulate", "--q0", "1,2"], "--q0 needs 6"),
    (["simulate", "--velocity-limit", "1,2"], "velocity limit needs 1 or 6 values"),
    (["simulate", "--velocity-limit", "-1"], "velocity limit > 0"),
    (["simulate", "--mount", "hip"], "invalid choice"),
]


@pytest.mark.parametrize(("argv", "message"), BAD)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    code, _, err = run(capsys, *argv, "--out", str(out))
    assert code == 2
    assert message in err
    assert err.count("\n") == 1
    assert not out.exists()


def test_bad_files_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    traj = tmp_path / "t.csv"
    traj.write_text("t,px,py,pz,qw,qx,qy,qz\n0,0,0,1,1,0,0,0\n1,0,0,1,1,0,0,0\n0.5,0,0,1,1,0,0,0\n")
    code, _, err = run(capsys, "simulate", "--trajectory", str(traj), "--out", str(out))
    assert code == 2 and "not strictly increasing" in err and err.count("\n") == 1
    traj.write_text("t,px,py,pz,qw,qx,qy,qz\n0,0,0,1,1,0,0,0\n1,nan,0,1,1,0,0,0\n")
    code, _, err = run(capsys, "simulate", "--trajectory", str(traj), "--out", str(out))
    assert code == 2 and "not finite" in err
    cfg = tmp_path / "c.toml"
    cfg.write_text("[controller]\ngain = 2\n")
    code, _, err = run(capsys, "simulate", "--config", str(cfg), "--out", str(out))
    assert code == 2 and "unknown key gain" in err and str(cfg) in err
    assert not out.exists()


def test_existing_outputs_survive_a_failed_run(tmp_path, capsys):
    out = tmp_path / "keep"
    out.mkdir()
    (out / "metrics.json").write_text("{}")
    code, _, _ = run(capsys, "simulate", "--preset", "nope", "--out", str(out))
    assert code == 2 and (out / "metrics.json").read_text() == "{}"


def test_bench_times_every_default_method_and_rejects_the_oracle(capsys):
    from sracomp.evaluation.latency import DEFAULT_METHODS

    code, out, err = run(capsys, "bench", "--steps", "1000", "--arms", "gen3lite", "--json")
    assert code == 0, err
    arm = json.loads(out)["arms"][0]
    assert tuple(arm["methods"]) == DEFAULT_METHODS
    assert ",".join(DEFAULT_METHODS) in run(capsys, "bench", "--help")[1]  # help is true
    for m in DEFAULT_METHODS:
        t = arm["methods"][m]
        assert t["samples"] == 1000 and 0 < t["p50"] <= t["p99"] <= t["max"]
    code, _, err = run(capsys, "bench", "--methods", "oracle", "--arms", "gen3lite")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "oracle" in err


def test_config_file_options_win_over_a_methods_defaults(tmp_path, capsys):
    """``ours`` defaults to k_p = 10; a config file's k_p is the user's choice and is kept."""
    cfg = tmp_path / "c.toml"
    cfg.write_text('[controller]\nk_p = 3.0\nsolver = "nbm"\n')
    used = {}
    for label, extra in (("default", ()), ("file", ("--config", str(cfg)))):
        out = tmp_path / label
        code, _, err = run(
            capsys, "simulate", "--preset", "ud", "--method", "ours", "--out", str(out),
            "--no-figure", *extra,
        )  # fmt: skip
        assert code == 0, err
        used[label] = json.loads((out / "metrics.json").read_text())["meta"]["controller"]
    assert used["default"]["k_p"] == 10.0 and used["file"]["k_p"] == 3.0
    assert used["file"]["estimator"] == "imm"  # what the file does not set stays the method's
    assert used["file"]["solver"] == "bounded"  # the solver is the one --method names


def test_simulate_reports_a_jump_that_stays(tmp_path, capsys):
    """A 1 m torso jump at 3 s that stays: the run says the controller refused it and required
    re-homing, then — the wearer standing still at the new place, as a live loop would —
    re-homed; metrics.json marks the span until then as not compensated; the arm never
    followed the jump."""
    traj = tmp_path / "jump.csv"
    t = np.arange(0, 6, 0.005)
    x = np.where(t >= 3.0, 1.0, 0.0)
    rows = np.column_stack((t, x, 0 * t, 1.3 + 0 * t, 1 + 0 * t, 0 * t, 0 * t, 0 * t))
    np.savetxt(traj, rows, delimiter=",", header="t,px,py,pz,qw,qx,qy,qz", comments="")
    out = tmp_path / "j"
    code, _, err = run(
        capsys, "simulate", "--trajectory", str(traj), "--out", str(out), "--no-figure"
    )
    assert code == 0, err
    assert "refused" in err and "re-homing" in err and "re-homed at" in err
    faults = json.loads((out / "metrics.json").read_text())["input_faults"]
    assert faults["rejected"] >= 6 and 3.0 <= faults["rehome_required_at"] <= 3.2
    # one still window (0.5 s) after the refusal lasted the horizon, the loop homed again
    assert 0.5 <= faults["rehomed_at"] - faults["rehome_required_at"] <= 0.6
    assert faults["spans"][0][0] >= 3.0 and faults["spans"][-1][1] == faults["rehomed_at"]
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1, ndmin=2)
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    time = data[:, header.index("t")]
    qdot = data[:, [i for i, h in enumerate(header) if h.startswith("qdot")]]
    q = data[:, [i for i, h in enumerate(header) if h.startswith("q_")]]
    held = (time > 3.05) & (time < faults["rehomed_at"])
    assert held.any() and np.all(qdot[held] == 0.0)  # refused, then waiting: the arm held
    # from the new home it holds the EE still again (the paper's suit noise only): it never
    # chased the torso's metre
    assert np.max(np.abs(q[time > 3.0] - q[np.searchsorted(time, 3.0)])) < 0.1


@pytest.mark.parametrize(
    "command", [["simulate"], ["compare", "--presets", "ud"], ["replay", "x.mvnx"]]
)
def test_a_negative_seed_is_a_usage_error(capsys, command):
    code, _, err = run(capsys, *command, "--seed", "-1")
    assert code == 2 and "--seed: must be an integer >= 0" in err and "Traceback" not in err


def test_compare_on_two_processes_gives_the_same_table(tmp_path, capsys):
    """``--jobs 2`` runs the blocks in a process pool: the rows equal ``--jobs 1``'s to the last
    digit, in the same order."""
    rows = {}
    for jobs in (1, 2):
        out = tmp_path / f"j{jobs}"
        code, _, err = run(capsys, "compare", "--presets", "ud,lr", "--methods", "none,rjm,ours",
                           "--jobs", str(jobs), "--out", str(out), "--no-figure")  # fmt: skip
        assert code == 0, err
        data = json.loads((out / "compare.json").read_text())
        assert data["meta"]["jobs"] == jobs
        rows[jobs] = data["rows"]
    assert [(r["preset"], r["method"]) for r in rows[2]] == [
        (p, m) for p in ("ud", "lr") for m in ("none", "rjm", "ours")
    ]
    assert rows[1] == rows[2]


def test_jobs_must_be_positive(tmp_path, capsys):
    code, _, err = run(capsys, "compare", "--jobs", "0", "--out", str(tmp_path / "x"))
    assert code == 2 and "--jobs must be >= 1" in err and len(err.strip().splitlines()) == 1


def test_warm_compiles_the_step_then_finds_it_cached(capsys):
    """``sracomp warm`` leaves the whole step's kernel in numba's cache for the arm's joint
    count; a second call says so and compiles nothing; ``--force`` runs the stages again (in
    two processes) and the whole step."""
    from sracomp.app.warm import kernels_cached
    from sracomp.kinematics.arm import ArmModel

    code, _, err = run(capsys, "warm")
    assert code == 0, err
    assert kernels_cached(ArmModel.builtin("gen3lite"))
    code, out, _ = run(capsys, "warm")
    assert code == 0 and "compiled already" in out and "stage" not in out
    code, out, _ = run(capsys, "warm", "--force", "--jobs", "2")
    assert code == 0
    assert "stage prepare" in out and "stage solve" in out and "whole step" in out


def test_warm_up_refuses_an_unknown_stage():
    from sracomp.compensation.controller import CompensationController
    from sracomp.kinematics.arm import ArmModel
    from sracomp.kinematics.mount import Mount

    ctl = CompensationController(ArmModel.builtin("gen3lite"), Mount.preset("right"))
    with pytest.raises(ValueError, match="stage"):
        ctl.warm_up(np.zeros(6), "both")


def test_warm_compiles_here_when_worker_processes_fail(monkeypatch):
    """A pool that cannot start (BrokenProcessPool, e.g. a script read from stdin, which
    spawn cannot re-import): the stages compile in this process instead, and it is said."""
    from concurrent.futures.process import BrokenProcessPool

    import sracomp.app.pool as pool
    from sracomp.app.warm import warm_kernels
    from sracomp.kinematics.arm import ArmModel

    real = pool.map_items

    def no_workers(fn, items, workers=1, progress=None):
        if workers > 1:
            raise BrokenProcessPool("a child process terminated abruptly")
        return real(fn, items, workers, progress)

    monkeypatch.setattr(pool, "map_items", no_workers)
    said: list[str] = []
    warm_kernels(ArmModel.builtin("gen3lite"), said.append, 2, force=True)
    assert any("compiling here" in s for s in said)
    assert any("stage prepare" in s for s in said) and any("whole step" in s for s in said)
