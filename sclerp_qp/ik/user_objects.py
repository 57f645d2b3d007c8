"""The user's mink tasks and limits, checked against the robot's model before a plan starts.

A ``mink.Task`` or ``mink.Limit`` is built on one MuJoCo model and evaluated on a
``mink.Configuration`` of it. Given another model's object, mink either fails deep inside a
solve (``TypeError``, ``InvalidFrame``, ``TargetNotSet``) or, worse, quietly applies it to the
wrong joints (a Panda ``ConfigurationLimit`` bounds Baxter's joints by the Panda's ranges). So
before any row is solved, each object is checked here:

- an object that keeps its model (``ConfigurationLimit``, ``CollisionAvoidanceLimit``,
  ``ComTask``...) must keep one of the robot's kind: the same ``nq``, ``nv``, joint and body
  names (a copy of the model, as a worker process unpickles, is the same model);
- a task that keeps only the model's sizes (``PostureTask``: ``nq``, ``k``) must have the robot's;
- a frame task's frame must exist in the robot's model (listing the frames of its type);
- every object is evaluated once at the robot's home configuration: a task without a target,
  or any other failure, is reported naming the object (``tasks[0] (PostureTask)``), and what it
  returns must have the model's sizes.

mink's ``VelocityLimit`` keeps neither its model nor its joint names (only dof indices and
speeds), so one built on another arm with as many dofs cannot be told from the robot's own; its
size is checked.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mink
import mujoco
from mink.constants import FRAME_TO_COUNT_ATTR, FRAME_TO_ENUM

from ..errors import InvalidInputError, UnknownChoiceError

Evaluate = Callable[[object], object]
"""Evaluates one task (its objective) or limit (its rows) on the robot's configuration,
checking the sizes of what it returns."""


def check_user_objects(
    model: mujoco.MjModel,
    tasks: Sequence[mink.Task],
    limits: Sequence[mink.Limit],
    objective: Evaluate,
    rows: Evaluate,
) -> None:
    """Refuse a task or limit that does not belong to ``model`` (module docstring).

    Args:
        model: The robot's model.
        tasks: The user's tasks.
        limits: The user's limits.
        objective: Evaluates a task's objective on a configuration of ``model``.
        rows: Evaluates a limit's rows on it.

    Raises:
        InvalidInputError: Naming the object (``tasks[i]``/``limits[i]`` and its class) and what
            is wrong: another model, another size, no target, or mink's own error.
        UnknownChoiceError: A frame task's frame that ``model`` does not have (lists its frames).
    """
    for kind, items, evaluate in (("tasks", tasks, objective), ("limits", limits, rows)):
        for i, item in enumerate(items):
            where = f"{kind}[{i}] ({type(item).__name__})"
            _check_model(model, item, where)
            _check_frames(model, item, where)
            _evaluate(evaluate, item, where)


def model_signature(model: mujoco.MjModel) -> tuple:
    """What makes two models the same for a task or limit: sizes, joint and body names."""
    joints = tuple(model.joint(j).name for j in range(model.njnt))
    bodies = tuple(model.body(b).name for b in range(model.nbody))
    return model.nq, model.nv, joints, bodies


def _describe(model: mujoco.MjModel) -> str:
    joints = [model.joint(j).name for j in range(model.njnt)]
    shown = ", ".join(joints[:4]) + (", ..." if len(joints) > 4 else "")
    return f"nq = {model.nq}, joints {shown}"


def _check_model(model: mujoco.MjModel, item: object, where: str) -> None:
    own = getattr(item, "model", None)
    if isinstance(own, mujoco.MjModel) and own is not model:
        if model_signature(own) != model_signature(model):
            raise InvalidInputError(
                f"{where} was built on another model ({_describe(own)}) than the robot's "
                f"({_describe(model)}): build it on robot.model"
            )
    sizes = (("nq", model.nq), ("k", model.nv)) if isinstance(item, mink.PostureTask) else ()
    for name, expected in sizes:
        got = getattr(item, name, expected)
        if got != expected:
            raise InvalidInputError(
                f"{where} was built on a model with {name} = {got}, the robot's has {expected} "
                f"({_describe(model)}): build it on robot.model"
            )


def _check_frames(model: mujoco.MjModel, item: object, where: str) -> None:
    for name_attr, type_attr in (("frame_name", "frame_type"), ("root_name", "root_type")):
        name, kind = getattr(item, name_attr, None), getattr(item, type_attr, None)
        if not isinstance(name, str) or kind not in FRAME_TO_ENUM:
            continue
        if mujoco.mj_name2id(model, FRAME_TO_ENUM[kind], name) < 0:
            count = getattr(model, FRAME_TO_COUNT_ATTR[kind])
            names = [n for n in (getattr(model, kind)(k).name for k in range(count)) if n]
            raise UnknownChoiceError(f"{kind} of {where}", name, names)


def _evaluate(evaluate: Evaluate, item: object, where: str) -> None:
    try:
        evaluate(item)
    except mink.exceptions.TargetNotSet:
        raise InvalidInputError(
            f"{where} has no target: call its set_target(...) before planning"
        ) from None
    except InvalidInputError as exc:
        raise InvalidInputError(f"{where}: {exc}") from None
    except (mink.MinkError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise InvalidInputError(
            f"{where} cannot be evaluated on the robot's model ({type(exc).__name__}: {exc}); "
            "build it on robot.model"
        ) from None
