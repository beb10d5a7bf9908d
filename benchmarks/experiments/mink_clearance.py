"""The wearer's clearance side by side with mink's collision avoidance: same arm, same body,
same samples.

Usage: python -m benchmarks.experiments.mink_clearance [--takes random3d,upper_body_mvn2019.mvnx]
       [--clearance 0.08,0] [--conditions datasheet]

Needs ``pip install mink`` (mink 1.3, Kevin Zakka's differential IK on MuJoCo; not a
dependency of sracomp). Issue 37: the Gen3 lite at its ``--clearance`` posture and at its
default posture (whose upper arm overlaps the head at rest by 2 mm) on the right shoulder,
the wearer the standard 1.75 m body with the head at rest (MuJoCo's wearer,
:func:`sracomp.sim.mujoco_model.wearer_capsules`: head, neck, trunk, support), and

* ``ours`` with ``keep_clear`` on that same body (the velocity dampers d_i 0.15 m, d_s 0.05 m);
* mink: ``solve_ik`` each sample on the MuJoCo model of the same arm with the torso held at
  its home pose (the torso's motion enters as the EE target, the home EE pose expressed in the
  torso frame of the sample), a FrameTask on the EE marker (position cost 1, orientation 0.1),
  a PostureTask (1e-3), ConfigurationLimit, VelocityLimit at the arm's speed limits and
  ``CollisionAvoidanceLimit`` between the links the joints move and the wearer's geoms with
  mc_rtc's distances (minimum 0.05 m, detection 0.15 m), DAQP.

Both see the same samples (the conditions' sensor model: noise, latency; mink has no
estimator and no prediction, as it ships). Per take: EE position RMS from the EE's true pose
at homing, the smallest clearance of the moved links from each body part (the same index,
:func:`sracomp.compensation.clearance.run_clearance`, on the joints each logged) and mink's
solve time. Seed 0.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from benchmarks import common
from sracomp.app.setup import Setup
from sracomp.body.arm_shape import arm_links
from sracomp.body.keep_clear import KEPT_CLEAR, KeepClear
from sracomp.compensation.clearance import run_clearance
from sracomp.compensation.options import ControllerConfig
from sracomp.evaluation.experiments import run_experiment, run_take
from sracomp.io.posture_cache import working_posture
from sracomp.io.recordings import load_recording, recorded_conditions
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.motion.presets import PRESETS, make_trajectory
from sracomp.sim.conditions import get_conditions
from sracomp.sim.mujoco_model import build_mjcf, wearer_capsules
from sracomp.spatial import quat_to_matrix


def take_of(name: str):
    """A preset by name, or a real take of ../shared/fixtures/real without its measured
    segments (both sides see the same static body)."""
    if name in PRESETS:
        return make_trajectory(name), False
    traj, _ = load_recording(str(common.REAL_TAKES / name), "T8", {})
    traj.segments, traj.head_q = None, None
    return traj, True


def mink_run(arm: ArmModel, mount: Mount, q0: np.ndarray, samples, arrivals: np.ndarray,
             t_home: float, home_ee: tuple[np.ndarray, np.ndarray],
             rate: float) -> tuple:  # fmt: skip
    """mink on the samples after homing (see the module docstring), each command held from
    its sample's arrival (s, the run's clock) until the next, as the simulator holds ours:
    (times on the run's clock, four per period, the joints then, solve times in µs)."""
    import mink
    import mujoco

    home = next(s for s in samples if s.t >= t_home)
    xml = build_mjcf(arm, mount, home.p, home.q)
    xml = "\n".join(line for line in xml.splitlines() if 'name="torso_free"' not in line)
    model = mujoco.MjModel.from_xml_string(xml)
    config = mink.Configuration(model, q0.copy())
    frame = mink.FrameTask("ee_marker", "site", position_cost=1.0, orientation_cost=0.1)
    posture = mink.PostureTask(model, cost=1e-3)
    posture.set_target_from_configuration(config)
    moved = [model.geom(g).name for g in range(model.ngeom)
             if model.geom(g).name.startswith("link_") and model.geom_conaffinity[g]]
    wearer = [model.geom(g).name for g in range(model.ngeom)
              if model.geom(g).name.startswith("wearer_")
              and model.geom(g).name.removeprefix("wearer_") in KEPT_NAMES]
    limits = [
        mink.ConfigurationLimit(model),
        mink.VelocityLimit(model, dict(zip(arm.joint_names, arm.limits.velocity, strict=True))),
        mink.CollisionAvoidanceLimit(model, [(moved, wearer)],
                                     minimum_distance_from_collisions=0.05,
                                     collision_detection_distance=0.15),
    ]  # fmt: skip
    r_h0, p_h0 = quat_to_matrix(home.q), home.p
    p_e0, r_e0 = home_ee
    dt = 1.0 / rate
    ts, qs, solve_us = [], [], []
    for s, arrival in zip(samples, arrivals, strict=True):
        if s.t < home.t:
            continue
        r_t = quat_to_matrix(s.q)  # the home EE in this sample's torso frame, then in the
        p_rel, r_rel = r_t.T @ (p_e0 - s.p), r_t.T @ r_e0  # model's (torso held at home)
        target = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(r_h0 @ r_rel),
                                                        p_h0 + r_h0 @ p_rel)  # fmt: skip
        frame.set_target(target)
        t0 = time.perf_counter()
        vel = mink.solve_ik(config, [frame, posture], dt, "daqp", limits=limits)
        solve_us.append(1e6 * (time.perf_counter() - t0))
        for j in range(4):  # the command held over the period, logged four times
            ts.append(arrival + j * dt / 4)
            qs.append(config.q + vel * j * dt / 4)
        config.integrate_inplace(vel, dt)
    return np.array(ts), np.array(qs), np.array(solve_us)


#: The wearer's geoms the arm keeps clear of (the posture's and keep_clear's parts).
KEPT_NAMES = ("head", "neck", "lumbar", "thorax", "shoulder_support")


def ee_rms(arm: ArmModel, mount: Mount, traj, t: np.ndarray, q: np.ndarray,
           home_ee: tuple[np.ndarray, np.ndarray], t_from: float) -> float:  # fmt: skip
    """EE position RMS (m) of joints ``q`` at times ``t`` (s, the run's clock) after
    ``t_from``, from the EE's true home pose, the torso where the take says it was."""
    p_h, q_h, _, _ = traj.interpolate(traj.t[0] + t)
    err = []
    for i in np.flatnonzero(t > t_from):
        r = quat_to_matrix(q_h[i])
        ee = p_h[i] + r @ (mount.p_hb + mount.r_hb @ arm.fk(q[i])[0])
        err.append(np.linalg.norm(ee - home_ee[0]))
    return float(np.sqrt(np.mean(np.square(err))))


def main() -> None:
    parser = common.parser(__doc__, conditions="datasheet")
    parser.add_argument("--takes", default="random3d,upper_body_mvn2019.mvnx")
    parser.add_argument("--clearance", default="0.08,0",
                        help="the postures' clearances (m; 0: the default posture)")
    args = parser.parse_args()
    try:
        import mink  # noqa: F401
    except ImportError:
        raise SystemExit("this benchmark needs mink: pip install mink") from None
    arm, mount = ArmModel.builtin("gen3lite"), Mount.preset("right")
    for clearance in (float(c) for c in args.clearance.split(",")):
        one_posture(args, arm, mount, clearance)


def one_posture(args, arm: ArmModel, mount: Mount, clearance: float) -> None:
    """The table of one posture (its --clearance; 0: the default posture)."""
    q0 = working_posture(arm, mount, clearance=clearance).q
    body = [c for c in wearer_capsules(mount) if c.part in KEPT_CLEAR]
    moved_links = [k for k in arm_links(arm) if not k.mount_placed]
    keep = KeepClear(arm, mount, 0.05, body, moved_links)
    config = dataclasses.replace(ControllerConfig(), keep_clear=True)
    setup = dataclasses.replace(Setup.create(arm, mount, q0, config), body=keep)
    label = f"the --clearance {clearance:g} posture" if clearance else "the default posture"
    print(f"\nGen3 lite, right shoulder, {label}; the standard wearer with the head at rest "
          "(clearance of the moved links, mm; the time the head was nearer than 5 cm, s)\n")
    print("| take | method | EE RMS mm | head | head < 5 cm s | neck | trunk | support | "
          "solve p50 µs |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in args.takes.split(","):
        traj, real = take_of(name)
        cond = recorded_conditions(traj) if real else get_conditions(args.conditions)
        rec = (run_take(setup, "ours", traj) if real
               else run_experiment(setup, "ours", traj, cond, seed=0))  # fmt: skip
        res = rec.result
        t_from = res.meta["evaluation_from_s"]
        home_ee = (res.home_ee_p, quat_to_matrix(res.home_ee_q))
        samples, arrivals = cond.sensor(seed=0).observe(traj)  # what ours saw
        # homing at the run's own instant (the samples' stamps are on the take's clock)
        t_home = traj.t[0] + res.t_home
        ts, qs, us = mink_run(arm, mount, q0, samples, arrivals, t_home, home_ee, cond.rate)
        ours_clear = parts(run_clearance(arm, mount, res.t, res.q, body, moved_links))
        mink_clear = parts(run_clearance(arm, mount, ts, qs, body, moved_links))
        ours_ee = rec.run.rms_pos
        mink_ee = ee_rms(arm, mount, traj, ts, qs, home_ee, t_from)
        for method, ee, clear, solve in (("ours + keep_clear", ours_ee, ours_clear, None),
                                          ("mink", mink_ee, mink_clear, np.median(us))):
            near = clear["head"][1]
            cells = " | ".join(f"{1000 * clear[p][0]:.0f}" if p in clear else "–"
                               for p in ("neck", "trunk", "support"))  # fmt: skip
            print(f"| {name} | {method} | {1000 * ee:.2f} | {1000 * clear['head'][0]:.0f} | "
                  f"{near:.2f} | {cells} | {'–' if solve is None else f'{solve:.0f}'} |",
                  flush=True)  # fmt: skip


def parts(clearance) -> dict[str, tuple[float, float]]:
    """Per body part, the smallest clearance (m) of the links the joints move and how long
    (s) they were nearer than 5 cm."""
    return {c.part: (c.distance, c.near_s) for c in clearance if not c.mount_placed}


if __name__ == "__main__":
    main()
