"""The whole-path optimiser: the joint path whose every row stays nearest the screw, all at once.

The row-by-row tracker commits to one row at a time; where the joint limits block the screw, the
repairs it falls back on leave the screw far more than they must. This package optimises all rows
of a path together:

- :mod:`.problem`: what a path must do (:class:`PathProblem`), the result
  (:class:`OptimizedPath`) and the optimiser's options (:class:`OptimizerOptions`);
- :mod:`.starts`: the initial paths (on the tracker's rows, joint lines, a soft screw beside a
  posture); :mod:`.branch_graph`: a start on the IK branch nearest the screw;
- :mod:`.tau`: each row's screw parameter; :mod:`.terms`: the waypoints' errors, linearised;
- :mod:`.sqp`: one candidate's sequential QP; :mod:`.qp_backends`: its QP solvers;
- :mod:`.finish`: the goal polished, steps densified, extra rows verified;
- :mod:`.optimize`: the driver (:func:`optimize_path`) and the position pass
  (:func:`tighten_position`).
"""

from .optimize import POSITION_PASS_SLACK, POSITION_PASS_WEIGHT, optimize_path, tighten_position
from .problem import SOLVERS, OptimizedPath, OptimizerOptions, PathProblem, path_problem
from .starts import initial_paths

__all__ = [
    "POSITION_PASS_SLACK",
    "POSITION_PASS_WEIGHT",
    "SOLVERS",
    "OptimizedPath",
    "OptimizerOptions",
    "PathProblem",
    "initial_paths",
    "optimize_path",
    "path_problem",
    "tighten_position",
]
