"""Parameter sweeps and sensitivity studies on a local process pool or on Dask.

The names are imported when first used (PEP 562): a worker process, which unpickles
:func:`pipeline.sweep.tasks.run_batch`, imports this package but needs none of the parent's
modules (the results table, the report, the sampler and their pandas, matplotlib, SciPy).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .run import run_sweep
    from .spec import SweepSpec, load_sweep

__all__ = ["SweepSpec", "load_sweep", "run_sweep"]

_WHERE = {"run_sweep": "run", "SweepSpec": "spec", "load_sweep": "spec"}


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
