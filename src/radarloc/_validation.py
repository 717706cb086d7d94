"""Boundary checks shared by every public function (private module).

Each helper raises :class:`radarloc.errors.ValidationError` with a message that names the
argument, shows what was received and says what was expected.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from .errors import ValidationError

__all__ = [
    "as_float",
    "as_int",
    "is_int",
    "quiet_fp",
    "as_positions",
    "broadcast",
    "broadcast_shape",
    "check_positive",
    "frozen",
    "cached_call",
]


def _describe(value: object) -> str:
    arr = np.asarray(value) if not isinstance(value, np.ndarray) else value
    if arr.size <= 6:
        return repr(value) if not isinstance(value, np.ndarray) else np.array2string(arr)
    return f"array of shape {arr.shape}"


def as_float(
    name: str,
    value: object,
    *,
    nonnegative: bool = False,
    positive: bool = False,
    allow_nan: bool = False,
    allow_inf: bool = False,
    ndim: int | None = None,
) -> np.ndarray:
    """Convert ``value`` to a float64 array and check it.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    value : array_like
        Real numbers.
    nonnegative, positive : bool
        Require ``value >= 0`` or ``value > 0`` (NaN entries are judged by ``allow_nan``).
    allow_nan : bool
        Accept NaN entries.
    allow_inf : bool
        Accept ``+inf`` entries (an uncertainty without bound); ``-inf`` is never accepted.
    ndim : int, optional
        Required number of dimensions.

    Returns
    -------
    numpy.ndarray
        A float64 array (a copy only where conversion needs one).

    Raises
    ------
    ValidationError
        On complex, non-numeric or non-finite input, or a violated bound.
    """
    try:
        arr = np.asarray(value)
    except Exception as exc:  # ragged sequences and the like
        raise ValidationError(f"{name} must be an array of real numbers; got {value!r}") from exc
    if arr.dtype == object or arr.dtype.kind not in "iuf":
        if arr.dtype.kind == "b":
            raise ValidationError(f"{name} must be real numbers, got booleans ({_describe(value)})")
        if arr.dtype.kind == "c":
            raise ValidationError(
                f"{name} must be real, got complex values {_describe(value)}; "
                "pass magnitudes or real parts explicitly"
            )
        raise ValidationError(
            f"{name} must be an array of real numbers, got dtype {arr.dtype} ({_describe(value)})"
        )
    arr = arr.astype(np.float64, copy=False)
    if ndim is not None and arr.ndim != ndim:
        raise ValidationError(f"{name} must have {ndim} dimension(s), got shape {arr.shape}")
    # fast paths, the same decisions as the general one below (most calls check a few
    # finite numbers, and a frame of the pipeline makes ~60 of them)
    if arr.size == 1:
        v = arr.item()
        if math.isfinite(v):
            if positive and not v > 0:
                raise ValidationError(f"{name} must be > 0, got {_describe(value)}")
            if nonnegative and not v >= 0:
                raise ValidationError(f"{name} must be >= 0, got {_describe(value)}")
            return arr
    elif arr.size <= 32:  # a few numbers: Python's floats beat two ufuncs and reductions
        vals = arr.ravel().tolist()
        if all(map(math.isfinite, vals)):
            low = min(vals) if vals else 1.0
            if positive and not low > 0:
                raise ValidationError(f"{name} must be > 0, got {_describe(value)}")
            if nonnegative and not low >= 0:
                raise ValidationError(f"{name} must be >= 0, got {_describe(value)}")
            return arr
    elif np.isfinite(arr).all():
        if positive and (arr <= 0).any():
            raise ValidationError(f"{name} must be > 0, got {_describe(value)}")
        if nonnegative and (arr < 0).any():
            raise ValidationError(f"{name} must be >= 0, got {_describe(value)}")
        return arr
    return _check_values(name, value, arr, nonnegative, positive, allow_nan, allow_inf)


def _check_values(
    name: str, value: object, arr: np.ndarray, nonnegative: bool, positive: bool,
    allow_nan: bool, allow_inf: bool = False,
) -> np.ndarray:
    """:func:`as_float`'s checks of a float64 array in general (NaN and infinities too)."""
    nan = np.isnan(arr)
    if (np.isneginf(arr) if allow_inf else np.isinf(arr)).any():
        what = "finite or +inf" if allow_inf else "finite"
        raise ValidationError(f"{name} must be {what}, got {_describe(value)}")
    if nan.any() and not allow_nan:
        raise ValidationError(f"{name} must not contain NaN, got {_describe(value)}")
    ok = arr[~nan]
    if positive and (ok <= 0).any():
        raise ValidationError(f"{name} must be > 0, got {_describe(value)}")
    if nonnegative and (ok < 0).any():
        raise ValidationError(f"{name} must be >= 0, got {_describe(value)}")
    return arr


def as_positions(name: str, value: object, *, dims: Sequence[int] = (2, 3)) -> np.ndarray:
    """Convert ``value`` to an array of points, coordinates on the last axis.

    Raises
    ------
    ValidationError
        If the last axis is not one of ``dims`` or the values are not finite reals.
    """
    arr = as_float(name, value)
    if arr.ndim == 0 or arr.shape[-1] not in dims:
        expected = " or ".join(str(d) for d in dims)
        raise ValidationError(
            f"{name} must have {expected} coordinates on its last axis, got shape {arr.shape}"
        )
    return arr


def is_int(value: object) -> bool:
    """True for Python or numpy integers (not bool)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def as_int(name: str, value: object, minimum: int = 1) -> int:
    """An integer option ``>= minimum``, or a ValidationError naming it."""
    if not is_int(value) or value < minimum:
        raise ValidationError(f"{name}={value!r} must be an integer >= {minimum}")
    return int(value)


def check_positive(name: str, value: float) -> float:
    """Return ``value`` as a float after checking it is finite and > 0."""
    arr = as_float(name, value, positive=True)
    if arr.ndim != 0:
        raise ValidationError(f"{name} must be a scalar, got shape {arr.shape}")
    return float(arr)


def broadcast(**arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Broadcast named arrays against each other, naming them if the shapes clash."""
    values = tuple(arrays.values())
    if all(isinstance(v, np.ndarray) for v in values) and len({v.shape for v in values}) <= 1:
        return values  # what np.broadcast_arrays returns for equal shapes, without its cost
    try:
        return tuple(np.broadcast_arrays(*values))
    except ValueError as exc:
        shapes = ", ".join(f"{k} {np.shape(v)}" for k, v in arrays.items())
        raise ValidationError(f"batch shapes do not broadcast: {shapes}") from exc


def broadcast_shape(**arrays: np.ndarray) -> tuple[int, ...]:
    """The common batch shape of named arrays, naming them if the shapes clash."""
    try:
        return np.broadcast_shapes(*(np.shape(v) for v in arrays.values()))
    except ValueError as exc:
        shapes = ", ".join(f"{k} {np.shape(v)}" for k, v in arrays.items())
        raise ValidationError(f"batch shapes do not broadcast: {shapes}") from exc


def frozen(arr: object, dtype: object = None) -> np.ndarray:
    """Return a read-only copy of ``arr`` (for result objects)."""
    out = np.array(arr, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


def quiet_fp(fn):
    """Run ``fn`` with numpy's floating-point warnings off.

    For functions whose non-finite intermediate values (extreme inputs overflowing) end up
    flagged invalid or NaN in the result, so a warning from deep inside numpy adds nothing.
    """

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return fn(*args, **kwargs)

    return wrapper



def cached_call(fn, *args):
    """``fn(*args)`` through its ``functools.lru_cache``, uncached if an argument is not hashable.

    (A window given as a list, say.)
    """
    try:
        return fn(*args)
    except TypeError:
        return fn.__wrapped__(*args)
