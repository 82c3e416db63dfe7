"""CPU of a command and of every process it starts, orphans included (Linux).

``python bench/tree_cpu.py CMD ...`` runs CMD as a child of a *subreaper* (prctl
``PR_SET_CHILD_SUBREAPER``): processes whose parent exits or is killed without waiting for them
(Chromium's renderers when the browser is killed, Dask workers) are re-parented here instead of
to init, and are waited for, so ``getrusage(RUSAGE_CHILDREN)`` holds the CPU of the whole tree.
``/usr/bin/time`` counts only the children each parent waited for. Prints the wall time, the
user and system CPU seconds and the load average before and after; exits with CMD's code.
"""

from __future__ import annotations

import ctypes
import os
import resource
import subprocess
import sys
import time

PR_SET_CHILD_SUBREAPER = 36
#: How long to wait for orphans still running after CMD exits (then they are not counted).
ORPHAN_WAIT_S = 30.0


def main(argv: list[str]) -> int:
    if not argv:
        print("usage: python bench/tree_cpu.py CMD [ARG ...]", file=sys.stderr)
        return 2
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) != 0:
        print(f"error: prctl: {os.strerror(ctypes.get_errno())}", file=sys.stderr)
        return 2
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv)
    code = proc.wait()
    deadline = time.monotonic() + ORPHAN_WAIT_S
    left = False
    while True:                         # the orphans re-parented to us (bounded wait)
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            break
        if pid == 0:
            if time.monotonic() > deadline:
                left = True               # still running: not counted
                break
            time.sleep(0.1)
    wall = time.perf_counter() - t0
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    load1 = os.getloadavg()
    print(f"tree_cpu: wall {wall:.1f} s, CPU {use.ru_utime + use.ru_stime:.1f} s "
          f"(user {use.ru_utime:.1f} + sys {use.ru_stime:.1f}), load average "
          f"{load0[0]:.1f} before, {load1[0]:.1f} after"
          + (" (orphans still running after 30 s were not counted)" if left else ""),
          file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
