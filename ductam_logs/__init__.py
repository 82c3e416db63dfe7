"""ductam-logs: DuctAM flight logs to the numbers, figures and checks of its paper.

>>> import ductam_logs
>>> trial = ductam_logs.load("path/to/trial_dir_or_file")   # doctest: +SKIP
>>> trial.frame("attitude")                                 # doctest: +SKIP
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

__version__ = "0.1.0"

if TYPE_CHECKING:
    from ductam_logs.model.trial import Trial
    from ductam_logs.parsers.base import ParseOptions

__all__ = ["__version__", "load"]


def load(path: str | os.PathLike[str], *, format: str | None = None,
         options: ParseOptions | None = None,
         allow_roots: Sequence[str | os.PathLike[str]] = (), jobs: int = 1) -> Trial:
    """Load one trial: a directory with ``trial.toml``, a ``trial.toml``, or a bare log file
    (or ROS 2 bag directory), which becomes a trial of one source.

    Args:
        path: the trial directory, manifest or log file.
        format: parser name for a bare file (``ductam-report inspect --help`` lists them);
            sniffed when None. A manifest names each source's format itself.
        options: :class:`~ductam_logs.parsers.base.ParseOptions` for a bare file (frame, body
            names, vehicle channels, clock offset); a manifest carries its own per source.
        allow_roots: directories outside the trial directory that a manifest's sources may be
            in (``--allow-root``); by default every source must be inside it (docs/manifest.md).
        jobs: processes parsing a manifest's sources at once (forked; 1 = this process only).
            The trial is the same either way.

    Raises:
        ParseError: the path, the manifest or a source cannot be read at all (one line naming
            the file and the reason). Readable damage is kept and reported in ``trial.issues``.
    """
    from ductam_logs.parsers.loader import load as _load

    return _load(path, options=options, format=format, allow_roots=allow_roots, jobs=jobs)
