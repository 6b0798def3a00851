"""The BLAS threads of NumPy's OpenBLAS, limited where a computation is many small products.

A step of the network free boundary multiplies the cells' small radial matrices (n_free ×
n_free, 6 to 30) into all the tree's cells at once (n_free × thousands of columns). OpenBLAS
splits such a product over its threads; on a machine with few cores shared by several
processes the threads' start and spin cost more than the product: ADAN56's free-boundary
steps took 2.16 s of processor time for 20 steps with the default threads and 0.47 s with one
(measured with ``OPENBLAS_NUM_THREADS=1``, 2 cores under load; ``docs/model.md``, *Cost*).
Larger dense work (the shooting's linearisation: products and LU of a few hundred to a few
thousand unknowns) does gain from the threads, so the limit is set around the steps only.

NumPy has no interface to its BLAS threads; the library it loaded exports OpenBLAS's own
``openblas_set_num_threads`` (as ``scipy_openblas_set_num_threads64_`` in the wheels'
scipy-openblas build), called here through :mod:`ctypes` (what ``threadpoolctl`` does, without
the dependency). Where no such library or symbol is found the limit is a no-op. The
``pipeline`` command and the test processes already run OpenBLAS on one thread unless the user
set a thread variable (``pipeline/__init__.py``); this limit serves the model used as a library
(scripts, benchmarks), where it is a no-op when the count is already one.
"""

from __future__ import annotations

import ctypes
import glob
import os
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["one_blas_thread"]

#: the names OpenBLAS builds give their thread setter and getter (scipy-openblas 64-bit, 32-bit, plain)
_NAMES = (
    ("scipy_openblas_set_num_threads64_", "scipy_openblas_get_num_threads64_"),
    ("scipy_openblas_set_num_threads", "scipy_openblas_get_num_threads"),
    ("openblas_set_num_threads64_", "openblas_get_num_threads64_"),
    ("openblas_set_num_threads", "openblas_get_num_threads"),
)

_found: tuple | None = None  # (set, get) once looked up; () when there is none


def _openblas() -> tuple:
    """The (setter, getter) of the OpenBLAS NumPy loaded, or () (looked up once)."""
    global _found
    if _found is not None:
        return _found
    import numpy as np

    _found = ()
    paths: list[str] = []
    try:  # the libraries this process has mapped (Linux), NumPy's among them
        with open("/proc/self/maps") as fh:
            paths = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower() and ln.split()[-1].startswith("/")})
    except OSError:
        pass
    root = os.path.dirname(os.path.dirname(np.__file__))
    paths += sorted(glob.glob(os.path.join(root, "numpy.libs", "*openblas*")))
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for set_name, get_name in _NAMES:
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                setter, getter = getattr(lib, set_name), getattr(lib, get_name)
                setter.argtypes, setter.restype = [ctypes.c_int], None
                getter.argtypes, getter.restype = [], ctypes.c_int
                _found = (setter, getter)
                return _found
    return _found


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with one OpenBLAS thread, restoring the number it had (a no-op without
    OpenBLAS's setter)."""
    lib = _openblas()
    if not lib:
        yield
        return
    setter, getter = lib
    before = int(getter())
    if before == 1:
        yield
        return
    setter(1)
    try:
        yield
    finally:
        setter(before)
