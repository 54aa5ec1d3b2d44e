"""An architecture driving a small world written in Python: a point mass on a
line reaching a target (python/examples/reach.toml), first as a batch run, then
in a loop of our own with dfc.Simulation, the target moved half-way.

    python python/examples/gym_world.py
"""

import pathlib

import dfc

HERE = pathlib.Path(__file__).resolve().parent


class PointMass:
    """The World interface: ports(), sense(t), act(t, motors), advance(dt),
    and optionally events()."""

    def __init__(self, target=0.4, x=-0.3, tau=0.1):
        self.target, self.x, self.tau, self.cmd = target, x, tau, x
        self.pending, self.arrived = [], False

    def ports(self):
        return {"sensors": {"target.x": "m", "mass.x": "m"}, "motors": {"mass.x_cmd": "m"}}

    def sense(self, t):
        return {"target.x": self.target, "mass.x": self.x}

    def act(self, t, motors):
        self.cmd = motors["mass.x_cmd"]

    def advance(self, dt):
        self.x += (self.cmd - self.x) * dt / self.tau
        if not self.arrived and abs(self.x - self.target) < 0.005:
            self.arrived = True
            self.pending.append(("arrived", f"x={self.x:.3f}"))

    def events(self):
        out, self.pending = self.pending, []
        return out


def main():
    plan = dfc.compile(HERE / "reach.toml")

    # Batch: dfc steps the world, one Python call per method and step.
    world = PointMass()
    run = plan.run(world=world, duration=3.0, seed=1)
    for e in run.events:
        print(f"t = {e['t']:.2f} s  {e['source']}  {e['event']}  {e['detail']}")
    print(f"mass at {world.x:.3f} m (target 0.4 m); goal readout {run.channels['goal'][-1]:.3f} m")

    # Step-wise: our loop, our world; the target jumps at 1.5 s.
    world = PointMass()
    sim = dfc.Simulation(plan, seed=1)
    while sim.t < 3.0:
        if sim.t >= 1.5:
            world.target = -0.2
        sim.set_sensors(world.sense(sim.t))
        world.act(sim.t, sim.step())
        world.advance(sim.dt)
    print(f"after the jump: mass at {world.x:.3f} m (target -0.2 m), arrived node u = {sim.read('arrived'):.2f}")


if __name__ == "__main__":
    main()
