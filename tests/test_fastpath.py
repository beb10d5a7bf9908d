"""The compiled hot path agrees with the straightforward implementation (within 1e-12)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import random_q
from sracomp.compensation import fastpath
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount
from sracomp.motion.trajectory import TorsoSample
from sracomp.spatial import quat_angle, quat_multiply

pytestmark = pytest.mark.skipif(not fastpath.available(), reason="numba is not installed")


def pair(arm, config, mount=None):
    mount = mount or Mount.preset("right")
    fast = CompensationController(arm, mount, config)
    ref = CompensationController(arm, mount, config, compiled=False)
    assert fast._fast is not None and ref._fast is None
    return fast, ref


def drive(fast, ref, q0, samples, limits_tol=0.0):
    """Run both controllers on the same samples and joint trajectory; compare every step."""
    fast.reset(samples[0], q0)
    ref.reset(samples[0], q0)
    q = q0.copy()
    for s in samples[1:]:
        a = fast.step(s, q).copy()
        b = ref.step(s, q).copy()
        assert fast.status == ref.status, (fast.status, ref.status)
        # Both are backward stable: they may differ by rounding × the condition number of the
        # Jacobian × the solution before the clamp (which near a singularity is far larger than
        # the clamped command). Away from singularities that is the 1e-12 of the requirement.
        # A recursive filter carries its rounding from step to step: its pose agrees to 1e-12,
        # its velocity (a derivative of noisy samples) to 1e-10 (both checked); the solver sees
        # that as a task-space input of ~1e-11, which 1/σ_min turns into joint space.
        tol = 1e-12
        if not ref.status.halted:
            sv = np.linalg.svd(ref.arm.jacobian(q), compute_uv=False)
            tol = max(1e-12, 50 * np.finfo(float).eps * sv[0] / sv[-1])
            tol *= max(1.0, float(np.max(np.abs(ref.raw_command))))
            if ref.config.estimator in ("kalman", "imm"):
                work = fast._fast[5]
                assert np.abs(work[38, :3] - ref._now.p).max() < 1e-12  # the torso now (m)
                assert np.abs(work[39, :4] - ref._now.q).max() < 1e-12
                v_ref = ref._now.v
                if ref.config.predict:
                    v_ref = (ref._next.p - ref._now.p) / ref.config.dt
                dv = float(np.abs(work[0, :3] - v_ref).max())  # its velocity (m/s)
                assert dv < 1e-10
                tol += 1e-11 / sv[-1]
            assert np.all(np.abs(fast.raw_command - ref.raw_command) <= tol)
        assert np.all(np.abs(a - b) <= tol), (np.abs(a - b).max(), tol)
        assert np.allclose(fast.dp_e, ref.dp_e, rtol=0.0, atol=1e-12)
        assert np.allclose(fast.d_eps, ref.d_eps, rtol=0.0, atol=1e-12)
        if not ref.status.halted:
            assert abs(fast.sigma_min - ref.sigma_min) < 1e-12
        assert np.array_equal(fast.limiter.activation, ref.limiter.activation)
        q = q + b * ref.config.dt
    return q


def random_samples(rng, k, speed=0.05, bad=False, rotate=False, still=0, omega=False, spin=0.0):
    """Torso samples: ``still`` nearly still ones (1 mm / 0.1° jitter, for the home
    refinement), then a random walk in velocity; with ``rotate`` the orientation wanders, and
    turns at ``spin`` rad/s about a fixed axis; ``omega`` attaches an angular velocity."""
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    t = 0.0
    p = np.array([0.1, -0.2, 1.3])
    q = np.array([1.0, 0.0, 0.0, 0.0])
    out = [TorsoSample(t, p.copy(), q.copy(), np.zeros(3), np.zeros(3) if omega else None)]
    v = rng.normal(0, speed, 3)
    for i in range(k):
        dt = rng.uniform(0.005, 0.03)
        t += dt
        if i < still:
            jitter = q + rng.normal(0, 0.0009, 4)
            s = TorsoSample(t, p + rng.normal(0, 0.001, 3), jitter / np.linalg.norm(jitter))
            out.append(s)
            continue
        v += rng.normal(0, speed, 3)
        v *= 0.95
        p = p + v * dt
        if rotate:
            h = 0.5 * spin * dt
            q = quat_multiply(np.concatenate(([np.cos(h)], np.sin(h) * axis)), q)
            q = q + rng.normal(0, 0.002, 4)
            q /= np.linalg.norm(q)
        w = rng.normal(0, 0.1, 3) if omega else None
        s = TorsoSample(t, p.copy(), q.copy(), v.copy(), w)
        if bad and i % 23 == 5:
            s = TorsoSample(t, np.array([np.nan, 0.0, 1.3]), q.copy(), v.copy())
        if bad and i % 37 == 7:
            s = TorsoSample(t - dt, p.copy(), q.copy(), v.copy())  # time does not advance
        if bad and i % 41 == 9:
            s = TorsoSample(t, p + 1.0, q.copy(), v.copy())  # an implausible jump
        out.append(s)
    return out


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    method=st.sampled_from(["none", "nbm", "rjm"]),
    pinv=st.sampled_from(["svf", "dls", "mp"]),
    clamp=st.sampled_from(["recover", "paper"]),
    feedback=st.booleans(),
    release=st.sampled_from(["x", "y", "z"]),
    estimator=st.sampled_from(["fd", "sample", "kalman", "imm"]),
    slow=st.booleans(),
    rotation=st.booleans(),
    predict=st.booleans(),
    refine=st.booleans(),
)
def test_compiled_matches_reference(
    seed,
    method,
    pinv,
    clamp,
    feedback,
    release,
    estimator,
    slow,
    rotation,
    predict,
    refine,
    gen3lite,
):
    rng = np.random.default_rng(seed)
    arm = gen3lite.with_limits(velocity=0.1) if slow else gen3lite
    config = ControllerConfig(
        solver=method,
        pinv=pinv,
        clamp=clamp,
        position_feedback=feedback,
        rjm_release=release,
        estimator=estimator,
        k_p=(3.0, 5.0, 7.0),
        rotation=rotation,
        predict=predict,
        latency=0.03,
        home_refine=refine,
    )
    fast, ref = pair(arm, config)
    samples = random_samples(rng, 150, bad=True, rotate=True, still=40 if refine else 0)
    drive(fast, ref, random_q(arm, rng), samples)
    assert np.allclose(fast.home.p_h0, ref.home.p_h0, rtol=0.0, atol=1e-12)
    assert np.allclose(fast.home.r_i_h0, ref.home.r_i_h0, rtol=0.0, atol=1e-12)


def test_compiled_matches_reference_for_ours(gen3lite, panda, rng):
    """The configuration of the ``ours`` method: IMM, rotation, prediction, home refinement,
    with large torso rotations (the IMM and Kalman filters re-reference past 1 rad)."""
    from sracomp.evaluation.latency import method_config

    for arm in (gen3lite, panda):
        for estimator in ("imm", "kalman"):
            config = dataclasses.replace(method_config("ours"), estimator=estimator)
            fast, ref = pair(arm, config)
            samples = random_samples(rng, 400, rotate=True, still=60, omega=True, spin=0.5)
            assert quat_angle(samples[-1].q) > 1.0  # the filters re-reference on the way
            drive(fast, ref, random_q(arm, rng), samples)


def test_compiled_matches_reference_on_a_redundant_arm(panda, rng):
    for method in ("nbm", "rjm"):
        fast, ref = pair(panda, ControllerConfig(solver=method))
        drive(fast, ref, random_q(panda, rng), random_samples(rng, 300))


def test_compiled_matches_reference_near_limits_and_singularities(gen3lite, rng):
    # 0.02 rad from straight up, where J1, J4 and J6 align: σ_min ~ 1e-3, SVF at work
    # (exactly singular, the SVD's right singular vectors of a zero σ are arbitrary, and so is
    # SVF there; closer still, agreement degrades with the condition number, as it must)
    q0 = 0.02 * rng.uniform(-1.0, 1.0, 6)
    for method in ("nbm", "rjm"):
        fast, ref = pair(gen3lite, ControllerConfig(solver=method))
        drive(fast, ref, q0, random_samples(rng, 200, speed=0.2))
        q_lim = gen3lite.limits.upper - 1e-4
        fast, ref = pair(gen3lite, ControllerConfig(solver=method, clamp="paper"))
        drive(fast, ref, np.clip(q_lim, -2.6, 2.6), random_samples(rng, 200, speed=0.2))


def test_compiled_matches_reference_with_a_non_root_base(tmp_path, gen3lite, rng):
    from test_kinematics import _wrapped_urdf

    arm = ArmModel(
        _wrapped_urdf(tmp_path, "0.3 -0.2 1.1", "0.4 -0.3 1.2"), "base_link", "tool_frame"
    )
    assert not arm.base_is_root
    mount = Mount.preset("left", rpy=(0.1, -0.2, 0.3))
    fast, ref = pair(arm, ControllerConfig(solver="rjm"), mount)
    drive(fast, ref, random_q(arm, rng), random_samples(rng, 200))


def test_configurations_outside_the_compiled_path_use_the_reference(gen3lite):
    mount = Mount.preset("right")
    for config in (ControllerConfig(solver="hqp"), ControllerConfig(rjm_release="auto")):
        assert CompensationController(gen3lite, mount, config)._fast is None


@pytest.mark.parametrize("name", ["fd", "sample", "kalman", "imm"])
def test_compiled_estimator_matches_the_reference(name, rng):
    """The estimators on the compiled kernels (used by hqp and pink) agree within 1e-12."""
    from sracomp.compensation.estimation import CompiledEstimator, TorsoState, make_estimator

    fast = make_estimator(name, compiled=True)
    ref = make_estimator(name)
    assert isinstance(fast, CompiledEstimator) and not isinstance(ref, CompiledEstimator)
    samples = random_samples(rng, 500, rotate=True, still=50, omega=True, spin=0.5)
    fast.reset(samples[0])
    ref.reset(samples[0])
    a, b = TorsoState(), TorsoState()
    for s in samples[1:]:
        assert fast.update(s) == ref.update(s)
        for h in (0.0, 0.03, 0.03 + 1 / 60):
            fast.predict(h, a)
            ref.predict(h, b)
            for x, y in ((a.p, b.p), (a.q, b.q), (a.v, b.v), (a.w, b.w)):
                assert np.abs(x - y).max() < 1e-12, (h, x, y)
    assert not fast.update(samples[-1]) and not ref.update(samples[-1])  # time must advance
