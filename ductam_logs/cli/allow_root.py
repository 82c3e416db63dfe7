"""``--allow-root DIR``: where a trial's manifest may point outside its own directory."""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["add_allow_root"]


def add_allow_root(p: Any) -> None:
    """Register ``--allow-root DIR`` (repeatable) on a subcommand parser (``args.allow_root``)."""
    p.add_argument("--allow-root", dest="allow_root", action="append", type=Path, default=[],
                   metavar="DIR",
                   help="a directory outside the trial directory that trial.toml sources may "
                        "be in (repeatable; by default sources must be inside the trial "
                        "directory, see docs/manifest.md)")
