"""The scenarios of paper Sec. IV. Each module ``scenarios/<name>.py`` exposes ``SPEC``, a
:class:`~ductam_logs.sim.scenarios.base.ScenarioSpec` (see ``base.py`` for how one plugs in).

:func:`get_scenario` imports the module lazily; names are :data:`SCENARIOS`.
"""

from __future__ import annotations

import importlib
from types import MappingProxyType
from typing import Final

from ductam_logs.errors import SimError
from ductam_logs.sim.scenarios.base import ScenarioSpec

__all__ = ["SCENARIOS", "SCENARIO_MODULES", "get_scenario", "setup_values"]

#: Scenario name -> module (under ``ductam_logs.sim.scenarios``).
SCENARIO_MODULES: Final = MappingProxyType({
    "figure8": "figure8",
    "force-rig": "force_rig",
    "force-rig-scale": "force_rig_scale",  # the digital-scale rig (force_rig.py)
    "cart": "cart",
    "door": "door",
    "drawer": "drawer",
    "crate": "crate",
})

#: The scenario names, in the paper's order.
SCENARIOS: Final[tuple[str, ...]] = tuple(SCENARIO_MODULES)


def get_scenario(name: str) -> ScenarioSpec:
    """The spec of scenario ``name``.

    Raises:
        SimError: unknown name (the message lists the valid ones), or a module without a
            ``SPEC``.
    """
    if name not in SCENARIO_MODULES:
        raise SimError("scenario", f"unknown scenario {name!r}; valid: {', '.join(SCENARIOS)}")
    modname = f"ductam_logs.sim.scenarios.{SCENARIO_MODULES[name]}"
    module = importlib.import_module(modname)
    spec = getattr(module, "SPEC", None)
    if not isinstance(spec, ScenarioSpec):
        raise SimError("scenario", f"{modname} has no SPEC ScenarioSpec")
    return spec


def setup_values(name: str) -> dict[str, float]:
    """Set-up values of scenario ``name`` that a lab would note in the trial's manifest
    (``[setup]`` table): the payload mass ``payload_kg`` where the scenario module defines
    ``PAYLOAD_KG`` (cart, drawer). Empty for other scenarios."""
    get_scenario(name)  # validates the name
    module = importlib.import_module(f"ductam_logs.sim.scenarios.{SCENARIO_MODULES[name]}")
    payload = getattr(module, "PAYLOAD_KG", None)
    return {} if payload is None else {"payload_kg": float(payload)}
