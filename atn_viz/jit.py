"""numba, configured once for every layer that compiles (the simulator, the speed planner,
the fleet's motion loop): the on-disk cache and the two ways code is compiled.

Compiled code is cached on disk (``ATN_VIZ_CACHE_DIR``, default ``~/.cache/atn-viz``) in a
folder named by a hash of the sources in :data:`SOURCES`, so an edited equation (numba
freezes module constants too) is never served stale: every module that has a function
compiled, directly (:data:`jit`) or from its plain-Python code (:func:`compile_shared`),
is listed there, and a test checks it.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import sys
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

from atn_viz.resources import cache_root

#: the modules whose functions are compiled; their source names the cache folder
SOURCES = (
    "atn_viz.jit",
    "atn_viz.geometry.frames",
    "atn_viz.geometry.horizontal",
    "atn_viz.geometry.track",
    "atn_viz.geometry.stations",
    "atn_viz.geometry.comfort",
    "atn_viz.dynamics.forces",
    "atn_viz.dynamics.general",
    "atn_viz.dynamics.suspended",
    "atn_viz.dynamics.planar",
    "atn_viz.control.profile",
    "atn_viz.control.feedback",
    "atn_viz.control.sampling",
    "atn_viz.planning.kernel",
    "atn_viz.sim.codes",
    "atn_viz.sim.compiled",
    "atn_viz.sim.samples",
    "atn_viz.sim.ride_comfort",
    "atn_viz.network.motion",
    "atn_viz.network.plans",
)

#: compiled versions kept on disk
_KEEP = 4


def source_digest() -> str:
    """A hash of numba's version and of every module in :data:`SOURCES` (their files are
    read, not imported: the modules import this one)."""
    import numba

    digest = hashlib.sha256(numba.__version__.encode())
    for name in SOURCES:
        module = sys.modules.get(name)
        spec = None if module is not None else importlib.util.find_spec(name)
        where = module.__file__ if module is not None else (spec.origin if spec else None)
        digest.update(Path(where or "").read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """This source version's cache folder; the few most recent others are kept (~2 MB each)."""
    folder = cache_root() / "numba" / source_digest()
    if not folder.exists():
        try:
            folder.mkdir(parents=True)
            others = [f for f in folder.parent.iterdir() if f != folder]
            others.sort(key=lambda f: f.stat().st_mtime)
            for old in others[: max(0, len(others) - (_KEEP - 1))]:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass  # numba falls back to compiling in memory
    return folder


def _blas_alone() -> None:
    """numba's first compile or cache load (``numba.np.arraymath``) looks for BLAS by
    importing ``scipy.linalg.cython_blas``, which imports all of ``scipy.linalg`` first
    (0.2–0.3 s, a fifth of a command's start-up); that extension (the BLAS function
    pointers numba's ``np.dot`` calls) is loaded here by itself, under its own name, so
    numba's import finds it. Where it cannot be, numba imports it its own way."""
    name = "scipy.linalg.cython_blas"
    if name in sys.modules or "scipy.linalg" in sys.modules:
        return
    try:
        import importlib.machinery

        import scipy

        folder = Path(scipy.__file__).parent / "linalg"
        found = [
            folder / f"cython_blas{suffix}"
            for suffix in importlib.machinery.EXTENSION_SUFFIXES
            if (folder / f"cython_blas{suffix}").is_file()
        ]
        spec = importlib.util.spec_from_file_location(name, found[0]) if found else None
        if spec is None or spec.loader is None:
            return
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    except Exception:  # any failure: numba imports scipy.linalg itself
        sys.modules.pop(name, None)


def _numba_without_yaml() -> Any:
    """``import numba``; numba imports yaml (~13 ms) at its import only to read a
    ``.numba_config.yaml`` in the working folder, so where there is none yaml is kept from
    that import (numba then reads the environment alone, as it would anyway)."""
    if "yaml" in sys.modules or os.path.isfile(".numba_config.yaml"):
        import numba

        return numba
    sys.modules["yaml"] = None  # type: ignore[assignment]  # `import yaml` raises ImportError
    try:
        import numba
    finally:
        del sys.modules["yaml"]
    return numba


def _configure_numba() -> Any:
    _blas_alone()
    numba = _numba_without_yaml()

    if "NUMBA_CACHE_DIR" not in os.environ:
        numba.config.CACHE_DIR = str(cache_dir())
    return numba


numba = _configure_numba()
_njit = numba.njit(cache=True, error_model="numpy")
_njit_inline = numba.njit(cache=True, error_model="numpy", inline="always")
_njit_nogil = numba.njit(cache=True, error_model="numpy", nogil=True)

#: every function compiled in this process, by name (helpers resolve to these)
compiled: dict[str, Any] = {}


def jit(func: Callable[..., Any]) -> Any:
    """``func`` compiled by numba (cached on disk), as a decorator."""
    dispatcher = _njit(func)
    compiled.setdefault(func.__name__, dispatcher)
    return dispatcher


def inlined(func: Callable[..., Any]) -> Any:
    """``func`` compiled by numba (cached on disk) and inlined where compiled code calls it
    (numba's ``inline="always"``), as a decorator: for the small functions of an inner
    loop that take a large tuple of arrays, which a call would pass field by field every
    time (the simulator's right-hand side: DOP853 0.84 → 0.41 µs an evaluation)."""
    dispatcher = _njit_inline(func)
    compiled.setdefault(func.__name__, dispatcher)
    return dispatcher


def compile_shared(func: Callable[..., Any], nogil: bool = False) -> Any:
    """``func`` compiled from its own code object, its calls to helpers already compiled
    resolved to those: the plain-Python equations the reference paths run are compiled
    this way, not written twice. ``nogil``: it lets go of the GIL while it runs (a loop
    over stations called from several threads at once)."""
    namespace = dict(func.__globals__)
    namespace.update(compiled)
    clone = types.FunctionType(func.__code__, namespace, func.__name__, func.__defaults__)
    clone.__qualname__, clone.__module__ = func.__qualname__, func.__module__
    compiled[func.__name__] = dispatcher = (_njit_nogil if nogil else _njit)(clone)
    return dispatcher
