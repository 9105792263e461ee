#!/usr/bin/env python3
"""Write scipy's filter coefficients and outputs for the stiction-identify tests.

Output: crates/stiction-identify/tests/data/scipy_filters.json (committed: CI has no scipy).
Re-runnable and byte-stable: the input signal is a closed formula (no random generator), every
float is written by Python's shortest round-trip repr, and keys are in a fixed order.

    python3 scripts/make-identify-fixtures.py
"""

import json
import math
import os

import numpy as np
import scipy
from scipy import signal

OUT = os.path.join(
    os.path.dirname(os.path.abspath(__file__)),
    "..", "crates", "stiction-identify", "tests", "data", "scipy_filters.json",
)


def test_signal(n):
    """Sines, a square wave and a deterministic pseudo-noise, 1 kHz sampling."""
    x = []
    for k in range(n):
        t = k / 1000.0
        noise = ((k * 7919) % 101) / 50.0 - 1.0
        square = 1.0 if math.sin(2.0 * math.pi * 5.0 * t) >= 0.0 else -1.0
        x.append(
            math.sin(2.0 * math.pi * 3.0 * t)
            + 0.5 * math.sin(2.0 * math.pi * 47.0 * t + 0.3)
            + 0.2 * square
            + 0.1 * noise
            + 0.05 * t
        )
    return x


def floats(a):
    return [float(v) for v in np.asarray(a, dtype=float).ravel()]


def sos_rows(sos):
    return [floats(row) for row in sos]


def main():
    x = test_signal(1000)
    xa = np.array(x)
    butter = []
    for order in [1, 2, 3, 4, 5, 6, 8, 11, 16]:
        for cutoff_hz, fs in [(100.0, 1000.0), (10.0, 1000.0), (250.0, 1000.0),
                              (450.0, 1000.0), (3.0, 2000.0), (1234.5, 8000.0)]:
            sos = signal.butter(order, cutoff_hz, fs=fs, output="sos")
            butter.append({"order": order, "cutoff_hz": cutoff_hz, "fs": fs,
                           "sos": sos_rows(sos)})
    cheby1 = []
    for order, rp, wn in [(8, 0.05, 0.8 / 2), (8, 0.05, 0.8 / 3), (8, 0.05, 0.8 / 4),
                          (8, 0.05, 0.8 / 5), (8, 0.05, 0.8 / 10), (8, 0.05, 0.8 / 13),
                          (1, 1.0, 0.3), (3, 1.0, 0.3), (4, 0.5, 0.6), (5, 3.0, 0.05),
                          (7, 0.1, 0.9)]:
        sos = signal.cheby1(order, rp, wn, output="sos")
        cheby1.append({"order": order, "ripple_db": rp, "wn": wn, "sos": sos_rows(sos)})
    filtfilt = []
    for kind, order, a, b in [("butter", 4, 100.0, 1000.0), ("butter", 3, 50.0, 1000.0),
                              ("butter", 1, 20.0, 1000.0), ("butter", 8, 200.0, 1000.0),
                              ("cheby1", 8, 0.05, 0.08), ("cheby1", 5, 3.0, 0.05)]:
        if kind == "butter":
            sos = signal.butter(order, a, fs=b, output="sos")
        else:
            sos = signal.cheby1(order, a, b, output="sos")
        filtfilt.append({"kind": kind, "order": order, "a": a, "b": b,
                         "sosfilt": floats(signal.sosfilt(sos, xa)),
                         "sosfiltfilt": floats(signal.sosfiltfilt(sos, xa))})
    # The shortest signal sosfiltfilt accepts: padlen + 1 samples.
    sos4 = signal.butter(4, 100.0, fs=1000.0, output="sos")
    short = xa[:16]
    decimate = []
    for q in [2, 3, 4, 10]:
        decimate.append({"q": q, "y": floats(signal.decimate(xa, q, ftype="iir",
                                                              zero_phase=True))})
    data = {
        "generator": "scripts/make-identify-fixtures.py",
        "scipy_version": scipy.__version__,
        "signal": floats(xa),
        "butter": butter,
        "cheby1": cheby1,
        "filtfilt": filtfilt,
        "short_butter4_100_1000": {"x": floats(short),
                                   "y": floats(signal.sosfiltfilt(sos4, short))},
        "decimate": decimate,
    }
    with open(OUT, "w", encoding="ascii") as f:
        json.dump(data, f, separators=(",", ":"))
        f.write("\n")


if __name__ == "__main__":
    main()
