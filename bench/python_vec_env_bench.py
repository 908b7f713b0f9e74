#!/usr/bin/env python3
"""Steps 64 envs from Python with random actions and compares the throughput
with the C++ VecEnv's (BM_VecEnvRandom/64 of navsafe-bench-sim), in one run:
the two alternate for --rounds rounds so that both see the same machine.

    PYTHONPATH=build/python /usr/bin/python3 bench/python_vec_env_bench.py \
        [--build build] [--num-envs 64] [--seconds 3] [--rounds 3]

Both step the table1 profile with the dz variant (its 7 people, automatic
resets) on one thread; Python draws its actions with numpy each step (into
one reused array, as a tuned loop does) and receives everything make_vec returns (observation views, rewards, flags,
the infos dict). Prints a Markdown table of env steps/s (median over the
rounds) and Python's share of C++'s, per CPU second (Google Benchmark's
items_per_second; time.process_time() in Python), which a shared machine
disturbs least, and per wall second.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

import navsafe


_UNIT_S = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def cpp_steps_per_s(build, num_envs, seconds):
    """(CPU-time, wall-time) env steps/s of BM_VecEnvRandom/<num_envs>."""
    exe = os.path.join(build, "bench", "navsafe-bench-sim")
    out = subprocess.run(
        [
            exe,
            f"--benchmark_filter=^BM_VecEnvRandom/{num_envs}$",
            f"--benchmark_min_time={seconds}",
            "--benchmark_format=json",
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    runs = json.loads(out)["benchmarks"]
    if not runs:
        sys.exit(f"{exe}: no BM_VecEnvRandom/{num_envs} (add the Arg to bench/sim_env_bench.cpp)")
    unit = _UNIT_S[runs[0]["time_unit"]]
    return (num_envs / (runs[0]["cpu_time"] * unit), num_envs / (runs[0]["real_time"] * unit))


def python_steps_per_s(num_envs, seconds):
    """(CPU-time, wall-time) env steps/s of make_vec().step with random actions."""
    env = navsafe.make_vec(profile="table1", variant="dz", num_envs=num_envs, seed=1)
    env.reset()
    rng = np.random.default_rng(7)
    lo = env.single_action_space.low.astype(np.float64)
    span = env.single_action_space.high.astype(np.float64) - lo
    actions = np.empty((num_envs, 2))

    def draw():  # uniform in the box, into one reused array
        rng.random(out=actions)
        np.multiply(actions, span, out=actions)
        return np.add(actions, lo, out=actions)

    # Warm-up, then as many batch steps as fit in `seconds` of CPU time.
    for _ in range(20):
        env.step(draw())
    steps = 0
    c0, t0 = time.process_time(), time.perf_counter()
    while True:
        for _ in range(50):
            env.step(draw())
        steps += 50
        cpu = time.process_time() - c0
        if cpu >= seconds:
            return steps * num_envs / cpu, steps * num_envs / (time.perf_counter() - t0)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--build", default="build")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--rounds", type=int, default=3)
    a = p.parse_args()
    cpp, py = [], []
    for r in range(a.rounds):
        cpp.append(cpp_steps_per_s(a.build, a.num_envs, a.seconds))
        py.append(python_steps_per_s(a.num_envs, a.seconds))
        print(
            f"round {r + 1}: CPU time: C++ {cpp[-1][0]:.0f}, Python {py[-1][0]:.0f}; "
            f"wall: C++ {cpp[-1][1]:.0f}, Python {py[-1][1]:.0f} env steps/s",
            file=sys.stderr,
        )
    med = lambda xs, k: statistics.median(x[k] for x in xs)  # noqa: E731
    print(f"| {a.num_envs} envs, table1 dz, random actions, 1 thread | env steps/s per CPU second "
          f"| env steps/s wall |")
    print("|---|---|---|")
    print(f"| C++ VecEnv::Step (BM_VecEnvRandom/{a.num_envs}) | {med(cpp, 0):,.0f} "
          f"| {med(cpp, 1):,.0f} |")
    print(f"| Python make_vec().step | {med(py, 0):,.0f} | {med(py, 1):,.0f} |")
    print(f"| Python / C++ | {100 * med(py, 0) / med(cpp, 0):.1f} % "
          f"| {100 * med(py, 1) / med(cpp, 1):.1f} % |")
    share = ", ".join(f"{100 * y[0] / x[0]:.1f} %" for x, y in zip(cpp, py))
    print(f"(medians of {a.rounds} alternating rounds; per round, CPU time: {share})")

if __name__ == "__main__":
    main()
