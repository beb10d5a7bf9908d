"""Mutation check of the signs and terms that matter: each mutation is applied to a copy of the
sources and its test file must fail on it.

Usage: python tests/mutation_check.py [NAME ...]   (about a minute per mutation: the kernels
recompile; names select mutations, default all)

Mutations:

* ``lever arm``: J_B ẋ_B's linear part ``v + ω × p`` becomes ``v − ω × p``;
* ``omega_B``: the base angular velocity to cancel, ω_B, changes sign;
* ``quaternion error order``: ΔQ = Q_d ⊗ Q_c⁻¹ becomes Q_c ⊗ Q_d⁻¹ (these three against
  ``tests/test_physics.py``);
* ``velocity row``: the fused velocity corrects the acceleration instead of the rate;
* ``J_l inverse``: the −½ φ× term of J_l(φ)⁻¹ changes sign;
* ``noise estimate``: the third differences' 20 σ² becomes σ² × 20/3 (a wrong variance factor);
* ``channel trapezoid``: the velocity channel's trapezoid is added to the increment it is
  judged against, not taken off;
* ``channel increment order``: the rotation increment the angular channel is judged against
  is q_prev ⊗ q⁻¹ instead of q ⊗ q_prev⁻¹;
* ``watchdog``: a gap past the timeout keeps the last command instead of the controlled stop;
* ``arrival order``: jittered arrivals may equal their predecessor;
* ``limit horizon``: the position bounds hold for one period only (these eight against
  ``tests/test_suit_sensing.py``);
* ``saturation gain``: the bounded solver keeps K_P where the motion is out of reach;
* ``saturation check``: it softens K_P where the motion is *within* reach (these two against
  ``tests/test_bounded.py``);
* ``base acceleration``: the torso's imposed linear acceleration changes sign;
* ``base angular frame``: its angular acceleration is imposed in Σ_I, not the torso frame;
* ``drive feed-forward``: the ``model`` drive's inertia feed-forward changes sign (these three
  against ``tests/test_mujoco.py``);
* ``saturation box``: the saturation check judges reachability in the acceleration window
  instead of the speed and position bounds (against ``tests/test_bounded.py``);
* ``d_eps frame``: Δε is rotated by R_B^{H,t0} instead of its transpose;
* ``mount transposed``: the controller is given the mount's R_B^H transposed;
* ``refined home frame``: the refined R_I^{H,t0} is the averaged orientation, not its
  transpose;
* ``release hysteresis``: RJM's automatic release switches when another axis is *not* better
  by the margin (these four against ``tests/test_frames_pinned.py``);
* ``sweep rows``: every sphere of the head's sweep its own damper group (eight rows of one
  head crowd out the parts beside it);
* ``sweep replaced``: the measured head replaces the head's sweep in the guard instead of
  joining it;
* ``outrun horizon``: a part closing in faster than the link can retreat is judged at its
  distance, not nearer; ``outrun retreat sign``: the link's best retreat is added to the part's
  speed instead of taken off (these four against ``tests/test_body_dampers.py``; the walker's
  tests need ``../shared``).

The formulas live once, so each mutation is an edit or two there.

Prints one line per mutation with the tests that caught it; exits 1 if one survived.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMP = "src/sracomp/compensation"
PHYSICS, SUIT = "test_physics.py", "test_suit_sensing.py"
BOUNDED, MUJOCO = "test_bounded.py", "test_mujoco.py"
PINNED, DAMPERS = "test_frames_pinned.py", "test_body_dampers.py"
SIM = "src/sracomp/sim/mujoco_sim.py"
MUTATIONS: dict[str, tuple[str, list[tuple[str, str, str]]]] = {
    "lever arm": (
        PHYSICS,
        [
            (f"{COMP}/frames.py", "lin0 = v0[0] + (", "lin0 = v0[0] - ("),
            (f"{COMP}/frames.py", "lin1 = v0[1] + (", "lin1 = v0[1] - ("),
            (f"{COMP}/frames.py", "lin2 = v0[2] + (", "lin2 = v0[2] - ("),
        ],
    ),
    "omega_B": (
        PHYSICS,
        [
            (
                f"{COMP}/frames.py",
                "w_b[i] = r_b0[0, i] * w0[0] + r_b0[1, i] * w0[1] + r_b0[2, i] * w0[2]",
                "w_b[i] = -(r_b0[0, i] * w0[0] + r_b0[1, i] * w0[1] + r_b0[2, i] * w0[2])",
            ),
        ],
    ),
    "quaternion error order": (
        PHYSICS,
        [
            (
                f"{COMP}/frames.py",
                "qmul_conj(g.q_e0, fw.f_qe, fw.f_dq)",
                "qmul_conj(fw.f_qe, g.q_e0, fw.f_dq)",
            ),
            (
                f"{COMP}/frames.py",
                "qmul_conj(fw.f_des, fw.f_cur, fw.f_dq)",
                "qmul_conj(fw.f_cur, fw.f_des, fw.f_dq)",
            ),
        ],
    ),
    "velocity row": (
        SUIT,
        [
            (
                f"{COMP}/estimation.py",
                "shared_update(x, p, 1, zv, rv2)",
                "shared_update(x, p, 2, zv, rv2)",
            ),
            (
                f"{COMP}/estimation.py",
                "axis_update(x[j, a], pj, 1, zv[a], rv2)",
                "axis_update(x[j, a], pj, 2, zv[a], rv2)",
            ),
        ],
    ),
    "J_l inverse": (
        SUIT,
        [
            (
                "src/sracomp/spatial/kernels.py",
                "out[0] = x[0] - 0.5 * kx0 + c * kk0",
                "out[0] = x[0] + 0.5 * kx0 + c * kk0",
            ),
        ],
    ),
    "noise estimate": (
        SUIT,
        [
            (f"{COMP}/estimation.py", "(e_pos / 60.0 - st.var_pos)", "(e_pos / 20.0 - st.var_pos)"),
        ],
    ),
    "channel trapezoid": (
        SUIT,
        [
            (f"{COMP}/estimation.py", "e = d - 0.5 * (v[i] + st.ch_raw[i]) * dt",
             "e = d + 0.5 * (v[i] + st.ch_raw[i]) * dt"),
        ],
    ),
    "channel increment order": (
        SUIT,
        [
            (f"{COMP}/estimation.py", "qmul_conj(qh, st.q_raw, wk.tmp4)",
             "qmul_conj(st.q_raw, qh, wk.tmp4)"),
        ],
    ),
    "watchdog": (
        SUIT,
        [
            (
                "src/sracomp/sim/loop.py",
                "plant.hold(np.array(controller.brake()), min(t + period, t_next))",
                "plant.hold(cmd, min(t + period, t_next))",
            ),
        ],
    ),
    "arrival order": (
        SUIT,
        [
            ("src/sracomp/motion/sensor.py", "RECEIVE_GAP = 1e-4", "RECEIVE_GAP = 0.0"),
        ],
    ),
    "limit horizon": (
        SUIT,
        [
            (f"{COMP}/limits.py", "horizon = max(dt, hold)", "horizon = dt"),
        ],
    ),
    "saturation gain": (
        BOUNDED,
        [
            (
                f"{COMP}/solvers.py",
                "_position_level(task, k_p_sat if saturated or held else k_p, out, sw)",
                "_position_level(task, k_p, out, sw)",
            ),
        ],
    ),
    "saturation check": (
        BOUNDED,
        [
            (
                f"{COMP}/solvers.py",
                "saturated = _position_level(task, sw.jx, out, sw)",
                "saturated = not _position_level(task, sw.jx, out, sw)",
            ),
        ],
    ),
    "saturation hold": (
        BOUNDED,
        [
            (
                f"{COMP}/solvers.py",
                "_position_level(task, k_p_sat if saturated or held else k_p, out, sw)",
                "_position_level(task, k_p_sat if saturated else k_p, out, sw)",
            ),
        ],
    ),
    "base acceleration": (
        MUJOCO,
        [(SIM, "(zero if acc is None else acc)", "(zero if acc is None else -acc)")],
    ),
    "base angular frame": (
        MUJOCO,
        [
            (
                SIM,
                "zero if ang_acc is None else r_t @ ang_acc",
                "zero if ang_acc is None else ang_acc",
            )
        ],
    ),
    "drive feed-forward": (
        MUJOCO,
        [(SIM, "ctrl += self._mass[self._arm_block]", "ctrl -= self._mass[self._arm_block]")],
    ),
    "saturation box": (
        BOUNDED,
        [
            (
                f"{COMP}/solvers.py",
                "task.lower[k], task.upper[k] = sw.lo_pv[k], sw.hi_pv[k]",
                "task.lower[k], task.upper[k] = sw.lo_keep[k], sw.hi_keep[k]",
            )
        ],
    ),
    "d_eps frame": (
        PINNED,
        [
            (
                f"{COMP}/frames.py",
                "acc += r_b0[k, i] * (sign * fw.f_dq[1 + k])",
                "acc += r_b0[i, k] * (sign * fw.f_dq[1 + k])",
            )
        ],
    ),
    "mount transposed": (
        PINNED,
        [
            (
                f"{COMP}/controller.py",
                "self._geometry[0], mount.r_hb, mount.p_hb,",
                "self._geometry[0], mount.r_hb.T, mount.p_hb,",
            )
        ],
    ),
    "refined home frame": (
        PINNED,
        [
            (
                f"{COMP}/step.py",
                "g.r_i_h0[i, j] = wk.r_t[j, i]  # R_I^{H,t0} = R(q_mean)ᵀ",
                "g.r_i_h0[i, j] = wk.r_t[i, j]",
            )
        ],
    ),
    "release hysteresis": (
        PINNED,
        [
            (
                f"{COMP}/solvers.py",
                "if not chosen or sig[best] > margin * sig[current]:",
                "if not chosen or sig[best] <= margin * sig[current]:",
            )
        ],
    ),
    "sweep rows": (
        DAMPERS,
        [(f"{COMP}/keep_clear.py", "        groups[sweep] = sweep[0]\n", "        pass\n")],
    ),
    "outrun horizon": (
        DAMPERS,
        [(f"{COMP}/keep_clear.py", "judged = dist - pr.outrun_t * max(outrun, 0.0)",
          "judged = dist")],
    ),
    "outrun retreat sign": (
        DAMPERS,
        [(f"{COMP}/keep_clear.py", "outrun -= abs(gd.qc[r, j]) * lim[2, j]",
          "outrun += abs(gd.qc[r, j]) * lim[2, j]")],
    ),
    "sweep replaced": (
        DAMPERS,
        [(f"{COMP}/body_step.py", "replaces_table(body, keep_sweep=True)",
          "replaces_table(body)")],
    ),
}


def run(name: str, tests: str, edits: list[tuple[str, str, str]]) -> list[str]:
    """Failed test ids with the mutation applied."""
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "src"
        shutil.copytree(ROOT / "src", copy, ignore=shutil.ignore_patterns("__pycache__"))
        for rel, old, new in edits:
            path = Path(tmp) / rel
            text = path.read_text()
            if old not in text:
                raise SystemExit(f"{name}: {old!r} not found in {rel}: update this script")
            path.write_text(text.replace(old, new))
        env = dict(os.environ, PYTHONPATH=str(copy), NUMBA_CACHE_DIR=str(Path(tmp) / "nb"))
        out = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rf",
             str(ROOT / "tests" / tests)],
            cwd=ROOT, env=env, capture_output=True, text=True,
        )  # fmt: skip
    return [ln.split()[1] for ln in out.stdout.splitlines() if ln.startswith("FAILED")]


def main() -> int:
    survived = 0
    chosen = sys.argv[1:] or list(MUTATIONS)
    unknown = [n for n in chosen if n not in MUTATIONS]
    if unknown:
        raise SystemExit(f"unknown mutation(s) {unknown}; known: {', '.join(MUTATIONS)}")
    for name in chosen:
        tests, edits = MUTATIONS[name]
        failed = run(name, tests, edits)
        caught = ", ".join(f.split("::", 1)[1] for f in failed) or "nothing: SURVIVED"
        print(f"{name:24s} caught by {len(failed)} test(s): {caught}", flush=True)
        survived += not failed
    return 1 if survived else 0


if __name__ == "__main__":
    sys.exit(main())
