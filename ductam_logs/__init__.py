"""ductam-logs: DuctAM flight logs to the numbers, figures and checks of its paper.

>>> import ductam_logs
>>> trial = ductam_logs.load("path/to/trial_dir_or_file")   # doctest: +SKIP
>>> trial.frame("attitude")                                 # doctest: +SKIP
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from ductam_logs.model.trial import Trial

__all__ = ["__version__", "load"]


def load(path: Any, **options: Any) -> Trial:
    """Load one trial: a directory with ``trial.toml``, a ``trial.toml``, or a bare log file.

    See :func:`ductam_logs.parsers.loader.load` for the options.
    """
    from ductam_logs.parsers.loader import load as _load

    return _load(path, **options)
