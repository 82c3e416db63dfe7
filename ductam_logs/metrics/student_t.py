"""Student's t distribution: the quantile and the survival function, without ``scipy.stats``.

``import scipy.stats`` costs about 0.7-0.9 s of CPU (it imports most of scipy); the two
functions the paper check and the campaign statistics need are ``scipy.special``'s ``stdtrit``
and ``stdtr`` (about 0.15 s to import), which ``scipy.stats.t`` calls underneath. These return
what ``scipy.stats.t.ppf(q, df)`` and ``scipy.stats.t.sf(x, df)`` return (location 0, scale 1),
bit for bit, invalid arguments and the ends of the support included
(tests/test_student_t.py compares them over a grid). scipy.special is imported at the first call
(the campaign imports it with its other end imports); importing this module costs nothing, so
that a process unpickling the campaign's statistics (which import this module) imports no
scipy.
"""

from __future__ import annotations

import math

__all__ = ["t_ppf", "t_sf"]


def t_ppf(q: float, df: float) -> float:
    """The ``q`` quantile of Student's t with ``df`` degrees of freedom (dimensionless).

    ``-inf`` at ``q == 0``, ``inf`` at ``q == 1``; NaN when ``df`` is not positive or ``q`` is
    outside [0, 1] (or either is NaN), as ``scipy.stats.t.ppf``."""
    if not (df > 0.0 and 0.0 <= q <= 1.0):
        return math.nan
    if q == 0.0:
        return -math.inf
    if q == 1.0:
        return math.inf
    from scipy.special import stdtrit

    # scipy.stats applies scale 1 and location 0: ``* 1.0 + 0.0`` (which turns -0.0 into 0.0)
    return float(stdtrit(df, q)) * 1.0 + 0.0


def t_sf(x: float, df: float) -> float:
    """``P(T > x)`` for Student's t with ``df`` degrees of freedom.

    1 at ``x == -inf``, 0 at ``x == inf``; NaN when ``df`` is not positive or ``x`` is NaN, as
    ``scipy.stats.t.sf``."""
    if not df > 0.0 or math.isnan(x):
        return math.nan
    if x == -math.inf:
        return 1.0
    if x == math.inf:
        return 0.0
    from scipy.special import stdtr

    return float(stdtr(df, -x))
