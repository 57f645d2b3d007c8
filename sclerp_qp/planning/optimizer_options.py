"""The whole-path optimiser's options, validated: how hard :func:`optimize_path` works.

:func:`~sclerp_qp.planning.path_optimizer.optimize_path` takes them directly; the planner's path
repair takes ``PlanOptions.path_optimizer``. Fewer candidates (``prescreen``, ``keep``) or
iterations make a repaired plan faster and, on some cases, farther from the screw.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._checks import check_bool, check_int, check_positive, check_real
from ..errors import InvalidInputError

SOLVERS = ("auto", "piqp", "osqp")
"""The optimiser's QP backends: ``"auto"`` is PIQP when it is installed, else OSQP."""


@dataclass(frozen=True)
class OptimizerOptions:
    """Knobs of the whole-path optimiser; the defaults are what was measured.

    Attributes:
        waypoints: The fewest rows K of a refined path (more when a candidate's joint travel needs
            them at 70% of the step bound).
        coarsening: Screening uses ``K / coarsening`` waypoints and ``coarsening`` times the step.
        prescreen: How many candidates, those with the smallest largest error as given, are
            screened.
        screen_iterations: SQP iterations of each candidate at the coarse resolution.
        keep: How many of the best screened candidates are refined.
        iterations: SQP iterations of a refined candidate.
        trust_region: The initial trust-region radius on each joint (rad or m); tau gets half.
        mean_weight: Weight of the mean squared row error beside the largest one (the weight of
            ``|W e_k|^2`` is ``mean_weight / (K s)``, s the current largest error).
        smooth_weight: Weight of the squared second differences of the rows, times ``s``
            (m/rad^2 per metre of error), so that it stays small beside the deviation.
        goal_weight: Weight of the last row's squared pose error, over ``s``; the polish of
            :func:`optimize_path` closes what is left.
        stall: A candidate's SQP stops once two iterations have lowered its largest error by
            less than this fraction of it (0: run every iteration).
        solver: The QP backend, one of :data:`SOLVERS`: ``"auto"`` (PIQP if installed, else
            OSQP), ``"piqp"`` (OSQP if PIQP is missing or fails on a candidate) or ``"osqp"``.
        position_pass: The path repair's second pass where its path leaves the screw in position
            (:func:`~sclerp_qp.planning.path_optimizer.tighten_position`): nearer in position at
            about the same combined deviation, for 25 to 50% more time on those cases (measured).
    """

    waypoints: int = 100
    coarsening: int = 4
    prescreen: int = 6
    screen_iterations: int = 6
    keep: int = 2
    iterations: int = 15
    trust_region: float = 0.3
    mean_weight: float = 0.3
    smooth_weight: float = 0.1
    goal_weight: float = 100.0
    stall: float = 0.005
    solver: str = "auto"
    position_pass: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.solver, str) or self.solver not in SOLVERS:
            raise InvalidInputError(f"solver must be one of {SOLVERS}, got {self.solver!r}")
        for name in ("waypoints", "coarsening", "prescreen", "keep"):
            check_int(getattr(self, name), name, minimum=1)
        check_bool(self.position_pass, "position_pass")
        for name in ("screen_iterations", "iterations"):
            check_int(getattr(self, name), name, minimum=0)
        if check_real(self.stall, "stall") < 0.0:
            raise InvalidInputError(f"stall must be a number >= 0, got {self.stall!r}")
        for name in ("trust_region", "mean_weight", "smooth_weight", "goal_weight"):
            check_positive(getattr(self, name), name)
