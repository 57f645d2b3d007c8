r"""Obstacle and self-collision rows as a mink limit: obstacles are one more limit of a RowQP.

:class:`CollisionLimit` wraps :class:`~sclerp_qp.ik.collision.ObstacleAvoidance`: at a
configuration it returns the rows ``n^T (J_a - J_b) dq <= k (d - c - s)`` of every robot-obstacle
and non-adjacent robot-robot pair closer than the margin (see :mod:`sclerp_qp.ik.collision`).

Why not mink's ``CollisionAvoidanceLimit``: on a pair both see apart (``d`` above the kept
distance), with ``gain``, ``minimum_distance_from_collisions = clearance + safety`` and
``collision_detection_distance = margin`` set alike, mink's row is the same row (on the Baxter
obstacle scene, the 13 such rows of a path past the ball agree to 1e-16;
``tests/ik/test_row_qp.py`` checks it). Ours differs where it matters to a planner:

- obstacles: ours compiles its own model with the primitives (``Sphere``, ``Box``, ``Capsule``)
  added; mink's limit sees only the configuration's model, which would have to be rebuilt (and
  the robot with it) for every set of obstacles;
- self-collision: robot geoms carry contype/conaffinity bits that exclude each other (MuJoCo's
  contacts ignore them), and mink drops every pair failing that check, so on these arms its
  limit has no self-collision pair at all (Baxter: 0); ours watches the non-adjacent links that
  do not touch at the home configuration (Baxter: 12 pairs);
- the 2 mm safety beyond the clearance (``SAFETY_MARGIN``) that a row's second-order error needs;
- inside the kept distance mink's bound is 0 (the gap may not shrink), ours ``k (d - c - s) <
  0`` (the gap must grow back), and an overlapping pair (``d < 0``) may not sink deeper;
- mink returns a row per pair (``h = inf`` when far), ours only the near ones;
- mink divides its bound by ``dt`` while its ``VelocityLimit`` multiplies by it; ours bounds the
  displacement of one solve and ignores ``dt`` (a row is one time unit, ``dt = 1``).
"""

from __future__ import annotations

from collections.abc import Sequence

import mink
import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
from ..robot.obstacles import Obstacle
from ..robot.robot import Robot
from .collision import ObstacleAvoidance


class CollisionLimit(mink.Limit):
    """:class:`~sclerp_qp.ik.collision.ObstacleAvoidance` as a ``mink.Limit``.

    Attributes:
        robot: The robot whose joints the rows move.
        avoidance: The clearance rows (its own model with the obstacles).
    """

    def __init__(self, robot: Robot, avoidance: ObstacleAvoidance) -> None:
        """Wrap ``avoidance``, built for ``robot``.

        Raises:
            InvalidInputError: If ``avoidance`` is not an ObstacleAvoidance of ``robot``'s joints.
        """
        if not isinstance(avoidance, ObstacleAvoidance):
            raise InvalidInputError(
                f"avoidance must be an ObstacleAvoidance, got {type(avoidance).__name__}"
            )
        if not isinstance(robot, Robot) or avoidance.joint_names != robot.names:
            raise InvalidInputError(
                f"avoidance was built for the joints {avoidance.joint_names}, not this robot's"
            )
        self.robot = robot
        self.avoidance = avoidance
        self._columns = np.asarray(robot.dof_adr, dtype=np.intp)

    @classmethod
    def around(
        cls, robot: Robot, obstacles: Sequence[Obstacle | str], **options: float | bool
    ) -> CollisionLimit:
        """Build the ObstacleAvoidance (``clearance``, ``gain``, ``margin``, ... as its options)."""
        return cls(robot, ObstacleAvoidance(robot, obstacles, **options))  # type: ignore[arg-type]

    def rows(self, q: NDArray, margin_scale: float = 1.0) -> tuple[NDArray, NDArray] | None:
        """The rows ``G dq <= h`` at the robot's ``q``, ``G`` on the robot's n dofs, or None."""
        return self.avoidance(q, margin_scale)

    def compute_qp_inequalities(
        self, configuration: mink.Configuration, dt: float
    ) -> mink.Constraint:
        """The rows at the configuration's robot joints, ``G`` (m, nv) of its model.

        Args:
            configuration: A configuration of ``robot.model``.
            dt: Ignored: the rows bound the displacement of one solve.
        """
        del dt
        model = self.robot.model
        if configuration.model.nq != model.nq or configuration.model.nv != model.nv:
            raise InvalidInputError(
                "the configuration is not of the robot's model "
                f"(nq {configuration.model.nq} vs {model.nq})"
            )
        rows = self.rows(configuration.data.qpos[self.robot.qpos_adr])
        if rows is None:
            return mink.Constraint()
        G_robot, h = rows
        G = np.zeros((len(h), model.nv))
        G[:, self._columns] = G_robot
        return mink.Constraint(G=G, h=h)
