"""The options of a plan, validated: what the user passed, nothing the planner derives."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import mink

from .._checks import check_bool, check_int, check_positive, check_real, shown
from ..errors import InvalidInputError, UnknownChoiceError
from ..geometry.screw import get_schedule
from ..ik.collision import MAX_SAFETY_MARGIN, SAFETY_MARGIN
from ..ik.solvers import check_solver
from ..ik.weights import QpWeights
from ..robot.obstacles import check_obstacles
from .path.problem import OptimizerOptions
from .result import Repair

DEFAULT_REPAIRS: tuple[str, ...] = ("null_space", "damped", "blend", "path", "joint_space")
"""The repairs tried, in order, when the limits block the screw (see :mod:`.repairs`)."""

MIN_TOLERANCE = 1e-10
"""The smallest ``position_tolerance`` (m) and ``orientation_tolerance`` (rad): an arm's pose is
computed to about 1e-15 (rounding over a metre-sized chain) and its IK converges to ~1e-13, so
a tolerance near that is met by chance, after seconds of escalated search (1e-12), or never
(1e-300: "unreachable" with the final error at 1e-16)."""

MAX_IK_SAMPLES = 1000
"""The most ``ik_samples``: the goal IK escalates to about ten times as many starts before it
calls a goal unreachable (1000 samples: ~10 000 starts, about a minute on a Baxter goal out of
reach)."""

MAX_CLEARANCE = 1000.0
"""The largest ``clearance`` (m): distances between geoms are measured up to 1 km (the cap of
``mj_geomDistance`` in :mod:`sclerp_qp.ik.collision`), so a larger clearance could not be
checked. (A scene allows less: a clearance the start's own links or obstacles are closer than
ends the plan ``blocked`` or ``stuck``, a status, not an error.)"""

MAX_ITERATIONS = 100_000
"""The most ``max_iterations``: ``pinv`` keeps a row per iteration, so a budget far beyond what a
plan needs is memory taken for rows that go nowhere."""


class Progress(NamedTuple):
    """How far a plan has got, passed to the ``progress`` callback of
    :func:`~sclerp_qp.plan` and :func:`~sclerp_qp.plan_sequence`.

    Attributes:
        stage: What is running, e.g. ``"goal 2/3"`` or ``"goal 2/3: screw"``.
        fraction: The share of the whole call done, in [0, 1]; it may go back when a repair
            tracks the screw again.
    """

    stage: str
    fraction: float


ProgressCallback = Callable[[Progress], object]
"""``progress(Progress(stage, fraction))``: the ``progress`` argument of a plan."""


def check_progress(progress: object) -> None:
    """Refuse a ``progress`` that is neither None nor callable, before any planning.

    Raises:
        InvalidInputError: Naming what it got.
    """
    if progress is not None and not callable(progress):
        raise InvalidInputError(
            f"progress must be None or a callable taking a Progress, got {shown(progress)}"
        )


@dataclass(frozen=True)
class PlanOptions:
    """Options of :func:`~sclerp_qp.plan`, with defaults a user can trust.

    Attributes:
        position_tolerance: The goal is reached within this position error (m), at least
            :data:`MIN_TOLERANCE`.
        orientation_tolerance: And within this orientation error (rad), at least
            :data:`MIN_TOLERANCE`.
        max_step: The most any joint may move between two rows (rad or m). The robot's velocity
            limits scale it per joint: joint i moves at most ``max_step * v_i / max(v)``.
        solver: The qpsolvers backend of the ``qp`` method (``"daqp"``, ``"osqp"``, ...).
        max_iterations: The iteration budget (``pinv``: rows; ``qp``: QP solves per tracking
            attempt, each row attempt at least one, and 4x that over the whole plan); a plan that
            runs out ends with status ``max_iterations``. At most :data:`MAX_ITERATIONS`.
        schedule: The tau schedule of ``pinv``: ``"seed"`` or ``"kinlib"``.
        beta: The step gain of ``pinv`` (the seed: 1).
        repair: Whether ``qp`` may repair a path the limits block.
        repairs: Which repairs ``qp`` tries, in order (names of :class:`Repair` members).
        path_optimizer: The options of the ``path`` repair's whole-path optimiser
            (:class:`~sclerp_qp.OptimizerOptions`): fewer candidates (``prescreen``, ``keep``) or
            iterations plan a repaired move faster and, on some cases, farther from the screw.
        ik_samples: Random starts of the multi-start IK the repairs use (escalated before a goal
            is called unreachable), 0 to :data:`MAX_IK_SAMPLES`.
        seed: Seed of the random starts, for reproducible plans.
        weights: The QP weights.
        tasks: Extra ``mink.Task`` objects added to the objective of every ``qp`` row (built on
            ``robot.model``).
        limits: Extra ``mink.Limit`` objects added to the hard constraints of every ``qp`` row,
            with ``dt = 1``: a row is one time unit.
        obstacles: :class:`~sclerp_qp.Sphere`, ``Box``, ``Capsule`` primitives (base frame, metres)
            and names of static geoms of the robot's model (``"scene"`` for all of them); ``qp``
            keeps every robot geom ``clearance`` from each (and non-adjacent links from each
            other), and the result reports the clearance of every method's path.
        clearance: The distance (m) to keep from the obstacles, 0 to :data:`MAX_CLEARANCE`.
        time_budget: None, or the seconds a ``qp`` plan (each goal of
            :func:`~sclerp_qp.plan_sequence`) may take before its path repair stops: the repair
            then returns the best path found so far (never worse than the row repairs', which are
            kept where they are closer to the screw), the diagnosis of the deviation is skipped,
            and the message says so.
        safety_margin: The distance (m) the ``qp`` rows keep beyond ``clearance``, in [0, 0.05]
            (:data:`~sclerp_qp.ik.collision.MAX_SAFETY_MARGIN`): a row moves each joint by up to
            ``max_step``, and the linearised distance of a clearance row misses second-order
            terms of about this size.
            A pair already closer than ``clearance + safety_margin`` may not come closer, so a
            path that must bring two geoms a little nearer (a few tenths of a millimetre on a
            short move) is blocked by it; a smaller margin lets it through, and every row is still
            checked against ``clearance`` itself by ``mj_geomDistance``. Messages show it.
        max_deviation: None (default), or ``(metres, radians)``: the largest position and
            orientation deviation of any row from the screw the user accepts, at least the
            tolerances. A reached path beyond it is not a success: its status is
            ``deviation_exceeded``, ``q`` is the closest path found, and the message gives its
            deviation beside the bound (and what the limits force, where that is shown).
    """

    position_tolerance: float = 1e-4
    orientation_tolerance: float = 1e-3
    max_step: float = 0.1
    solver: str = "daqp"
    max_iterations: int = 10_000
    schedule: str = "seed"
    beta: float = 1.0
    repair: bool = True
    repairs: tuple[str, ...] = DEFAULT_REPAIRS
    path_optimizer: OptimizerOptions = field(default_factory=OptimizerOptions)
    ik_samples: int = 12
    seed: int = 0
    weights: QpWeights = field(default_factory=QpWeights)
    tasks: Sequence[mink.Task] = ()
    limits: Sequence[mink.Limit] = ()
    obstacles: tuple = ()
    clearance: float = 0.01
    time_budget: float | None = None
    safety_margin: float = SAFETY_MARGIN
    max_deviation: tuple[float, float] | None = None

    def validated(self) -> PlanOptions:
        """Return self after checking every field; raise naming the first bad one."""
        for name in ("position_tolerance", "orientation_tolerance", "max_step", "beta"):
            check_positive(getattr(self, name), name)
        for name, unit in (("position_tolerance", "m"), ("orientation_tolerance", "rad")):
            if getattr(self, name) < MIN_TOLERANCE:
                raise InvalidInputError(
                    f"{name} must be at least {MIN_TOLERANCE:g} {unit}, got "
                    f"{getattr(self, name):.3g}: floats do not resolve an arm's pose finer"
                )
        check_int(self.max_iterations, "max_iterations", minimum=1, maximum=MAX_ITERATIONS)
        check_int(self.ik_samples, "ik_samples", minimum=0, maximum=MAX_IK_SAMPLES)
        check_int(self.seed, "seed", minimum=0)
        check_bool(self.repair, "repair")
        if not isinstance(self.path_optimizer, OptimizerOptions):
            raise InvalidInputError(
                "path_optimizer must be a sclerp_qp.OptimizerOptions, got "
                f"{type(self.path_optimizer).__name__}"
            )
        if not isinstance(self.weights, QpWeights):
            raise InvalidInputError(
                f"weights must be a sclerp_qp.QpWeights, got {type(self.weights).__name__}"
            )
        for name in ("solver", "schedule"):
            if not isinstance(getattr(self, name), str):
                raise InvalidInputError(
                    f"{name} must be a name (str), got {shown(getattr(self, name))}"
                )
        check_solver(self.solver)
        get_schedule(self.schedule)
        if not (0.0 <= check_real(self.clearance, "clearance") <= MAX_CLEARANCE):
            raise InvalidInputError(
                f"clearance must be in [0, {MAX_CLEARANCE:g}] (m), got {shown(self.clearance)}"
            )
        margin = check_real(self.safety_margin, "safety_margin")
        if not 0.0 <= margin <= MAX_SAFETY_MARGIN:
            raise InvalidInputError(
                f"safety_margin must be in [0, {MAX_SAFETY_MARGIN}] (m), got {self.safety_margin!r}"
            )
        self._check_max_deviation()
        check_obstacles(self.obstacles)
        if self.time_budget is not None:
            check_positive(self.time_budget, "time_budget")
        names = [r.value for r in Repair if r is not Repair.NONE]
        if isinstance(self.repairs, str) or not isinstance(self.repairs, (tuple, list)):
            raise InvalidInputError(
                f"repairs must be a tuple of repair names ({', '.join(names)}), got "
                f"{shown(self.repairs)}"
            )
        for name in self.repairs:
            if not isinstance(name, str) or name not in names:
                raise UnknownChoiceError("repair", name, names)
        kinds = (("tasks", self.tasks, mink.Task), ("limits", self.limits, mink.Limit))
        for kind, items, base in kinds:
            if not isinstance(items, (list, tuple)) or not all(isinstance(x, base) for x in items):
                raise InvalidInputError(
                    f"{kind} must be a sequence of mink.{base.__name__} objects, got {shown(items)}"
                )
        return self

    def _check_max_deviation(self) -> None:
        """``max_deviation`` is None or (metres, radians), each at least its tolerance."""
        bound = self.max_deviation
        if bound is None:
            return
        if not isinstance(bound, (tuple, list)) or len(bound) != 2:
            raise InvalidInputError(
                f"max_deviation must be None or (metres, radians), got {bound!r}"
            )
        for value, unit, tolerance in zip(
            bound,
            ("m", "rad"),
            (
                ("position_tolerance", self.position_tolerance),
                ("orientation_tolerance", self.orientation_tolerance),
            ),
            strict=True,
        ):
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or math.isnan(value):
                raise InvalidInputError(
                    f"max_deviation must be None or (metres, radians), got {bound!r}"
                )
            if value < tolerance[1]:
                raise InvalidInputError(
                    f"max_deviation {value!r} {unit} is below {tolerance[0]} = {tolerance[1]!r}: "
                    "unrepaired rows lie on the screw only within the tolerances"
                )
