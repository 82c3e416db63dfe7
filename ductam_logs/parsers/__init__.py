"""Parsers: files in their own formats to :class:`~ductam_logs.model.trial.SourceData`.

The registry (every parser and its dependencies) is imported on first use of ``PARSERS``,
``detect`` or ``get_parser``, so that a submodule (e.g. ``parsers.ros.typesys``, used by the
simulator's MCAP writer) can be imported without loading every parser.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from ductam_logs.parsers.base import ParseOptions, Parser

if TYPE_CHECKING:
    from ductam_logs.parsers.registry import PARSERS, detect, get_parser

__all__ = ["PARSERS", "ParseOptions", "Parser", "detect", "get_parser"]

_REGISTRY_NAMES = frozenset({"PARSERS", "detect", "get_parser"})


def __getattr__(name: str) -> Any:
    if name in _REGISTRY_NAMES:
        return getattr(importlib.import_module("ductam_logs.parsers.registry"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
