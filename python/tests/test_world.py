import math

import numpy as np
import pytest

import dfc


def test_a_python_world_is_driven_to_the_target(reach, point_mass):
    plan = dfc.compile(reach)
    world = point_mass(target=0.4, x=-0.3)
    run = plan.run(world=world, duration=3.0, seed=1)
    assert run.steps == 300
    assert abs(world.x - 0.4) < 0.02, world.x
    assert abs(run.channels["goal"][-1] - 0.4) < 0.02
    assert run.channels["mass.x"][0] == -0.3
    assert run.metadata["world"] == "PointMass"
    arrived = [e for e in run.events if e["source"] == "world" and e["event"] == "arrived"]
    assert len(arrived) == 1 and 0.3 < arrived[0]["t"] < 3.0
    on = [e for e in run.events if e["source"] == "arrived" and e["event"] == "on"]
    assert on, "the arrived node turns on"


def test_step_wise_simulation_gives_the_numbers_of_a_run(reach, point_mass):
    plan = dfc.compile(reach)
    run = plan.run(world=point_mass(), duration=0.5, seed=7)
    world = point_mass()
    sim = dfc.Simulation(plan, seed=7)
    goal = []
    for _ in range(50):
        sim.set_sensors(world.sense(sim.t))
        motors = sim.step()
        world.act(sim.t, motors)
        world.advance(sim.dt)
        goal.append(sim.read("goal"))
    assert np.array_equal(np.array(goal), run.channels["goal"])
    assert np.array_equal(sim.read("target"), run.channels["target"][-1])
    assert sim.steps == 50 and math.isclose(sim.t, 0.5)
    assert sim.motors() == {"mass.x_cmd": goal[-1]}


def test_simulation_errors(reach):
    plan = dfc.compile(reach)
    sim = dfc.Simulation(plan)
    with pytest.raises(KeyError, match="did you mean `target.x`"):
        sim.set_sensors({"target.y": 1.0})
    with pytest.raises(KeyError, match="no element or port"):
        sim.read("nothing")
    with pytest.raises(TypeError, match="must be a number"):
        sim.set_sensors({"target.x": "far"})
    # Never set: no reading; the policy holds 5 steps, the 6th stops.
    sim.step(5)
    with pytest.raises(dfc.RunError) as e:
        sim.step()
    assert e.value.kind == "stale-sensor" and e.value.step == 5


class Raising:
    def __init__(self, base, at):
        self.base, self.at, self.k = base, at, 0

    def ports(self):
        return self.base.ports()

    def sense(self, t):
        if self.k == self.at:
            raise ValueError("the sensor broke")
        return self.base.sense(t)

    def act(self, t, motors):
        self.base.act(t, motors)

    def advance(self, dt):
        self.k += 1
        self.base.advance(dt)


def test_a_world_that_raises_stops_the_run_with_the_step(reach, point_mass):
    plan = dfc.compile(reach)
    with pytest.raises(dfc.WorldError) as e:
        plan.run(world=Raising(point_mass(), at=7), duration=1.0)
    err = e.value
    assert isinstance(err, dfc.RunError)
    assert err.method == "sense" and err.step == 7 and err.port is None
    assert isinstance(err.__cause__, ValueError) and "the sensor broke" in str(err)
    assert len(err.run.t) == 7


class NanAfter:
    def __init__(self, base, at, port):
        self.base, self.at, self.port, self.k = base, at, port, 0

    def ports(self):
        return self.base.ports()

    def sense(self, t):
        s = self.base.sense(t)
        if self.k >= self.at:
            s[self.port] = float("nan")
        return s

    def act(self, t, motors):
        self.base.act(t, motors)

    def advance(self, dt):
        self.k += 1
        self.base.advance(dt)


def test_nan_from_python_stops_the_run_as_from_a_rust_world(reach, point_mass, tmp_path):
    plan = dfc.compile(reach)
    with pytest.raises(dfc.RunError) as e:
        plan.run(world=NanAfter(point_mass(), at=10, port="mass.x"), duration=1.0)
    py = e.value
    assert not isinstance(py, dfc.WorldError)
    assert py.kind == "stale-sensor" and py.element == "mass.x"
    # The same NaN from the null world (a Rust world) stops at the same step.
    scenario = tmp_path / "nan.toml"
    scenario.write_text('["target.x"]\npoints = [[0.0, 0.4]]\n["mass.x"]\npoints = [[0.0, -0.3], [0.095, -0.3], [0.1, nan]]\n')
    with pytest.raises(dfc.RunError) as e:
        plan.run(world="null", scenario=str(scenario), duration=1.0)
    assert (e.value.kind, e.value.element, e.value.step) == (py.kind, py.element, py.step)
    assert py.step == 10 + 5


class MissingPort:
    def __init__(self, drop_from):
        self.drop_from = drop_from

    def ports(self):
        sensors = {"target.x": "m", "mass.x": "m"}
        if self.drop_from == "ports":
            del sensors["mass.x"]
        return {"sensors": sensors, "motors": {"mass.x_cmd": "m"}}

    def sense(self, t):
        if self.drop_from == "sense" and t > 0.02:
            return {"target.x": 0.1}
        return {"target.x": 0.1, "mass.x": 0.0}

    def act(self, t, motors):
        pass

    def advance(self, dt):
        pass


def test_a_missing_port_is_named(reach):
    plan = dfc.compile(reach)
    with pytest.raises(dfc.SetupError, match="mass.x"):
        plan.run(world=MissingPort("ports"), duration=0.1)
    with pytest.raises(dfc.WorldError) as e:
        plan.run(world=MissingPort("sense"), duration=0.1)
    assert e.value.port == "mass.x" and e.value.method == "sense" and e.value.step == 3
    assert "no value for this sensor" in str(e.value)


def test_bad_world_objects_are_refused_clearly(reach):
    plan = dfc.compile(reach)

    class NoAdvance:
        def ports(self):
            return {"sensors": {}, "motors": {}}

        def sense(self, t):
            return {}

        def act(self, t, m):
            pass

    with pytest.raises(dfc.SetupError, match="no advance"):
        plan.run(world=NoAdvance())

    class BadPorts(NoAdvance):
        def advance(self, dt):
            pass

        def ports(self):
            return {"sensors": ["target.x"], "motors": {}}

    with pytest.raises(dfc.SetupError, match="unit"):
        plan.run(world=BadPorts())

    class NotADict(BadPorts):
        def ports(self):
            return {"sensors": {"target.x": "m", "mass.x": "m"}, "motors": {"mass.x_cmd": "m"}}

        def sense(self, t):
            return [1.0, 2.0]

    with pytest.raises(dfc.WorldError, match="must return a dict"):
        plan.run(world=NotADict(), duration=0.1)

    class Words(NotADict):
        def sense(self, t):
            return {"target.x": "far", "mass.x": 0.0}

    with pytest.raises(dfc.WorldError) as e:
        plan.run(world=Words(), duration=0.1)
    assert e.value.port == "target.x" and "not a number" in str(e.value)
    with pytest.raises(dfc.SetupError, match="Python sets itself up"):
        plan.run(world=Words(), scenario="success")
