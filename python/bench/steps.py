"""Steps per second from Python (docs/python.md, "Speed"); a benchmark, not a test.

    DFC_PY_PROFILE=release scripts/python-tests.sh -k nothing   # a release wheel
    cargo build --release
    target/python-venv/bin/python python/bench/steps.py [--dfc target/release/dfc]

1. the catching architecture against a trivial world written in Python (the
   catching world's ports, constant values): three Python calls a step;
2. the same architecture against the catching world in a batch `Plan.run`
   (recording nothing, and recording every channel into memory), against
   `dfc run` of the same length (without and with --out).
"""

import argparse
import pathlib
import subprocess
import time

import dfc

REPO = pathlib.Path(__file__).resolve().parents[2]
ARCH = REPO / "architectures" / "catching.toml"


class Trivial:
    def __init__(self, plan):
        self.units = {"sensors": plan.sensors, "motors": plan.motors}
        self.s = {k: 0.0 for k in plan.sensors}

    def ports(self):
        return self.units

    def sense(self, t):
        return self.s

    def act(self, t, motors):
        pass

    def advance(self, dt):
        pass


def best(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dfc", default=str(REPO / "target" / "release" / "dfc"))
    ap.add_argument("--duration", type=float, default=500.0)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    plan = dfc.compile(ARCH)
    steps = round(a.duration / plan.dt)
    # The first simulation of a process measures the convolution crossover.
    plan.run(world="catching", duration=1.0, record=[])

    w = best(lambda: plan.run(world=Trivial(plan), duration=a.duration, record=[]), a.repeat)
    print(f"Python world (trivial), {steps} steps: {steps / w:,.0f} steps/s")

    b = best(lambda: plan.run(world="catching", duration=a.duration, seed=1, record=[]), a.repeat)
    print(f"Plan.run(world='catching', record=[]): {steps / b:,.0f} steps/s ({b:.3f} s)")
    r = best(lambda: plan.run(world="catching", duration=a.duration, seed=1), a.repeat)
    print(f"Plan.run(world='catching') recording every channel: {steps / r:,.0f} steps/s ({r:.3f} s)")

    def cli(*extra):
        subprocess.run([a.dfc, "run", str(ARCH), "--world", "catching", "--seed", "1",
                        "--duration", str(a.duration), *extra], check=True,
                       capture_output=True)

    c = best(cli, a.repeat)
    print(f"dfc run (no trace): {steps / c:,.0f} steps/s ({c:.3f} s, process included); Plan.run / dfc run = {b / c:.3f}")
    out = "/tmp/dfc-bench.mcap"
    co = best(lambda: cli("--out", out), a.repeat)
    print(f"dfc run --out: {steps / co:,.0f} steps/s ({co:.3f} s); Plan.run recording / dfc run --out = {r / co:.3f}")


if __name__ == "__main__":
    main()
