#!/usr/bin/env python3
"""The exp polynomial of src/runtime/math.rs, and its error.

A Chebyshev fit of degree 10 to e^r on |r| <= ln2/2 (50 digits), then the relative
error with the coefficients rounded to f64. Needs mpmath.
"""
import mpmath as mp

mp.mp.dps = 50
a = mp.log(2) / 2
poly, err = mp.chebyfit(mp.exp, [-a, a], 11, error=True)
cs = [float(c) for c in poly]
worst = 0
for i in range(4001):
    r = float(-a + 2 * a * i / 4000)
    p = mp.mpf(0)
    for c in cs:
        p = p * r + c
    worst = max(worst, abs(p / mp.exp(r) - 1))
print("exp, degree 10, highest first:", cs)
print("  fit error", mp.nstr(err, 3), "relative error with f64 coefficients", mp.nstr(worst, 3))
