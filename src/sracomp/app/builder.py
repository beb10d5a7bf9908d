"""The live controller and loop settings from what a user gives: one builder for
``sracomp run`` and the ROS node, so both check and build the same way."""

from __future__ import annotations

import dataclasses
import math

from sracomp.app.loop import LiveConfig
from sracomp.compensation.controller import CompensationController, ControllerConfig
from sracomp.compensation.methods import get_method, method_config
from sracomp.errors import ConfigError
from sracomp.kinematics.arm import ArmModel
from sracomp.kinematics.mount import Mount


def build_live_controller(
    arm: ArmModel,
    mount: Mount,
    method: str,
    rate: float,
    base: ControllerConfig | None = None,
    pinned: frozenset[str] = frozenset(),
    *,
    still_time: float,
    timeout: float,
    rehome_after: float,
) -> tuple[CompensationController, LiveConfig]:
    """The controller of ``method`` at the stream's ``rate`` (Hz; the control period is one
    sample) and the live loop's settings (s). ``base`` and ``pinned``: a config file's
    ``[controller]`` options and the keys it set (they win over the method's defaults).

    Raises:
        ConfigError / UnknownNameError: an unknown method, the oracle (it needs the true torso
            motion), a rate that is not a finite number > 0, bad loop times — each naming the
            user's option.
    """
    spec = get_method(method)
    if spec.oracle:
        raise ConfigError("the oracle needs the true torso motion; it cannot run live")
    if not (math.isfinite(rate) and rate > 0.0):
        raise ConfigError(f"--rate must be a finite number of Hz > 0, got {rate:g}")
    for name, value in (("--still-time", still_time), ("--timeout", timeout)):
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(f"{name} must be a finite number of seconds > 0, got {value:g}")
    if not (math.isfinite(rehome_after) and rehome_after >= timeout):
        raise ConfigError(f"--rehome-after must be >= --timeout ({timeout:g} s)")
    config = method_config(base or ControllerConfig(), spec, dt=1.0 / rate, pinned=pinned)
    # a command stays in force until the watchdog's timeout: the position limits must hold that long
    config = dataclasses.replace(config, limit_hold=max(config.limit_hold, timeout))
    live = LiveConfig(
        still_time=still_time, timeout=timeout, rehome_after=rehome_after, keepalive=1.0 / rate
    )
    return CompensationController(arm, mount, config), live
