"""The repairs of a path the limits block, one class a repair (see :mod:`.base`).

A new repair is one new class with a ``kind`` and a ``run`` method, registered in
:data:`REPAIRS`; ``PlanOptions.repairs`` chooses and orders them by name, and :func:`select`
(:mod:`.select`) is the one policy that chooses among their candidates.
"""

from __future__ import annotations

from types import MappingProxyType

from ..result import Repair
from .base import Candidate, RepairProblem, RepairStrategy
from .blend import BlendRepair
from .damped import DampedRepair
from .joint_space import JointSpaceRepair
from .null_space import NullSpaceRepair
from .path import PathRepair
from .select import Selection, select

REPAIRS: MappingProxyType[str, RepairStrategy] = MappingProxyType(
    {
        r.kind.value: r
        for r in (
            NullSpaceRepair(),
            DampedRepair(),
            BlendRepair(),
            PathRepair(),
            JointSpaceRepair(),
        )
    }
)
"""Every repair by name."""

__all__ = [
    "REPAIRS",
    "Candidate",
    "Repair",
    "RepairProblem",
    "RepairStrategy",
    "Selection",
    "select",
]
