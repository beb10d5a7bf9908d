"""The controller's named choices and status bits, declared once for Python and the kernels.

Each choice is a tuple of names; its kernel code is the name's position in the tuple
(:func:`codes_of`), so a new name cannot be given a code by hand that disagrees with the branch
that reads it. The kernels (numba) read module-level integers as compile-time constants: the
``*_CODE`` and status integers below are derived from the names here, never typed twice.
"""

from __future__ import annotations

from enum import IntFlag


def codes_of(names: tuple[str, ...]) -> dict[str, int]:
    """``{name: code}``: a name's kernel code is its position in ``names``."""
    return {name: code for code, name in enumerate(names)}


#: Solvers by kernel code: none, NBM and RJM (Section III-C), 3 = solved outside the step
#: (HQP and Pink), 4 = the bounded two-level least squares. HQP and Pink share code 3.
SOLVER_KINDS = ("none", "nbm", "rjm", "outside", "bounded")
SOLVERS = ("none", "nbm", "rjm", "bounded", "hqp", "pink")
SOLVED_OUTSIDE = ("hqp", "pink")
SOLVER_CODES = {
    name: codes_of(SOLVER_KINDS)["outside" if name in SOLVED_OUTSIDE else name]
    for name in SOLVERS
}
SOLVER_NONE, SOLVER_NBM, SOLVER_RJM, SOLVER_OUTSIDE, SOLVER_BOUNDED = range(len(SOLVER_KINDS))

#: Pseudo-inverses (Section IV-C): singular value filtering, damped least squares, Moore–Penrose.
PINV_METHODS = ("svf", "dls", "mp")
PINV_CODES = codes_of(PINV_METHODS)
PINV_SVF, PINV_DLS, PINV_MP = (PINV_CODES[m] for m in PINV_METHODS)

#: Torso motion estimators (see :mod:`sracomp.compensation.estimation`): codes up to
#: ``suit`` take the samples directly, ``kalman`` and ``imm`` filter them.
ESTIMATORS = ("fd", "sample", "suit", "kalman", "imm")
ESTIMATOR_CODES = codes_of(ESTIMATORS)
EST_FD, EST_SAMPLE, EST_SUIT, EST_KALMAN, EST_IMM = (ESTIMATOR_CODES[e] for e in ESTIMATORS)

#: Joint clamping (Section IV-D): ``recover`` (default) or the paper's freezing activation.
CLAMP_MODES = ("recover", "paper")
CLAMP_CODES = codes_of(CLAMP_MODES)

#: The orientation axes RJM may release (``auto`` chooses one, see the solvers).
AXES = ("x", "y", "z")


class StepStatus(IntFlag):
    """What shaped the last command (several may hold at once; ``OK`` when none). The kernels
    set the same bits: :data:`STATUS_BITS`."""

    OK = 0
    NEAR_SINGULARITY = 1
    VELOCITY_LIMITED = 2
    AT_JOINT_LIMIT = 4
    JOINT_FROZEN = 8
    INVALID_INPUT = 16
    REJECTED_JUMP = 32
    NOT_HOMED = 64
    ACCELERATION_LIMITED = 128
    REHOME_REQUIRED = 256
    VELOCITY_CONTRADICTED = 512  # with REJECTED_JUMP: the suit's velocity contradicts its poses
    CLEARANCE_HELD = 1024  # the wearer's clearance changed the command (keep_clear)
    BODY_NEAR = 2048  # a link the joints move is closer to the wearer than body_safety_distance

    @classmethod
    def of(cls, bits: int) -> StepStatus:
        """The status with these bits (cached: the hot path calls it every step)."""
        status = _STATUS_CACHE.get(bits)
        if status is None:
            status = _STATUS_CACHE[bits] = cls(bits)
        return status

    def __str__(self) -> str:
        """The flags' names, ``A|B`` (``OK`` for none): Python 3.11's IntFlag prints the
        number."""
        return self.name or "OK"

    @property
    def halted(self) -> bool:
        """True when the input was refused: the command is a controlled stop (zero at once
        without acceleration limits), not compensation."""
        forced = (
            StepStatus.INVALID_INPUT
            | StepStatus.REJECTED_JUMP
            | StepStatus.NOT_HOMED
            | StepStatus.REHOME_REQUIRED
        )
        return bool(self & forced)


_STATUS_CACHE: dict[int, StepStatus] = {}
#: The status bits as plain integers ``{name: bit}`` (what the kernels compile in).
STATUS_BITS = {flag.name: int(flag.value) for flag in StepStatus if flag.value}
#: The statuses of a sample the step refused (its command is a controlled stop).
REFUSED_INPUT = StepStatus.INVALID_INPUT | StepStatus.REJECTED_JUMP | StepStatus.REHOME_REQUIRED
