"""The ``ductam-report`` command line (see :mod:`ductam_logs.cli.main`)."""
