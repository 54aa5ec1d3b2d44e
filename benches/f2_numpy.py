"""Workload F2 (benches/workloads/f2_100x100.toml) in NumPy with FFT convolution:
the peer `cargo bench --bench steps -- field2d` is measured against.

    python benches/f2_numpy.py bench [N]    # steps per CPU-second, noise on
    python benches/f2_numpy.py state N      # the state after N steps, noise off, as JSON

Eq. 2.6 with dfc's conventions: u += dt/tau (-u + h + w*f - c_inh sum f + s)
+ sqrt(dt)/tau noise N(0,1); the kernel 8 exp(-d^2/2 sigma^2) per axis (sigma 5,
25 samples each side, not normalised), zero ends (the transform is padded to 150
samples per axis, so nothing wraps onto the field), f = 1/(1 + exp(-4u)).
"""
import json
import sys
import time

import numpy as np

N, L, HALF = 100, 150, 25
DT, TAU, H, C_INH, NOISE = 0.01, 0.1, -5.0, 0.5, 0.1
d = np.arange(-HALF, HALF + 1, dtype=float)
g = np.exp(-d * d / (2 * 5.0 * 5.0))
kernel = 8.0 * np.outer(g, g)
kpad = np.zeros((L, L))
for i, di in enumerate(range(-HALF, HALF + 1)):
    for j, dj in enumerate(range(-HALF, HALF + 1)):
        kpad[di % L, dj % L] = kernel[i, j]
K = np.fft.rfft2(kpad)
x = np.arange(N, dtype=float)
s = 6.0 * np.outer(np.exp(-((x - 30.0) ** 2) / 32.0), np.exp(-((x - 60.0) ** 2) / 32.0))
buf = np.zeros((L, L))


def step(u, rng):
    with np.errstate(over="ignore"):  # exp(-4u) = inf far below rest: f = 0
        f = 1.0 / (1.0 + np.exp(-4.0 * u))
    buf[:N, :N] = f
    conv = np.fft.irfft2(np.fft.rfft2(buf) * K, s=(L, L))[:N, :N]
    u = u + DT / TAU * (-u + H + conv - C_INH * f.sum() + s)
    if rng is not None:
        u = u + np.sqrt(DT) / TAU * NOISE * rng.standard_normal((N, N))
    return u


if sys.argv[1] == "state":
    u = np.full((N, N), H)
    for _ in range(int(sys.argv[2])):
        u = step(u, None)
    print(json.dumps(u.ravel().tolist()))
else:
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 2000
    rng = np.random.default_rng(1)
    u = np.full((N, N), H)
    for _ in range(100):
        u = step(u, rng)
    c0, t0 = time.process_time(), time.time()
    for _ in range(steps):
        u = step(u, rng)
    cpu, wall = time.process_time() - c0, time.time() - t0
    print(f"numpy/f2/100x100 fft {steps / cpu:.0f} steps/s cpu {steps / wall:.0f} steps/s wall")
