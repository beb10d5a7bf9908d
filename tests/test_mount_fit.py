"""Mount calibration against simulated sessions whose true mount is known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sracomp.errors import SracompError
from sracomp.evaluation.calibration_sessions import simulate_session
from sracomp.kinematics.mount_fit import calibrate_mount, fit_fixed_point
from sracomp.spatial import rotation_angle_between

ERROR = np.array([0.01, 0.01, 0.01, math.radians(3), math.radians(3), math.radians(3)])


@pytest.fixture(scope="module", params=["fixed-point", "tracker"])
def session(request, setup):
    true = setup.mount.perturbed(ERROR)
    tracker = request.param == "tracker"
    s = simulate_session(setup.arm, true, setup.q0, duration=60.0, hold=not tracker,
                         tracker_noise=0.0005 if tracker else None)  # fmt: skip
    assert s.ik_error < 1e-6  # the simulated arm really held the point
    ee_b = np.array([setup.arm.fk(q)[0] for q in s.q])
    return request.param, s, ee_b, true


def test_recovers_a_known_mount_error(setup, session):
    """3° about each axis and 1 cm along each, 60 s with the suit's noise: recovered to
    ≤ 1 mm and ≤ 0.2°, inside 4 σ of the reported uncertainty; the fixed point (or the
    tracker registration) recovered too."""
    procedure, s, ee_b, true = session
    fit = calibrate_mount(s.t, s.p_h, s.q_h, ee_b, setup.mount, s.tracked)
    assert fit.procedure == procedure
    if procedure == "fixed-point":
        assert np.linalg.norm(fit.extra["point"] - s.point) < 0.002
    else:
        assert rotation_angle_between(
            fit.extra["r_w"],
            np.array(
                [
                    [math.cos(math.pi / 6), -math.sin(math.pi / 6), 0],
                    [math.sin(math.pi / 6), math.cos(math.pi / 6), 0],
                    [0, 0, 1],
                ]
            ),
        ) < math.radians(0.2)
    dp = fit.mount.p_hb - true.p_hb
    assert np.linalg.norm(dp) <= 0.001
    assert math.degrees(rotation_angle_between(fit.mount.r_hb, true.r_hb)) <= 0.2
    assert np.all(np.abs(dp) <= 4 * fit.std[:3])
    assert fit.poorly_observed == [] and fit.samples == len(s.t)


def test_noise_free_session_is_recovered_exactly(setup):
    """Without noise the fit is exact: the residual model and its Jacobian are right (a wrong
    sign in either leaves an error or no convergence)."""
    true = setup.mount.perturbed(ERROR)
    s = simulate_session(setup.arm, true, setup.q0, duration=20.0, noise_pos=0.0,
                         noise_rot_deg=0.0, noise_joint=0.0)  # fmt: skip
    ee_b = np.array([setup.arm.fk(q)[0] for q in s.q])
    fit = calibrate_mount(s.t, s.p_h, s.q_h, ee_b, setup.mount, smooth=0.0)
    assert fit.mount.p_hb == pytest.approx(true.p_hb, abs=1e-9)
    assert rotation_angle_between(fit.mount.r_hb, true.r_hb) < 1e-8


def test_a_motion_without_rotation_cannot_separate_the_lever_arm(setup):
    """A wearer who only translates: in the fixed-point procedure the mount position and the
    point are the same unknown to the data, and the fit says so — with an unbounded
    uncertainty (a pseudo-inverse reported ±5 mm for what the data cannot fix at all), while
    the rotation, which the data do see, keeps a finite one."""
    s = simulate_session(setup.arm, setup.mount, setup.q0, duration=20.0)
    ee_b = np.array([setup.arm.fk(q)[0] for q in s.q])
    still = np.tile([1.0, 0.0, 0.0, 0.0], (len(s.t), 1))
    fit = fit_fixed_point(s.p_h, still, ee_b, setup.mount)
    assert {"x", "y", "z"} <= set(fit.poorly_observed)
    assert np.all(np.isposinf(fit.std[:3]))
    assert np.all(np.isfinite(fit.std[3:]))


def test_bad_calibration_input(setup):
    with pytest.raises(SracompError, match="at least 30"):
        fit_fixed_point(np.zeros((5, 3)), np.tile([1.0, 0, 0, 0], (5, 1)), np.zeros((5, 3)),
                        setup.mount)  # fmt: skip


def test_cli_calibrate_writes_a_mount_the_other_commands_read(tmp_path, setup, capsys):
    """A session CSV (fixed point, 30 s) → ``sracomp calibrate`` → mount.toml close to the true
    mount → ``simulate --config mount.toml`` runs on it; bad input is one line, exit 2."""
    from sracomp.cli.main import main
    from sracomp.io.configfile import load_toml
    from sracomp.io.session_csv import write_session_csv
    from sracomp.kinematics.mount import MountConfig

    true = setup.mount.perturbed(ERROR)
    s = simulate_session(setup.arm, true, setup.q0, duration=30.0)
    session = tmp_path / "session.csv"
    write_session_csv(session, s.t, s.p_h, s.q_h, s.q, setup.arm.joint_names)
    out = tmp_path / "mount.toml"
    assert main(["calibrate", str(session), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "fixed-point calibration from 1800 samples" in err
    mount = load_toml(out, {"mount": MountConfig})["mount"].mount()
    assert np.linalg.norm(mount.p_hb - true.p_hb) < 0.0015
    assert math.degrees(rotation_angle_between(mount.r_hb, true.r_hb)) < 0.3
    run = tmp_path / "run"
    assert main(["simulate", "--config", str(out), "--out", str(run), "--no-figure"]) == 0
    import json

    meta = json.loads((run / "metrics.json").read_text())["meta"]
    assert meta["mount_p_hb"] == pytest.approx(mount.p_hb.tolist())
    session.write_text("t,px\n0,1\n")
    assert main(["calibrate", str(session), "--out", str(out)]) == 2
    assert "missing column" in capsys.readouterr().err


def test_session_writer_with_a_tracker(tmp_path, setup):
    """With tracker columns, a sample the tracker did not see is left out; the file reads back
    with the tracker procedure's columns."""
    from sracomp.io.session_csv import SessionWriter, read_session_csv

    w = SessionWriter(tmp_path / "s.csv", setup.arm.joint_names, tracker=True)
    ident = np.array([1.0, 0.0, 0.0, 0.0])
    for k in range(40):
        seen = None if k == 7 else np.array([0.1 * k, 0.0, 1.0])
        w.write(k / 60, np.array([0.0, 0.0, 1.3]), ident, setup.q0, seen)
    assert w.close() == tmp_path / "s.csv"
    data = read_session_csv(tmp_path / "s.csv", setup.arm.joint_names)
    assert len(data.t) == 39 and data.tracked is not None
    assert 0.7 not in np.round(data.tracked[:, 0], 6)


def test_cli_calibrate_with_a_tracker_log(tmp_path, setup, capsys):
    """The tracker procedure from a session CSV plus the tracker's own log (t, x, y, z, at
    its own rate on the same clock): interpolated, fitted, within 1 mm / 0.2°."""
    from sracomp.cli.main import main
    from sracomp.io.configfile import load_toml
    from sracomp.io.session_csv import write_session_csv
    from sracomp.kinematics.mount import MountConfig

    true = setup.mount.perturbed(ERROR)
    s = simulate_session(setup.arm, true, setup.q0, duration=60.0, hold=False,
                         tracker_noise=0.0005)  # fmt: skip
    session = tmp_path / "session.csv"
    write_session_csv(session, s.t, s.p_h, s.q_h, s.q, setup.arm.joint_names)
    log = tmp_path / "tracker.csv"
    every = slice(None, None, 2)  # the tracker at 30 Hz
    np.savetxt(log, np.column_stack((s.t[every], s.tracked[every])), delimiter=",",
               header="t,x,y,z", comments="")  # fmt: skip
    out = tmp_path / "mount.toml"
    assert main(["calibrate", str(session), "--tracker", str(log), "--out", str(out)]) == 0
    assert "tracker calibration" in capsys.readouterr().err
    mount = load_toml(out, {"mount": MountConfig})["mount"].mount()
    assert np.linalg.norm(mount.p_hb - true.p_hb) <= 0.001
    assert math.degrees(rotation_angle_between(mount.r_hb, true.r_hb)) <= 0.2
    log.write_text("t,x\n0,1\n")
    assert main(["calibrate", str(session), "--tracker", str(log), "--out", str(out)]) == 2
    assert "needs columns t, x, y, z" in capsys.readouterr().err


def test_joint_state_datagrams_are_decoded_by_name_or_position(setup):
    from sracomp.io.joint_stream import JointStateReceiver

    rx = JointStateReceiver("127.0.0.1", 0, setup.arm.joint_names)
    try:
        names = list(setup.arm.joint_names)
        q = np.arange(len(names), dtype=float) * 0.1
        import json

        by_name = json.dumps({"joints": names[::-1] + ["gripper"], "q": [*q[::-1], 9.0]})
        assert rx.decode(by_name.encode()) == pytest.approx(q)
        assert rx.decode(json.dumps({"q": q.tolist()}).encode()) == pytest.approx(q)
        for bad in (b"", b"[1, 2]", b'{"q": [1]}', b'{"q": [1, "x"]}',
                    json.dumps({"joints": names[:2], "q": [0, 0]}).encode(),
                    json.dumps({"q": [float("nan")] * len(names)}).encode(),
                    b"[" * 100_000 + b"]" * 100_000,  # nesting json gives up on
                    json.dumps({"joints": [[n] for n in names], "q": q.tolist()}).encode(),
                    json.dumps({"joints": names, "q": {"a": 1}}).encode(),
                    b'{"q": ' + b"[" * 5000 + b"]" * 5000 + b"}",
                    "{\"q\": [\u00e9]}".encode("latin-1")):  # fmt: skip
            assert rx.decode(bad) is None, bad
    finally:
        rx.close()


def test_cli_calibrate_refuses_what_it_cannot_know(tmp_path, setup, capsys):
    """A session whose torso jumps 1 m and stays there (a re-anchoring), and one that only
    translates (the lever arm unknown): one line, exit 2, nothing written — unless --force. A
    mount written with 8 decimals loads back (it was refused as 'not a proper rotation')."""
    from sracomp.cli.main import main
    from sracomp.io.configfile import load_toml
    from sracomp.io.session_csv import write_session_csv
    from sracomp.kinematics.mount import MountConfig

    s = simulate_session(setup.arm, setup.mount.perturbed(ERROR), setup.q0, duration=20.0)
    out = tmp_path / "mount.toml"
    jumped = s.p_h.copy()
    jumped[600:, 0] += 1.0
    session = tmp_path / "jump.csv"
    write_session_csv(session, s.t, jumped, s.q_h, s.q, setup.arm.joint_names)
    assert main(["calibrate", str(session), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the torso jumps 99" in err[0] and not out.exists()
    still = np.tile([1.0, 0.0, 0.0, 0.0], (len(s.t), 1))
    session = tmp_path / "translation.csv"
    write_session_csv(session, s.t, s.p_h, still, s.q, setup.arm.joint_names)
    assert main(["calibrate", str(session), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown" in err[0] and "x, y, z" in err[0] and not out.exists()
    assert main(["calibrate", str(session), "--out", str(out), "--force"]) == 0
    assert out.exists()
    rng = np.random.default_rng(5)
    for _ in range(200):
        q = rng.normal(size=4)
        q = np.round(q / np.linalg.norm(q), 8)
        cfg = MountConfig(p_hb=(0.0, -0.2, 0.1), q_hb=tuple(q))
        cfg.mount()  # raises ConfigError if the rotation is refused
    text = out.read_text()
    assert load_toml(out, {"mount": MountConfig})["mount"].mount() is not None and "q_hb" in text
