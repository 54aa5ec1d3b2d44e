"""Shared fixtures: the repository, the `dfc` binary the command-line comparisons
run (DFC_BIN, else target/debug/dfc, which `cargo test` and
scripts/python-tests.sh build), and small worlds written in Python."""

import math
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def repo():
    return REPO


@pytest.fixture(scope="session")
def dfc_bin():
    path = pathlib.Path(os.environ.get("DFC_BIN", REPO / "target" / "debug" / "dfc"))
    if not path.exists():
        pytest.fail(f"{path} not found: build it with `cargo build --bin dfc` or set DFC_BIN")
    return path


@pytest.fixture(scope="session")
def cli(dfc_bin):
    def run(*args, check=True):
        r = subprocess.run(
            [str(dfc_bin), *map(str, args)], capture_output=True, text=True, cwd=REPO
        )
        if check and r.returncode != 0:
            raise AssertionError(f"dfc {' '.join(map(str, args))} failed:\n{r.stderr}")
        return r

    return run


@pytest.fixture(scope="session")
def catching(repo):
    return repo / "architectures" / "catching.toml"


@pytest.fixture(scope="session")
def reach(repo):
    return repo / "python" / "examples" / "reach.toml"


class PointMass:
    """A point mass on a line that follows its position command with a time
    constant `tau`, and a target it is to reach."""

    def __init__(self, target=0.4, x=-0.3, tau=0.1):
        self.target, self.x, self.tau = target, x, tau
        self.cmd = x
        self.t = 0.0
        self.pending = []
        self.arrived = False

    def ports(self):
        return {
            "sensors": {"target.x": "m", "mass.x": "m"},
            "motors": {"mass.x_cmd": "m"},
        }

    def sense(self, t):
        return {"target.x": self.target, "mass.x": self.x}

    def act(self, t, motors):
        self.cmd = motors["mass.x_cmd"]

    def advance(self, dt):
        self.x += (self.cmd - self.x) * dt / self.tau
        self.t += dt
        if not self.arrived and abs(self.x - self.target) < 0.005:
            self.arrived = True
            self.pending.append(("arrived", f"x={self.x:.4f}"))

    def events(self):
        out, self.pending = self.pending, []
        return out


@pytest.fixture
def point_mass():
    return PointMass


def nan():
    return math.nan
