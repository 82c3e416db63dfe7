"""Parsers: files in their own formats to :class:`~ductam_logs.model.trial.SourceData`."""

from ductam_logs.parsers.base import ParseOptions, Parser
from ductam_logs.parsers.registry import PARSERS, detect, get_parser

__all__ = ["PARSERS", "ParseOptions", "Parser", "detect", "get_parser"]
