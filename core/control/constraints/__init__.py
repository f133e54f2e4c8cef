"""Vector-field-inequality constraints of thesis §4.2, one small class each (the way mink's
``limits`` and pink's ``barriers`` are laid out).

Every constraint writes its rows of ``lower <= W qdot <= upper`` into buffers handed to it by the QP
(:meth:`Constraint.write`), so that a control step allocates nothing. It computes them over the
end-effector twist [v; w] (:meth:`Constraint.rows`: a row G with W = G J, J the 6x6 end-effector
Jacobian), so that the controller turns the rows of all constraints into joint space in one product.
An inequality of the thesis's form ``W qdot <= w`` has ``lower = -inf``; an equality has
``lower = upper``. The constraint keeps the signed distances it guards from its last evaluation
(``values``, named by ``labels``; positive means safe) for traces and the viewer, and its geometry
(``geometry``) for drawing.

Joint position and velocity limits are bounds on qdot itself (:class:`JointPositionLimits`,
:class:`JointVelocityLimits`); the QP intersects them into one box (:class:`JointBox`).

All point Jacobians are those of the end-effector position p: ``J_p`` (3x6) with dp/dt = J_p qdot,
except the held-object guard's, which is that of the held object's centre (:class:`HeldObjectGuard`).

| module | constraints | thesis |
| --- | --- | --- |
| :mod:`~core.control.constraints.base` | ``Constraint``, ``TwistRows``, ``BoxLimit``, ``INF`` | eq. 4.1 |
| :mod:`~core.control.constraints.planes` | ``PlaneKeepOut``, ``pyramid_planes`` | eq. 4.8, §5.4 |
| :mod:`~core.control.constraints.cylinders` | ``ObjectCylinders``, ``HeldObjectGuard``, ``RobotAxisCylinder`` | eqs. 4.9–4.12, §7.2 |
| :mod:`~core.control.constraints.lines` | ``CentreLine``, ``ApproachCone`` | eqs. 4.13–4.19 |
| :mod:`~core.control.constraints.cones` | ``PointCone`` | eqs. 4.20–4.23 |
| :mod:`~core.control.constraints.joints` | ``JointPositionLimits``, ``JointVelocityLimits``, ``JointBox`` | Table 6.2 |
"""

from core.control.constraints.base import INF, BoxLimit, Constraint, TwistRows
from core.control.constraints.cones import PointCone
from core.control.constraints.cylinders import (
    HeldObjectGuard,
    ObjectCylinders,
    RobotAxisCylinder,
)
from core.control.constraints.joints import (
    JointBox,
    JointPositionLimits,
    JointVelocityLimits,
)
from core.control.constraints.lines import ApproachCone, CentreLine
from core.control.constraints.planes import PlaneKeepOut, pyramid_planes

__all__ = [
    "INF", "ApproachCone", "BoxLimit", "CentreLine", "Constraint", "HeldObjectGuard", "JointBox",
    "JointPositionLimits", "JointVelocityLimits", "ObjectCylinders", "PlaneKeepOut", "PointCone",
    "RobotAxisCylinder", "TwistRows", "pyramid_planes",
]
