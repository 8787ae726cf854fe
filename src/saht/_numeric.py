"""Numpy helpers for hot paths (a YuMi primitive, a planner step: tens of microseconds each).

``clip`` is the ufunc that ``np.clip`` ends in for float arrays with both bounds given, and
``einsum`` the C function that ``np.einsum`` ends in without ``optimize``: the same arithmetic
(down to which signed zero a zero bound returns, and the summation order), without the layers of
Python wrappers that cost more than the work on a 50-point path. ``compiled`` is how the
foundations compile their kernels with numba.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["clip", "compiled", "einsum", "norm", "row_norms"]

try:
    from numpy._core.umath import clip
except ImportError:  # a numpy whose private layout moved: the public (slower) function
    clip = np.clip

try:
    from numpy._core._multiarray_umath import c_einsum as einsum
except ImportError:
    einsum = np.einsum


def norm(v: np.ndarray) -> float:
    """``float(np.linalg.norm(v))`` of a vector, with its arithmetic (√(v·v)) and less overhead."""
    return math.sqrt(v.dot(v))


def row_norms(v: np.ndarray, axis: int = -1) -> np.ndarray:
    """``np.linalg.norm(v, axis=axis)``, with its arithmetic (√ of the sum of squares along
    ``axis``) and less overhead."""
    return np.sqrt(np.add.reduce(v * v, axis=axis))


def compiled(function):
    """``numba.njit`` with its on-disk cache (compiled once per installation, loaded once per
    process), or without it where numba finds no writable cache directory (then compiled once
    per process). Never ``fastmath``: the arithmetic is IEEE's, in the order written."""
    import numba

    try:
        return numba.njit(cache=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(function)
