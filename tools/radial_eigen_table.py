"""Write pipeline/model/radial_eigen.npz: K₁Φ = M₁ΦΛ of the spectral unit radial bases of 3 to
40 nodes with no slip, as ``scipy.linalg.eigh`` gives them here, keyed by the digest of the
matrices (``network_operator.eigen_key``), so that a network's semi-discrete run need not import
SciPy (``network_operator.generalized_eigh``; docs/model.md). Rerun after any change to the
spectral basis: a stale entry is never used (its key no longer matches), only SciPy's own.

Run: ``python tools/radial_eigen_table.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import scipy.linalg

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pipeline.model.network_operator import EIGEN_TABLE, eigen_key, unit_basis  # noqa: E402

NODES = range(3, 41)


def main() -> None:
    out = {}
    for n in NODES:
        _, M1, K1, _ = unit_basis("spectral", n, True)
        lam, phi = scipy.linalg.eigh(K1, M1)
        key = eigen_key(K1, M1)
        out[f"{key}_lam"], out[f"{key}_phi"] = lam, phi
    np.savez(EIGEN_TABLE, **out)
    print(f"{EIGEN_TABLE}: {len(NODES)} bases ({EIGEN_TABLE.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
