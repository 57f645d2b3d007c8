"""Differential IK: the row QP, the multi-start IK inside the limits, the collision rows.

- :mod:`~sclerp_qp.ik.row_qp`: :class:`RowQP`, the row QP built from mink's tasks and limits
  (user tasks and limits welcome); :mod:`~sclerp_qp.ik.fast_row` its hand-assembled default
  objective, the same numbers as mink's tasks.
- :mod:`~sclerp_qp.ik.weights` (:class:`QpWeights`), :mod:`~sclerp_qp.ik.solvers` (DAQP called
  directly, other qpsolvers backends).
- :mod:`~sclerp_qp.ik.pose_loop`: the one loop that drives ``q`` to a pose (row QP after row QP).
- :mod:`~sclerp_qp.ik.multistart`: goal configurations inside the limits.
- :mod:`~sclerp_qp.ik.batch_ik`: many IK problems at once inside the limits (damped least
  squares on the product of exponentials), for the screw's reach.
- :mod:`~sclerp_qp.ik.collision`: obstacle and self-collision rows;
  :mod:`~sclerp_qp.ik.collision_limit` the same rows as a ``mink.Limit``.
"""
