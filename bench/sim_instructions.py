"""Deterministic cost of ``simulate``'s start-up and physics loop, for valgrind (load-proof).

Run under callgrind and read the ``Collected`` instruction count; the difference of two runs is
the cost of what differs between them::

    valgrind --tool=callgrind --callgrind-out-file=/dev/null \\
        /work/main/.venv/bin/python bench/sim_instructions.py imports      # the simulate imports
    ... bench/sim_instructions.py loop 0      # the same imports and the figure-8 spec, no loop
    ... bench/sim_instructions.py loop 2.0    # plus run_raw of 2.0 s of the figure-8 (1000 steps)

(loop 2.0 - loop 0) / 1000 is the instructions per physics step of a lone run (n = 1).
"""

from __future__ import annotations

import sys


def main(argv: list[str]) -> int:
    """``imports``: what ``simulate`` imports; ``loop S``: run_raw of the figure-8 for S s."""
    if argv[:1] == ["imports"]:
        import pandas  # noqa: F401  (simulate_cmd.run imports it)

        import ductam_logs.cli.main
        import ductam_logs.sim.build
        import ductam_logs.sim.runner
        import ductam_logs.sim.writers  # noqa: F401
        return 0
    if argv[:1] == ["loop"] and len(argv) == 2:
        from ductam_logs.model.trial import Mode
        from ductam_logs.sim import _prepare
        from ductam_logs.sim.runner import run_raw

        spec, params, _ = _prepare("figure8", {})
        if float(argv[1]) > 0:
            run_raw(spec, Mode.DUCT, (0,), params, duration_s=float(argv[1]))
        return 0
    print(__doc__)
    return 2


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
