"""Reports: self-contained HTML pages, Rerun recordings, comparisons and campaign indexes.

The top layer: it reads :class:`~ductam_logs.model.trial.Trial` objects and the metrics layer's
results and never feeds anything back. It imports only :mod:`ductam_logs.model`,
:mod:`ductam_logs.metrics`, :mod:`ductam_logs.errors` and itself: it never reads an input file
(the caller loads the trial: :mod:`ductam_logs.campaign`, :mod:`ductam_logs.experiments` or a
command). Nothing heavy is imported here; import the submodules (:mod:`.html`,
:mod:`.rerun_rec`, :mod:`.comparison`, :mod:`.index`) where they are used.
"""
