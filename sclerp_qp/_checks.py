"""Input validation shared by every module: shapes, finiteness and rigidity.

Each check returns a clean float array (a copy) or raises an :class:`InvalidInputError` subclass
whose message names the argument and the problem.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidInputError, InvalidTransformError

RIGID_TOLERANCE = 1e-6
"""Largest deviation of R^T R from I (and of det R from 1) accepted as rigid."""


def _is_real(x: object) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _finite(x: object) -> float | None:
    """``x`` as a finite float, or None for anything else (an int too large for a float too)."""
    if not _is_real(x):
        return None
    try:
        value = float(x)  # type: ignore[arg-type]
    except OverflowError:
        return None
    return value if math.isfinite(value) else None


def shown(x: object) -> str:
    """``x`` for a message: NumPy scalars as the Python number they hold, long texts cut."""
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, int) and not isinstance(x, bool) and abs(x) >= 10**15:
        return f"an integer of {len(str(abs(x)))} digits"
    text = repr(x)
    return text if len(text) <= 60 else text[:57] + "..."


def check_real(x: object, name: str) -> float:
    """``x`` as a finite float; bools, strings, complex numbers and integers too large for a
    float are refused.

    Raises:
        InvalidInputError: Naming ``name`` and what it got.
    """
    value = _finite(x)
    if value is None:
        raise InvalidInputError(f"{name} must be a finite real number, got {shown(x)}")
    return value


def check_positive(x: object, name: str, unit: str = "") -> float:
    """``x`` as a finite float > 0 (see :func:`check_real`)."""
    value = _finite(x)
    if value is None or value <= 0.0:
        raise InvalidInputError(f"{name} must be a positive number{unit}, got {shown(x)}")
    return value


def check_fraction(x: object, name: str, what: str = "", smallest: float = 0.0) -> float:
    """``x`` as a finite float in (0, 1] (see :func:`check_real`), e.g. a share of a limit, and
    at least ``smallest``; ``what`` says of what, in the message."""
    value = _finite(x)
    if value is None or not (0.0 < value <= 1.0 and value >= smallest):
        valid = "(0, 1]" if smallest <= 0.0 else f"[{smallest:g}, 1]"
        raise InvalidInputError(f"{name} must be in {valid}{what}, got {shown(x)}")
    return value


def check_int(x: object, name: str, minimum: int = 0, maximum: int | None = None) -> int:
    """``x`` as an int in ``[minimum, maximum]``; floats (even 2.0) and bools are refused.

    A ``maximum`` bounds the work or memory an argument asks for; the message names it.
    """
    whole = isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))
    if not whole or x < minimum or (maximum is not None and x > maximum):  # type: ignore[operator]
        valid = f">= {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
        raise InvalidInputError(f"{name} must be an integer {valid}, got {shown(x)}")
    return int(x)  # type: ignore[arg-type]


def check_bool(x: object, name: str) -> bool:
    """``x`` if it is a bool (``"no"`` or 0 are refused rather than read as truthy)."""
    if not isinstance(x, (bool, np.bool_)):
        raise InvalidInputError(f"{name} must be True or False, got {shown(x)}")
    return bool(x)


def as_array(x: ArrayLike, name: str, shape: tuple[int | None, ...] | None = None) -> NDArray:
    """Convert ``x`` to a finite float array, optionally checking its shape.

    Only real numbers are taken: bools, complex numbers and strings (even numeric ones) are
    refused rather than converted.

    Args:
        x: The input.
        name: The argument's name, used in error messages.
        shape: Expected shape; ``None`` entries match any length.

    Raises:
        InvalidInputError: If ``x`` is not real numbers, has the wrong shape, or has NaN or inf.
    """
    try:
        raw = np.asarray(x)
        if raw.dtype.kind == "O" or not isinstance(x, np.ndarray):  # a list can mix in a bool
            entries = np.asarray(x, dtype=object)
            if not all(_is_real(e) for e in entries.flat):
                raise TypeError("not real numbers")
        if raw.dtype.kind not in "iufO":
            raise TypeError(f"dtype {raw.dtype}")
        a = np.array(raw, dtype=float)
    except OverflowError:
        raise InvalidInputError(
            f"{name} holds an integer too large for a float (beyond ±1.8e308)"
        ) from None
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"{name} must be numeric (real numbers), got {type(x).__name__} ({exc})"
        ) from exc
    if shape is not None:
        ok = a.ndim == len(shape) and all(
            s is None or s == d for s, d in zip(shape, a.shape, strict=False)
        )
        if not ok:
            want = "(" + ", ".join("k" if s is None else str(s) for s in shape) + ")"
            raise InvalidInputError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} contains NaN or inf")
    return a


def as_vector(x: ArrayLike, n: int, name: str) -> NDArray:
    """A finite float vector of length ``n``; a scalar is accepted when ``n == 1``."""
    a = np.atleast_1d(as_array(x, name))
    if a.shape != (n,):
        raise InvalidInputError(f"{name} must have {n} entries, got shape {a.shape}")
    return a


def as_transform(T: ArrayLike, name: str = "T") -> NDArray:
    """Check that ``T`` is a 4x4 rigid transform and return it as a float array.

    Raises:
        InvalidTransformError: If the shape, finiteness, rotation block or last row is wrong.
    """
    try:
        a = as_array(T, name, (4, 4))
    except InvalidInputError as exc:
        raise InvalidTransformError(str(exc)) from exc
    _check_rigid(a, name)
    return a


def as_transforms(T: ArrayLike, name: str = "T") -> NDArray:
    """Like :func:`as_transform` for a single (4, 4) or a batch (k, 4, 4) of transforms."""
    try:
        a = as_array(T, name)
    except InvalidInputError as exc:
        raise InvalidTransformError(str(exc)) from exc
    if a.shape[-2:] != (4, 4) or a.ndim not in (2, 3):
        raise InvalidTransformError(f"{name} must have shape (4, 4) or (k, 4, 4), got {a.shape}")
    batch = a.reshape(-1, 4, 4)
    R = batch[:, :3, :3]
    row = np.abs(batch[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) <= RIGID_TOLERANCE
    ortho = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max(axis=(1, 2)) <= RIGID_TOLERANCE
    bad = np.flatnonzero(~(row & ortho & (np.linalg.det(R) >= 0.0)))
    for i in bad[:1]:  # the same checks one at a time, for the first bad one's message
        _check_rigid(batch[i], name if a.ndim == 2 else f"{name}[{i}]")
    return a


def _check_rigid(T: NDArray, name: str) -> None:
    R = T[:3, :3]
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=RIGID_TOLERANCE, rtol=0.0):
        raise InvalidTransformError(f"{name} last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    ortho = np.abs(R.T @ R - np.eye(3)).max()
    if ortho > RIGID_TOLERANCE:
        raise InvalidTransformError(
            f"{name} rotation block is not orthonormal (max |R^T R - I| = {ortho:.3g})"
        )
    det = np.linalg.det(R)
    if det < 0.0:
        raise InvalidTransformError(f"{name} rotation block has det {det:.3g}; a rotation has +1")
