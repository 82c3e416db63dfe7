"""The trial model: typed metadata, fixed-column time series, frames and storage."""

from ductam_logs.model.frames import FrameConvention, conversion_for
from ductam_logs.model.schema import COLUMNS, StreamKind, empty_frame, make_frame, validate_frame
from ductam_logs.model.storage import read_parquet, write_parquet
from ductam_logs.model.trial import (
    VEHICLE,
    Clock,
    DataQualityIssue,
    IssueKind,
    Mode,
    SourceData,
    SourceInfo,
    Stream,
    Task,
    Trial,
    TrialMeta,
    VehicleParams,
)

__all__ = [
    "COLUMNS",
    "VEHICLE",
    "Clock",
    "DataQualityIssue",
    "FrameConvention",
    "IssueKind",
    "Mode",
    "SourceData",
    "SourceInfo",
    "Stream",
    "StreamKind",
    "Task",
    "Trial",
    "TrialMeta",
    "VehicleParams",
    "conversion_for",
    "empty_frame",
    "make_frame",
    "read_parquet",
    "validate_frame",
    "write_parquet",
]
