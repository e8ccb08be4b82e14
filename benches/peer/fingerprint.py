"""A fingerprint of the machine's speed, to quote next to benchmark times.

The shared 2-core host's speed changes by 2x between sessions with the same code (see
docs/benchmarks.md, "2026-12-24 (7)"). Run this before and after a series; a change in the
fingerprint is the host's, not tsfc's. Not part of CI; needs numpy (the peer venv has it):

    /tmp/peer/bin/python benches/peer/fingerprint.py

Prints the best of five runs of a 1500 x 1500 matrix product on one and two BLAS threads
(GFLOP/s), of 20,000 products of 24 x 24 matrices (microseconds each) and of a 200 MB copy
(GB/s). The thread count is set before numpy loads, so each
count runs in its own process.
"""
import os
import subprocess
import sys

PROBE = """
import numpy as np
m = np.random.default_rng(0).random((1500, 1500))
best = min(_time(lambda: m @ m) for _ in range(5))
print(f"{2 * 1500**3 / best / 1e9:.1f}")
"""

COPY = """
import numpy as np
a = np.ones(25_000_000)
b = np.empty_like(a)
best = min(_time(lambda: np.copyto(b, a)) for _ in range(5))
print(f"{2 * a.nbytes / best / 1e9:.1f}")
"""

# Small kernels: the "2026-12-24 (7)" slow host matched the quiet one on the large product
# (18 GFLOP/s) yet ran the online MPC step 2x slower, so the large product alone does not
# tell the two apart. 24 x 24 is the online step's largest block; the time per product is
# mostly the core's speed on short loops and numpy's call overhead.
SMALL = """
import numpy as np
m = np.random.default_rng(0).random((24, 24))
def loop():
    for _ in range(20000):
        m @ m
best = min(_time(loop) for _ in range(5))
print(f"{best / 20000 * 1e6:.2f}")
"""

TIMER = """
import time
def _time(f):
    t = time.perf_counter()
    f()
    return time.perf_counter() - t
"""


def run(code, threads):
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads))
    out = subprocess.run([sys.executable, "-c", TIMER + code], env=env, check=True,
                         capture_output=True, text=True)
    return out.stdout.strip()


def main():
    one, two, copy = run(PROBE, 1), run(PROBE, 2), run(COPY, 1)
    small = run(SMALL, 1)
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"matrix product 1500^2: {one} GFLOP/s on 1 thread, {two} on 2; "
          f"24^2 product: {small} us; copy 200 MB: {copy} GB/s; load average: {load}")


if __name__ == "__main__":
    main()
