"""Parameter sweeps and sensitivity studies on a local process pool or on Dask."""

from .run import run_sweep
from .spec import SweepSpec, load_sweep

__all__ = ["SweepSpec", "load_sweep", "run_sweep"]
