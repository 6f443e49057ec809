"""Input checks shared by every module: they raise GraspInputError naming the value."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_grasp.errors import GraspInputError

#: Largest coordinate [m] accepted for a position, a centre of mass or a query point, and the
#: range of object sizes [m]: inside these every length, product and norm the package forms
#: stays far from float64 overflow and underflow; outside, GraspInputError.
MAX_COORDINATE = 1e12
MIN_SIZE, MAX_SIZE = 1e-9, 1e9
#: Largest friction coefficient mu, torsional friction gamma [m] and wrench entry [N, N m].
MAX_FRICTION, MAX_TORSIONAL_FRICTION, MAX_WRENCH = 1e6, MAX_SIZE, 1e100
#: The mass [kg] of an object to grasp: 1 mg to 1 t (the strongest hand here squeezes 200 N per
#: finger; 1 t is 50x what it could lift at mu = 1). Outside, GraspInputError.
MIN_MASS, MAX_MASS = 1e-6, 1e3


def _refuse_bool(value, name: str) -> None:
    """A bool is not a number (``mass=True`` must not become 1 kg)."""
    if isinstance(value, bool | np.bool_) or (
        isinstance(value, np.ndarray) and value.dtype == np.bool_
    ):
        raise GraspInputError(f"{name} must be a number, got {value!r}")


def as_finite_array(value, name: str, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a float ndarray, checking finiteness and (optionally) its shape.

    ``None`` in ``shape`` matches any length along that axis. Booleans are refused.
    """
    _refuse_bool(value, name)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise GraspInputError(f"{name} must be numeric, got {value!r}") from exc
    if shape is not None:
        if array.ndim != len(shape) or any(
            want is not None and have != want for have, want in zip(array.shape, shape)
        ):
            want_text = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise GraspInputError(
                f"{name} must have shape {want_text}, got shape {array.shape}: {value!r}"
            )
    if not np.all(np.isfinite(array)):
        raise GraspInputError(f"{name} must be finite, got {value!r}")
    return array


def as_nonnegative_float(value, name: str) -> float:
    """Return ``value`` as a finite float >= 0."""
    number = float(as_finite_array(value, name, shape=()))
    if number < 0.0:
        raise GraspInputError(f"{name} must be >= 0, got {number!r}")
    return number


_FLOAT64 = np.dtype(np.float64)


def as_wrench(value, name: str = "external_wrench") -> np.ndarray:
    """A wrench [force; torque] as a finite float 6-vector with entries at most
    :data:`MAX_WRENCH` in magnitude (fast path: a float64 ndarray of shape (6,) is returned
    as is)."""
    if type(value) is np.ndarray and value.dtype is _FLOAT64 and value.shape == (6,):
        if sum(map(abs, value.tolist())) <= MAX_WRENCH:  # nan/inf fail the comparison
            return value
    wrench = as_finite_array(value, name, (6,))
    if float(np.abs(wrench).max()) > MAX_WRENCH:
        raise GraspInputError(
            f"{name} entries must be at most {MAX_WRENCH:g} in magnitude, got {value!r}"
        )
    return wrench


def as_bounded_float(value, name: str, upper: float) -> float:
    """Return ``value`` as a finite float in [0, upper]."""
    number = as_nonnegative_float(value, name)
    if number > upper:
        raise GraspInputError(f"{name} must be at most {upper:g}, got {number!r}")
    return number


def as_mass(value, name: str = "mass") -> float:
    """A mass [kg] in [:data:`MIN_MASS`, :data:`MAX_MASS`]."""
    number = float(as_finite_array(value, name, shape=()))
    if not MIN_MASS <= number <= MAX_MASS:
        raise GraspInputError(
            f"{name} must be between {MIN_MASS:g} and {MAX_MASS:g} kg, got {value!r}"
        )
    return number


def as_friction(value, name: str = "friction", positive: bool = True) -> float:
    """A friction coefficient mu in (0, :data:`MAX_FRICTION`] (``positive=False``: [0, ...]):
    the one limit of the grasp model, the objects and the configs."""
    number = as_bounded_float(value, name, MAX_FRICTION)
    if positive and number == 0.0:
        raise GraspInputError(f"{name} must be > 0, got {value!r}")
    return number


def as_positive_float(value, name: str) -> float:
    """Return ``value`` as a finite float > 0."""
    number = float(as_finite_array(value, name, shape=()))
    if number <= 0.0:
        raise GraspInputError(f"{name} must be > 0, got {value!r}")
    return number


def as_unit_vector(value, name: str) -> np.ndarray:
    """Return a finite 3-vector normalised to unit length (zero length is an error).

    Divided by its largest component first, so that tiny (1e-300) and huge (1e300) vectors
    normalise to full precision instead of under- or overflowing when squared.
    """
    vector = as_finite_array(value, name, shape=(3,))
    scale = float(np.abs(vector).max())
    if scale == 0.0:
        raise GraspInputError(f"{name} must have non-zero length, got {value!r}")
    vector = vector / scale
    return vector / float(np.linalg.norm(vector))


def as_point(value, name: str, shape: tuple[int | None, ...] = (3,)) -> np.ndarray:
    """A finite array of coordinates [m], each at most :data:`MAX_COORDINATE` in magnitude."""
    array = as_finite_array(value, name, shape)
    if array.size and float(np.abs(array).max()) > MAX_COORDINATE:
        raise GraspInputError(
            f"{name} must have coordinates of at most {MAX_COORDINATE:g} m in magnitude, "
            f"got {value!r}"
        )
    return array


def choose(value: str, name: str, options) -> str:
    """Return ``value`` if it is one of ``options`` (case-sensitive)."""
    if not isinstance(value, str) or value not in options:
        raise GraspInputError(f"unknown {name} {value!r}; expected one of {sorted(options)}")
    return value


#: How far from orthonormal a rotation may be [max |R^T R - I|] before it is refused.
ROTATION_TOLERANCE = 1e-6


def check_rigid_transform(pose: np.ndarray, name: str) -> np.ndarray:
    """``pose`` (4 x 4, finite) if it is a rigid transform: rotation block orthonormal with
    determinant +1 within :data:`ROTATION_TOLERANCE`, last row [0, 0, 0, 1]."""
    R = pose[:3, :3]
    error = float(np.abs(R.T @ R - np.eye(3)).max())
    if error > ROTATION_TOLERANCE or np.linalg.det(R) < 0.0:
        raise GraspInputError(
            f"{name} is not a rigid transform: its rotation block is off orthonormal by "
            f"{error:.2e} (tolerance {ROTATION_TOLERANCE:g}) or has determinant "
            f"{np.linalg.det(R):.6f}"
        )
    if np.abs(pose[3] - np.array([0.0, 0.0, 0.0, 1.0])).max() > ROTATION_TOLERANCE:
        raise GraspInputError(f"{name}'s last row must be [0, 0, 0, 1], got {pose[3].tolist()}")
    return pose


#: Longest path or URL accepted [characters] (Linux's PATH_MAX).
MAX_PATH_LENGTH = 4096


def short(text, limit: int = 80) -> str:
    """``text`` for a one-line message: cut to ``limit`` characters, saying how long it was."""
    text = str(text)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def is_file(path, text=None) -> bool:
    """``Path(path).is_file()``, GraspInputError for a path longer than
    :data:`MAX_PATH_LENGTH` or an OS error (a name too long, a folder it may not read)."""
    text = str(path) if text is None else str(text)
    if len(str(path)) > MAX_PATH_LENGTH:
        raise GraspInputError(
            f"path of {len(str(path))} characters (at most {MAX_PATH_LENGTH}): {short(text)!r}"
        )
    try:
        return Path(path).is_file()
    except OSError as exc:
        raise GraspInputError(f"cannot read {short(text)!r}: {exc.strerror or exc}") from None
