"""sracomp: keep a supernumerary robotic arm's end-effector still while its wearer moves.

Core (pure maths, no I/O): :mod:`sracomp.kinematics` (arm model, mount, working posture),
:mod:`sracomp.compensation` (frames, pseudo-inverses, solvers, joint clamping, controller),
:mod:`sracomp.motion` (torso trajectories, presets, sensor model), :mod:`sracomp.sim`
(kinematic simulator, condition sets), :mod:`sracomp.evaluation` (indices, experiments,
comparison). Adapters: :mod:`sracomp.io` (files), :mod:`sracomp.cli`.

Conventions: SI units (m, rad, s); quaternions ``(w, x, y, z)``; Σ_I world (Z up), Σ_H torso,
Σ_B arm base, Σ_E end-effector.
"""

__version__ = "0.1.0"
