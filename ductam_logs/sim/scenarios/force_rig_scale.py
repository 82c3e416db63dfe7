"""``force-rig-scale``: the digital-scale rig of paper Sec. IV-B (defined in ``force_rig.py``)."""

from __future__ import annotations

from ductam_logs.sim.scenarios.force_rig import SCALE_SPEC

__all__ = ["SPEC"]

SPEC = SCALE_SPEC
