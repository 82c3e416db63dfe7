"""STUDY (issue 13): the chunk kernel compiled ahead of time (numba.pycc) into a plain extension
module that imports without numba (numba is needed only to build it)::

    PYTHONPATH=$PWD:/tmp/numba-site /work/main/.venv/bin/python bench/simjit_aot.py OUTDIR

writes OUTDIR/simjit_aot_ext*.so; ``SIMJIT_AOT=OUTDIR`` makes bench/simjit_loop.py use it.
numba.pycc is deprecated upstream (the numba-side replacement is not released), so this is a
measurement of what a compiled extension would cost at start-up, not a proposal to use pycc.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main(out: str) -> None:
    import simjit_kernel as sk
    from numba.pycc import CC

    cc = CC("simjit_aot_ext")
    cc.output_dir = out
    cc.verbose = False
    cc.export("run_chunk", "void(i8, i8, i8, i8, i8, b1[::1], b1[::1], f8[:, ::1], f8[:, :, ::1], "
              "f8[:, ::1], f8[::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1])")(
                  sk.run_chunk.py_func)
    cc.compile()


if __name__ == "__main__":
    main(sys.argv[1])
