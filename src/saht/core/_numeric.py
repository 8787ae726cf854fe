"""Numpy helpers for hot paths (a YuMi primitive, a planner step: tens of microseconds each).

``clip`` is the ufunc that ``np.clip`` ends in for float arrays with both bounds given, and
``einsum`` the C function that ``np.einsum`` ends in without ``optimize``: the same arithmetic
(down to which signed zero a zero bound returns, and the summation order), without the layers of
Python wrappers that cost more than the work on a 50-point path. ``compiled`` is how the
foundations compile their kernels with numba: lazily, so that importing saht never imports numba
(0.35 CPU-s) and a process loads only the kernels it calls (each load from numba's on-disk cache
costs milliseconds, the first one numba's code generator, tenths of a second).
"""

from __future__ import annotations

import functools
import math
import sys
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

__all__ = ["all_finite", "clip", "compilation_seconds", "compiled", "einsum", "norm", "row_norms"]

try:
    from numpy._core.umath import clip
except ImportError:  # a numpy whose private layout moved: the public (slower) function
    clip = np.clip

try:
    from numpy._core._multiarray_umath import c_einsum as einsum
except ImportError:
    einsum = np.einsum


def all_finite(v: np.ndarray) -> bool:
    """``bool(np.isfinite(v).all())`` of a short vector (a point), in Python floats: for a few
    numbers numpy's two calls and the ``.all()`` wrapper cost several times the work."""
    return all(map(math.isfinite, v.tolist()))


def norm(v: np.ndarray) -> float:
    """The Euclidean norm √(Σ v_i²) of a short vector, the squares summed in index order (not
    ``v.dot(v)``: a BLAS dot, whose summation order and fused multiply-adds depend on the CPU)."""
    total = 0.0
    for x in v.tolist():
        total += x * x
    return math.sqrt(total)


def row_norms(v: np.ndarray, axis: int = -1) -> np.ndarray:
    """``np.linalg.norm(v, axis=axis)``, with its arithmetic (√ of the sum of squares along
    ``axis``) and less overhead."""
    return np.sqrt(np.add.reduce(v * v, axis=axis))


#: Callbacks given the seconds of each outermost numba compilation (:func:`compilation_seconds`).
_COMPILE_CALLBACKS: list[Callable[[float], None]] = []
_listening = False


def _numba():
    """numba, with its numpy support imported without its BLAS probe, and saht's compile-time
    listener registered (:func:`compilation_seconds`).

    At its first compilation numba imports ``numba.np.arraymath``, which probes for a BLAS by
    importing ``scipy.linalg`` whole (0.2 CPU-s, a fifth of numba's start-up) only to set a flag
    that lets ``np.dot`` of vectors call BLAS. scipy is a dependency, so the flag is True
    anyway: that module is imported here with the probe skipped, and the real probe is put back
    for every later use (the first ``np.dot`` numba compiles still imports scipy's BLAS). saht's
    kernels use no BLAS. Anything unexpected (another numba layout) leaves numba as it is.
    """
    import numba

    _listen_to_compilations()
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return numba
    try:
        from numba.np import linalg

        probe = linalg.ensure_blas
        linalg.ensure_blas = _no_probe
        try:
            from numba.np import arraymath
        finally:
            linalg.ensure_blas = probe
        if getattr(arraymath, "ensure_blas", None) is _no_probe:
            arraymath.ensure_blas = probe
    except Exception:  # pragma: no cover - a numba without these modules: its own probe runs
        pass
    return numba


def _no_probe() -> None:
    """Stands in for numba's BLAS probe while its numpy support is imported (:func:`_numba`)."""


def _listen_to_compilations() -> None:
    """Register (once per process) the numba listener that passes each outermost compilation's
    seconds to the callbacks of :func:`compilation_seconds`."""
    global _listening
    if _listening:
        return
    from numba.core import event

    class _Seconds(event.TimingListener):
        def on_end(self, e) -> None:
            before = getattr(self, "_duration", 0.0)
            super().on_end(e)
            if self._depth == 0:
                for callback in list(_COMPILE_CALLBACKS):
                    callback(self._duration - before)

    event.register("numba:compile", _Seconds())
    _listening = True


@contextmanager
def compilation_seconds(callback: Callable[[float], None]) -> Iterator[None]:
    """Pass ``callback`` the seconds of each outermost numba compilation (a kernel compiled
    rather than loaded from numba's cache) while the block runs, whether numba is imported
    before the block or only by a kernel's first call in it (numba is not imported here)."""
    if "numba" in sys.modules:
        _listen_to_compilations()
    _COMPILE_CALLBACKS.append(callback)
    try:
        yield
    finally:
        _COMPILE_CALLBACKS.remove(callback)


def _njit(function):
    """``numba.njit`` with its on-disk cache, or without it where numba finds no writable cache
    directory (then compiled once per process). Never ``fastmath``."""
    numba = _numba()
    try:
        return numba.njit(cache=True)(function)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        return numba.njit(function)


class _Kernel:
    """A function that numba compiles (or loads from its on-disk cache) at its first call.

    At that call the kernels it calls are made ready first (numba types a call to another
    kernel only through that kernel's dispatcher), and every name of its module bound to this
    object is rebound to the dispatcher, so that later calls from the module go to numba
    directly; callers holding this object pay one Python call more.
    """

    def __init__(self, function: types.FunctionType) -> None:
        functools.update_wrapper(self, function)
        self.py_func = function
        self._dispatcher = None

    def __call__(self, *args):
        return (self._dispatcher or self.dispatcher())(*args)

    def dispatcher(self):
        """The numba dispatcher of the kernel (made at the first call)."""
        if self._dispatcher is None:
            scope = self.py_func.__globals__
            for name in _global_names(self.py_func.__code__):
                callee = scope.get(name)
                if isinstance(callee, _Kernel):  # also one imported from another module
                    scope[name] = callee.dispatcher()
            self._dispatcher = _njit(self.py_func)
            for name in [n for n, value in scope.items() if value is self]:
                scope[name] = self._dispatcher
        return self._dispatcher

    def __reduce__(self):
        scope = self.py_func.__globals__
        bound = [n for n, value in scope.items() if value is self or value is self._dispatcher]
        return (_kernel_of, (self.py_func.__module__, bound[0] if bound else self.py_func.__qualname__))


def _global_names(code: types.CodeType) -> Iterator[str]:
    """The global names a function's code (and the code nested in it) reads."""
    yield from code.co_names
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            yield from _global_names(const)


def _kernel_of(module: str, name: str):
    """The kernel (or its dispatcher) bound to ``name`` in ``module``: how a pickled kernel loads."""
    import importlib

    return getattr(importlib.import_module(module), name)


def compiled(function):
    """``function`` compiled by numba at its first call: ``numba.njit`` with its on-disk cache
    (compiled once per installation, loaded once per process), or without it where numba finds
    no writable cache directory (then compiled once per process). Never ``fastmath``: the
    arithmetic is IEEE's, in the order written. numba is imported at the first call of a
    kernel, not here."""
    return _Kernel(function)
