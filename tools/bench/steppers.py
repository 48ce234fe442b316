"""Cost of one RK45 step: scipy's solver object against the compiled stepper, side by side.

The same ODE, z_i' = -p_i z_i + sin(t) + 0.3 z_0 z_1 on 16 states, rtol 1e-9, 20 s, stepped by
(1) ``scipy.integrate.RK45`` with a numpy right-hand side, dense output taken at every step as the
engine does, and (2) `etcsim.engine.compiled.dormand_prince` with the same right-hand side
compiled. Prints microseconds per step (median of ``--repeat``), the right-hand side's own cost,
and the ratio. Compilation is excluded (the stepper is loaded before timing).

    python tools/bench/steppers.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np
from numba import njit
from scipy.integrate import RK45

from etcsim.engine.compiled import RHS_SIGNATURE, dormand_prince
from etcsim.threads import limit_threads

N, T_END, RTOL, ATOL = 16, 20.0, 1e-9, 1e-11
P = np.linspace(0.5, 3.0, N)
Z0 = np.linspace(-1.0, 1.0, N)


@njit(RHS_SIGNATURE, cache=True)
def compiled_rhs(t, z, p, dz):
    for i in range(z.size):
        dz[i] = -p[i] * z[i] + math.sin(t) + 0.3 * z[0] * z[1]


def numpy_rhs(t, z):
    return -P * z + math.sin(t) + 0.3 * z[0] * z[1]


def scipy_steps() -> tuple[float, int]:
    start = time.perf_counter()
    solver = RK45(numpy_rhs, 0.0, Z0, T_END, rtol=RTOL, atol=ATOL)
    steps = 0
    while solver.status == "running":
        solver.step()
        solver.dense_output()
        steps += 1
    return time.perf_counter() - start, steps


def compiled_steps() -> tuple[float, int]:
    start = time.perf_counter()
    f0 = np.empty(N)
    ts = dormand_prince(compiled_rhs, P, 0.0, Z0, f0, 0.0, T_END, RTOL, ATOL, math.inf, 10**6)[0]
    return time.perf_counter() - start, ts.size - 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    compiled_steps()  # load (or compile) outside the timing
    rows = {}
    for label, run in (("scipy RK45 object", scipy_steps), ("compiled stepper", compiled_steps)):
        results = [run() for _ in range(args.repeat)]
        steps = results[0][1]
        rows[label] = (statistics.median(r[0] for r in results) / steps * 1e6, steps)
    start, calls = time.perf_counter(), 20000
    for _ in range(calls):
        numpy_rhs(0.3, Z0)
    rhs_us = (time.perf_counter() - start) / calls * 1e6
    print(f"{'stepper':20s} {'us/step':>9s} {'steps':>7s} {'ratio':>7s}")
    base = rows["scipy RK45 object"][0]
    for label, (us, steps) in rows.items():
        print(f"{label:20s} {us:9.2f} {steps:7d} {us / base:7.3f}")
    print(f"numpy right-hand side alone: {rhs_us:.2f} us a call (6 a step)")


if __name__ == "__main__":
    with limit_threads():
        main()
