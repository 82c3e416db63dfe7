"""The one rule for when this process may ``fork`` worker processes.

The loader's parallel sources, the report's background recording, the campaign's pool and its
end's process ask :func:`may_fork`; it is on the ground floor with :mod:`ductam_logs.errors`, so
each layer may import it. ``reports.campaign_figures.render`` states the same rule in place:
that module's source is part of every figure's digest, and a change to it would redraw every
campaign's figures once.
"""

from __future__ import annotations

__all__ = ["may_fork"]


def may_fork() -> bool:
    """Whether this process may fork: the platform has ``fork`` (POSIX) and this process runs a
    single thread (a thread holding a lock at the fork leaves the child deadlocked on it)."""
    import multiprocessing as mp
    import threading

    return "fork" in mp.get_all_start_methods() and threading.active_count() == 1
