"""Each controller option, code and status bit is declared once: the kernels' record, their
integer constants and the checks follow the declarations (read here from the kernels' own
sources, not from a second list)."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from sracomp.compensation import codes, state
from sracomp.compensation import step as step_kernels
from sracomp.compensation.controller import CompensationController, ControllerConfig, StepStatus
from sracomp.compensation.estimation import KalmanTuning
from sracomp.compensation.filtering import PseudoInverse
from sracomp.errors import ConfigError

COMPENSATION = Path(step_kernels.__file__).parent


def _kernel_reads() -> set[str]:
    """Every parameter field the kernels read: ``pr.<name>`` in the compensation sources."""
    names: set[str] = set()
    for src in COMPENSATION.glob("*.py"):
        names |= set(re.findall(r"\bpr\.([a-z_0-9]+)", src.read_text()))
    return names


def test_every_field_the_kernels_read_is_in_the_generated_record():
    fields = {f[0] for f in state.PARAM_FIELDS}
    reads = _kernel_reads()
    assert reads, "no kernel reads found: the pattern no longer matches the sources"
    assert reads <= fields, f"read but not declared: {sorted(reads - fields)}"


def test_the_record_is_filled_from_the_declarations():
    config = ControllerConfig(
        solver="bounded", k_p=(1.0, 2.0, 3.0), k_p_saturated=1.5, rjm_release="auto",
        clamp="paper", pinv="dls", estimator="imm", home_refine_tolerance_deg=3.0,
        kf_process_pos=0.2, imm_stay=0.95, plausibility_horizon=0.25,
    )  # fmt: skip
    rec = state.params_of(config, base_is_root=True, needs_target=False)[0]
    # the codes are the names' positions in their tuples, and the kernels branch on them
    assert rec.solver == codes.SOLVER_BOUNDED == 4
    assert rec.pinv == codes.PINV_DLS == 1
    assert rec.estimator == codes.EST_IMM == 4
    assert rec.clamp == 1 and rec.auto_release == 1 and rec.base_is_root == 1
    np.testing.assert_array_equal(rec.k_p, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(rec.k_p_sat, [1.0, 1.5, 1.5])  # min(K_P, K_P saturated)
    assert rec.ref_rot == pytest.approx(math.radians(3.0))
    assert (rec.q_pos, rec.stay, rec.horizon) == (0.2, 0.95, 0.25)


def test_hqp_and_pink_share_the_outside_code_and_every_solver_has_one():
    assert set(codes.SOLVER_CODES) == set(codes.SOLVERS)
    assert codes.SOLVER_CODES["hqp"] == codes.SOLVER_CODES["pink"] == codes.SOLVER_OUTSIDE


def test_the_kernels_status_integers_are_the_python_flags():
    # every upper-case integer of the step module that names a flag has the flag's value
    shared = [n for n in StepStatus.__members__ if n != "OK" and hasattr(step_kernels, n)]
    assert len(shared) >= 8
    for name in shared:
        assert getattr(step_kernels, name) == StepStatus[name].value, name


def test_a_refused_sample_reports_the_kernel_bits_as_flags(setup):
    ctl = CompensationController(setup.arm, setup.mount, ControllerConfig())
    from sracomp.motion.trajectory import TorsoSample

    ctl.reset(TorsoSample(0.0, np.zeros(3), np.array([1.0, 0, 0, 0])), setup.q0)
    ctl.step(TorsoSample(1 / 60, np.array([np.nan, 0, 0]), np.array([1.0, 0, 0, 0])), setup.q0)
    assert ctl.status & StepStatus.INVALID_INPUT
    ctl.step(TorsoSample(2 / 60, np.array([1.0, 0, 0]), np.array([1.0, 0, 0, 0])), setup.q0)
    assert ctl.status & StepStatus.REJECTED_JUMP  # 1 m in 17 ms: implausible


@pytest.mark.parametrize(
    ("key", "value", "text"),
    [
        ("k_p", -1.0, "k_p must be a finite number >= 0"),
        ("k_o", math.nan, "k_o must be a finite number >= 0"),
        ("k_p", (1.0, -2.0, 1.0), "k_p must be"),
        ("dt", 0.0, "dt must be a finite number > 0"),
        ("imm_stay", 1.0, "imm_stay must be a finite number > 0.5 and < 1"),
        ("imm_static_walk", math.inf, "imm_static_walk must be"),
        ("sigma0", -0.1, "sigma0 must be"),
        ("kf_meas_pos", 0.0, "kf_meas_pos must be"),
        ("pink_position_cost", math.inf, "pink_position_cost must be"),
        ("estimator", "ekf", "estimator must be one of fd, sample, suit, kalman, imm"),
    ],
)
def test_every_option_is_range_checked_at_construction(key, value, text):
    with pytest.raises(ConfigError, match=re.escape(text)):
        ControllerConfig(**{key: value})


def test_an_infinite_saturated_gain_is_allowed_as_declared():
    assert ControllerConfig(k_p_saturated=math.inf).k_p_saturated == math.inf


def test_the_tuning_and_the_pseudo_inverse_take_the_controllers_defaults_and_checks():
    defaults = ControllerConfig()
    assert KalmanTuning().options() == {
        k: getattr(defaults, k) for k in KalmanTuning().options()
    }
    assert KalmanTuning.of(ControllerConfig(kf_meas_vel=0.5)).meas_vel == 0.5
    with pytest.raises(ConfigError, match="imm_stay"):
        KalmanTuning(stay=1.5)
    pinv = PseudoInverse()
    assert (pinv.method, pinv.sigma0, pinv.nu, pinv.damping) == (
        defaults.pinv, defaults.sigma0, defaults.nu, defaults.damping)  # fmt: skip
    with pytest.raises(ConfigError, match="damping"):
        PseudoInverse(damping=-1.0)
    with pytest.raises(ConfigError, match="shape factor"):
        PseudoInverse(sigma0=0.5, nu=10.0)


def test_every_option_has_a_unit_or_none_and_a_help_line():
    for f in dataclasses.fields(ControllerConfig):
        assert f.metadata["help"], f.name
        assert "unit" in f.metadata, f.name
