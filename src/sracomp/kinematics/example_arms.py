"""Arms of the ``example-robot-data`` package (PyPI; URDFs and meshes, data only) with their
base and EE frames, for trying sracomp on other people's arms
(``benchmarks/experiments/arm_postures.py``, ``tests/test_posture.py``)::

    pip install example-robot-data
    URDF=$(python -c "from sracomp.kinematics.example_arms import urdf; print(urdf('ur5'))")
    sracomp simulate --robot "$URDF" --base-frame base_link --ee-frame tool0

The frames are the arms' mounting flange and tool flange as their descriptions name them
(example-robot-data 6.0.0).
"""

from __future__ import annotations

from pathlib import Path

#: name → (URDF under the package's ``robots`` folder, base frame, EE frame)
EXAMPLE_ROBOT_DATA_ARMS: dict[str, tuple[str, str, str]] = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "base_link", "tool0"),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0"),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "base_link", "tool0"),
    "z1": ("z1_description/urdf/z1.urdf", "link00", "link06"),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_base", "link7"),
    "jaco2": ("kinova_description/robots/kinova.urdf", "j2s6s200_link_base",
              "j2s6s200_end_effector"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_link0", "panda_link8"),
}  # fmt: skip


def robots_dir() -> Path | None:
    """The installed package's ``robots`` folder, or None when it is not installed."""
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return None
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return path if path.is_dir() else None


def urdf(name: str) -> Path:
    """The URDF of arm ``name`` (a key of :data:`EXAMPLE_ROBOT_DATA_ARMS`).

    Raises:
        FileNotFoundError: if example-robot-data is not installed.
    """
    base = robots_dir()
    if base is None:
        raise FileNotFoundError("example-robot-data is not installed (pip install "
                                "example-robot-data)")  # fmt: skip
    return base / EXAMPLE_ROBOT_DATA_ARMS[name][0]
