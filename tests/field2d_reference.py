"""An independent NumPy implementation of tests/arch/field2d_projection.toml.

Eq. 2.6 over two axes with the 2-D kernel built whole (the outer product of the
per-axis Gaussians, not applied axis by axis) and convolved by explicit shifts;
projections as the architecture's comments say; eq. 2.9 for the node; eq. 3.10
by its exact step for frozen f. Euler steps, noise off. Prints the state after
each of the steps named on the command line as one JSON object per line.
"""

import json
import math
import sys

import numpy as np

DT = 0.01


def axis(lo, hi, n):
    return np.linspace(lo, hi, n), (hi - lo) / (n - 1)


X, DX = axis(0.0, 1.0, 41)
HUE, DHUE = axis(0.0, 1.0, 30)
POS, DPOS = axis(0.0, 1.0, 21)


def sigmoid(u, beta=4.0, x0=0.0):
    return 1.0 / (1.0 + np.exp(-beta * (u - x0)))


def taps(sigma, n, circular):
    half = math.ceil(5.0 * sigma)
    half = min(half, (n - 1) // 2 if circular else n - 1)
    d = np.arange(-half, half + 1, dtype=float)
    w = np.exp(-d * d / (2.0 * sigma * sigma))
    return d.astype(int), w / w.sum()


def gauss(n, c, sigma, circular):
    d = np.abs(np.arange(n) - c)
    if circular:
        d = np.mod(d, n)
        d = np.minimum(d, n - d)
    return np.exp(-d * d / (2.0 * sigma * sigma))


# scene: kernel c_exc 4 (normalised as a whole), sigma x 3, hue 2; c_inh 0.02.
dx_off, wx = taps(3.0, 41, False)
dh_off, wh = taps(2.0, 30, True)
K = 4.0 * np.outer(wx, wh)


def lateral_scene(f):
    out = np.zeros_like(f)
    for i, di in enumerate(dx_off):
        # zero ends along x: out[a] += K f[a - di]
        shifted = np.zeros_like(f)
        if di >= 0:
            shifted[di:, :] = f[: f.shape[0] - di, :]
        else:
            shifted[:di, :] = f[-di:, :]
        for j, dj in enumerate(dh_off):
            out += K[i, j] * np.roll(shifted, dj, axis=1)
    return out - 0.02 * f.sum()


d_sp, w_sp = taps(2.0, 21, False)
W_SP = 2.0 * w_sp


def lateral_space(f):
    out = np.zeros_like(f)
    for k, d in enumerate(d_sp):
        s = np.zeros_like(f)
        if d >= 0:
            s[d:] = f[: len(f) - d]
        else:
            s[:d] = f[-d:]
        out += W_SP[k] * s
    return out


scene_in = 5.0 * np.outer(
    gauss(41, (0.3 - 0.0) / DX, 2.0, False), gauss(30, (0.8 - 0.0) / DHUE, 3.0, True)
) + 1.5 * np.outer(np.ones(41), gauss(30, 0.2 / DHUE, 0.1 / DHUE, True))
colour_in = 3.0 * gauss(30, 0.5 / DHUE, 2.0, True)

u_scene = np.full((41, 30), -3.0)
u_space = np.full(21, -2.0)
u_colour = np.full(30, -2.0)
u_seen = -1.0
r_where, r_which = 0.5, 0.5

wanted = sorted(int(a) for a in sys.argv[1:])
for step in range(1, wanted[-1] + 1):
    f_scene = sigmoid(u_scene)
    f_space = sigmoid(u_space)
    f_colour = sigmoid(u_colour)
    s = f_scene.sum()

    d_scene = -u_scene - 3.0 + lateral_scene(f_scene) + scene_in + 1.0 * f_colour[None, :]
    to_space = np.interp(POS, X, f_scene.sum(axis=1))
    d_space = -u_space - 2.0 + lateral_space(f_space) + 0.1 * to_space
    d_colour = -u_colour - 2.0 + colour_in + 0.5 * f_scene.max(axis=0)
    d_seen = -u_seen - 1.0 + 0.01 * s

    u_scene = u_scene + DT / 0.05 * d_scene
    u_space = u_space + DT / 0.05 * d_space
    u_colour = u_colour + DT / 0.1 * d_colour
    u_seen = u_seen + DT / 0.05 * d_seen
    for name, tau, pos, mass in (
        ("where", 1.0, X, f_scene.sum(axis=1)),
        ("which", 0.5, HUE, f_scene.sum(axis=0)),
    ):
        x_inf = (pos * mass).sum() / mass.sum()
        old = r_where if name == "where" else r_which
        new = x_inf + (old - x_inf) * math.exp(-DT * mass.sum() / tau)
        if name == "where":
            r_where = new
        else:
            r_which = new
    if step in wanted:
        print(
            json.dumps(
                {
                    "step": step,
                    "scene": u_scene.ravel().tolist(),
                    "space": u_space.tolist(),
                    "colour": u_colour.tolist(),
                    "seen": u_seen,
                    "readouts": [r_where, r_which],
                }
            )
        )
