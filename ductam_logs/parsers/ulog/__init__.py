"""PX4 ULog: :class:`~ductam_logs.parsers.ulog.parser.ULogParser` (format name ``ulog``) and the
modules it reads topics with."""
