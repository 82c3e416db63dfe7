"""Reports: self-contained HTML pages, Rerun recordings, comparisons and campaign indexes.

The top layer: it reads :class:`~ductam_logs.model.trial.Trial` objects and the metrics layer's
results and never feeds anything back. Nothing heavy is imported here; import the submodules
(:mod:`.html`, :mod:`.rerun_rec`, :mod:`.comparison`, :mod:`.campaign`) where they are used.
"""
