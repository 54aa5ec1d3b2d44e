"""The catch of thesis sec. 3.5.1 from Python: run it, print its events, and draw
three panels — the movement's intention and CoS nodes, the perceptual field as a
kymograph, the arm's command against the ball's catch point.

    pip install matplotlib
    python python/examples/catch.py [out.png]
"""

import pathlib
import sys

import dfc

REPO = pathlib.Path(__file__).resolve().parents[2]


def main(out="catch.png"):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan = dfc.compile(REPO / "architectures" / "catching.toml")
    run = plan.run(world="catching", scenario="success", seed=1)
    for e in run.events:
        if e["source"] == "world" or e["source"].startswith("mtc."):
            print(f"t = {e['t']:.3f} s  {e['source']}  {e['event']}")

    t, ch = run.t, run.channels
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for name in ("mtc.int", "mtc.cos"):
        if name in ch:
            ax[0].plot(t, ch[name], label=name)
    ax[0].axhline(0, ls="--", c="grey", lw=0.8)
    ax[0].set_ylabel("u")
    ax[0].legend()
    field = next(n for n in ch if ch[n].ndim == 2)
    x = run.positions(field)
    ax[1].imshow(ch[field].T, aspect="auto", origin="lower", cmap="RdBu_r",
                 extent=(t[0], t[-1], x[0], x[-1]), vmin=-8, vmax=8)
    ax[1].set_ylabel(field)
    ax[2].plot(t, ch["arm.x_cmd"], label="arm.x_cmd")
    ax[2].plot(t, ch["ball.catch_point"], label="ball.catch_point")
    ax[2].set_xlabel("t [s]")
    ax[2].set_ylabel("m")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(out)
    print(f"figure: {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
