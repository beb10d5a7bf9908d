"""A true mount that differs from the configured one (``[conditions] mount_error``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sracomp.errors import ConfigError
from sracomp.evaluation.experiments import run_experiment
from sracomp.kinematics.mount import Mount
from sracomp.motion.presets import make_trajectory
from sracomp.sim.conditions import Conditions, get_conditions
from sracomp.spatial import quat_from_rotvec, quat_to_matrix

IDEAL = get_conditions("ideal")


def test_perturbed_mount_is_shift_then_rotation_in_the_torso_frame():
    m = Mount.preset("right", rpy=(0.0, 0.2, 0.0))
    e = np.array([0.01, -0.02, 0.03, 0.05, 0.0, -0.04])
    t = m.perturbed(e)
    assert t.p_hb == pytest.approx(m.p_hb + e[:3])
    # R_B^H ← exp([r]×) R_B^H: a vector fixed in Σ_B turns by r in Σ_H
    assert t.r_hb == pytest.approx(quat_to_matrix(quat_from_rotvec(e[3:])) @ m.r_hb)
    assert m.perturbed(np.zeros(6)).p_hb == pytest.approx(m.p_hb)


def test_mount_error_validation():
    with pytest.raises(ConfigError, match="mount_error"):
        Conditions(mount_error=(0.0, 0.0, float("nan"), 0.0, 0.0, 0.0))


def _rms(setup, preset, method, error, **cond):
    c = dataclasses.replace(IDEAL, mount_error=tuple(map(float, error)), **cond)
    return run_experiment(setup, method, make_trajectory(preset), c, seed=0).run


def test_a_shift_does_not_matter_for_pure_translation_but_does_for_rotation(setup):
    """Closed form: under a pure torso translation the base moves with it whatever the lever
    arm p_HB, so a mount *shift* changes nothing (P1 or full model); under a torso rotation ω
    the base velocity ω × p_HB changes by ω × Δp, so the same shift costs millimetres."""
    base = _rms(setup, "ud", "ours", (0, 0, 0, 0, 0, 0))
    shifted = _rms(setup, "ud", "ours", (0.02, 0.02, 0.02, 0, 0, 0))
    assert shifted.rms_pos == pytest.approx(base.rms_pos, abs=1e-9)
    base = _rms(setup, "twist", "ours", (0, 0, 0, 0, 0, 0))
    shifted = _rms(setup, "twist", "ours", (0.02, 0.02, 0.02, 0, 0, 0))
    assert shifted.rms_pos > base.rms_pos + 0.001


def test_a_rotated_mount_turns_the_compensation(setup):
    """Under a pure translation a rotation error θ of the mount leaves a residual of about
    2 sin(θ/2) × the base displacement (the commanded motion is rotated by θ): for 5° on the
    15 cm squat of ``ud`` that is ≥ 5 mm, against ~0 with the right mount."""
    base = _rms(setup, "ud", "ours", (0, 0, 0, 0, 0, 0))
    rotated = _rms(setup, "ud", "ours", (0, 0, 0, 5.0, 0, 0))
    assert base.rms_pos < 0.001 and rotated.rms_pos > 0.002


def test_errors_are_measured_from_where_the_ee_really_was(setup):
    """The homing target uses the true mount: before the torso moves, the EE error is zero
    even with a large mount error (ideal sensor; rjm, which does not refine its home)."""
    c = dataclasses.replace(IDEAL, mount_error=(0.02, 0.0, 0.0, 5.0, 5.0, 0.0))
    rec = run_experiment(setup, "rjm", make_trajectory("ud"), c, seed=0)
    r = rec.result
    still = (r.t > r.t_home) & (r.t < 1.0)
    err = np.linalg.norm(r.ee_p[still] - r.home_ee_p, axis=1)
    assert np.max(err) < 1e-6
