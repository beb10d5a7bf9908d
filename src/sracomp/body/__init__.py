"""The wearer's body and the arm's shape as capsules, and the clearance between them (pure
maths: :mod:`~sracomp.body.model`, :mod:`~sracomp.body.arm_shape`,
:mod:`~sracomp.body.clearance`)."""
