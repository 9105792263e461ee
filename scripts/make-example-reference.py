#!/usr/bin/env python3
"""Writes examples/axis/reference.csv: the position reference of the example runs.

Trapezoidal speed profiles (bang-bang accelerations of 2 m/s^2, the excitation IDIM-LS wants:
the acceleration phases excite the mass, the constant-speed phases the friction and offset) at
seven speeds from 2 mm/s to 0.2 m/s, both directions, with 0.5 s dwells; the table holds a row
every millisecond during the acceleration phases (where the position is quadratic) and the ends
of the constant-speed phases (where it is linear). Standard library only; re-running gives the
same bytes.
"""
import math
import os

ACC = 2.0
T = 1e-3


def move(t, q, dist, vmax):
    s = 1.0 if dist > 0 else -1.0
    d = abs(dist)
    ta = vmax / ACC
    if ACC * ta * ta > d:
        ta = math.sqrt(d / ACC)
        vmax = ACC * ta
    tc = (d - ACC * ta * ta) / vmax
    rows = []
    na = int(round(ta / T))
    for k in range(1, na + 1):
        tt = k * T
        rows.append((t + tt, q + s * 0.5 * ACC * tt * tt))
    # constant speed: its end only
    rows.append((t + ta + tc, q + s * (0.5 * ACC * ta * ta + vmax * tc)))
    for k in range(1, na + 1):
        tt = ta + tc + k * T
        r = 2 * ta + tc - tt
        rows.append((t + tt, q + s * (d - 0.5 * ACC * r * r)))
    return rows, t + 2 * ta + tc, q + dist


def main():
    rows = [(0.0, 0.0), (1.0, 0.0)]
    t, q = 1.0, 0.0
    for v in [0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2]:
        d = min(0.06, v * 1.2 + v * v / ACC)
        for s in (1.0, -1.0):
            r, t, q = move(t, q, s * d, v)
            rows += r
            t += 0.5
            rows.append((t, q))
    assert t < 24.0, t
    rows.append((25.0, q))
    out = os.path.join(os.path.dirname(__file__), "..", "examples", "axis", "reference.csv")
    with open(out, "w", newline="\n") as f:
        f.write("# position reference of the example runs (m): scripts/make-example-reference.py\n")
        f.write("t,position\n")
        last = -1.0
        for a, b in rows:
            a = round(a, 9)
            if a <= last:
                continue
            last = a
            f.write(f"{a:.9g},{b:.12g}\n")


if __name__ == "__main__":
    main()
