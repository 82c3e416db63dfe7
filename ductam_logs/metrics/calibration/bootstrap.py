"""Moving-block bootstrap of a fit's residuals (bounded, seeded, no global state).

A residual-bootstrap replicate is ``y* = y_fit + r[idx]`` where ``idx`` concatenates random
blocks of ``block`` consecutive residual indices, so the residuals' autocorrelation (sensor
filters, thrust noise, gusts) is kept within a block. The fit is then repeated on ``y*``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

__all__ = ["DEFAULT_REPLICATES", "block_indices", "bootstrap"]

FloatArray = npt.NDArray[np.float64]

#: Bootstrap replicates per fit (the 2.5 / 97.5 % percentiles are stable to a few % at 200).
DEFAULT_REPLICATES = 200


def block_indices(n: int, block: int, rng: np.random.Generator) -> npt.NDArray[np.intp]:
    """``n`` indices made of random blocks of ``block`` consecutive indices of ``range(n)``."""
    block = int(min(max(block, 1), n))
    starts = rng.integers(0, n - block + 1, size=-(-n // block))
    idx = (starts[:, None] + np.arange(block)[None, :]).ravel()
    return idx[:n]


def bootstrap(fitted: FloatArray, residuals: FloatArray, block: int,
              refit: Callable[[FloatArray], FloatArray], replicates: int = DEFAULT_REPLICATES,
              seed: int = 0) -> FloatArray:
    """(B, p) estimates ``refit(y*)`` (p parameters each) over ``replicates``
    block-bootstrap replicates ``y*``; replicates with a non-finite estimate are dropped."""
    rng = np.random.default_rng(seed)
    rows = [np.atleast_1d(np.asarray(
        refit(fitted + residuals[block_indices(residuals.size, block, rng)]), dtype=np.float64))
        for _ in range(replicates)]
    out = np.vstack(rows)
    return out[np.all(np.isfinite(out), axis=1)]
