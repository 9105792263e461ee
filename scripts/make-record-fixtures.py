#!/usr/bin/env python3
"""Writes the lab-record test fixtures of stiction-workbench with an independent writer
(scipy.io.savemat, numpy), into crates/stiction-workbench/tests/workbench/data/:

  record.mat             the record, MAT-file level 5, uncompressed (do_compression=False)
  record-compressed.mat  the same, every variable zlib-compressed (miCOMPRESSED)
  record.csv             the same vector columns and the scalar as CSV ('%.17g': round-trips)
  record-lengths.mat     `reference` one sample shorter than the time column

The record: n = 1001 samples at 1 ms, t = arange(n) * 1e-3, and with k = arange(n):

  position  = (k % 250) / 1024                    double, exact
  reference = 0.25 for k >= 100, else 0           double, exact
  control   = sin(2 pi 5 t)                       double (compared to 1e-15 relative)
  counts    = 7 k % 2001 - 1000                   int16
  encoder   = 1000 k - 500000                     int32
  current   = k / 8                               single, exact
  injected  = ((k % 16) - 8) / 4                  double, a 1 x n row vector, exact
  force_gain = 12.5                               1 x 1 double
  gains     = arange(9).reshape(3, 3)             3 x 3 double matrix
  note      = 'axis 1 friction test'              char
  setup     = {'axis': 1.0, 'drive': 'x'}         struct
  channels  = {'position', 'control'}             cell

Re-runnable with byte-identical output: savemat writes the date into the 116-byte text field of
the MAT-file header; this script overwrites that field with a fixed text after writing (the
header's other bytes, the subsystem offset, version and endian indicator, are left as written).
The compressed file is byte-identical for the same zlib version. CI does not run this script: the
generated files are committed. Requires numpy and scipy.
"""

import csv
import os

import numpy as np
import scipy.io

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "crates", "stiction-workbench", "tests", "workbench", "data")
HEADER = b"MATLAB 5.0 MAT-file, written by scripts/make-record-fixtures.py (scipy.io.savemat)"

N = 1001


def record():
    k = np.arange(N)
    t = k * 1e-3
    return {
        "t": t,
        "position": (k % 250) / 1024.0,
        "reference": np.where(k >= 100, 0.25, 0.0),
        "control": np.sin(2.0 * np.pi * 5.0 * t),
        "counts": (7 * k % 2001 - 1000).astype(np.int16),
        "encoder": (1000 * k - 500000).astype(np.int32),
        "current": (k / 8.0).astype(np.float32),
        "injected": (((k % 16) - 8) / 4.0).reshape(1, N),
        "force_gain": 12.5,
        "gains": np.arange(9.0).reshape(3, 3),
        "note": "axis 1 friction test",
        "setup": {"axis": 1.0, "drive": "x"},
        "channels": np.array(["position", "control"], dtype=object),
    }


def save_mat(name, data, compress):
    path = os.path.join(OUT, name)
    scipy.io.savemat(path, data, format="5", do_compression=compress, oned_as="column")
    with open(path, "r+b") as f:
        f.write(HEADER.ljust(116, b" "))


def save_csv(name, data):
    cols = ["t", "position", "reference", "control", "counts", "encoder", "current", "injected"]
    with open(os.path.join(OUT, name), "w", newline="") as f:
        f.write("# A lab record of stiction's tests (scripts/make-record-fixtures.py).\n")
        f.write("# force_gain = %.17g\n" % data["force_gain"])
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        vals = [np.asarray(data[c], dtype=np.float64).reshape(-1) for c in cols]
        for row in zip(*vals):
            w.writerow(["%.17g" % v for v in row])


def main():
    os.makedirs(OUT, exist_ok=True)
    data = record()
    save_mat("record.mat", data, False)
    save_mat("record-compressed.mat", data, True)
    save_csv("record.csv", data)
    short = dict(data)
    short["reference"] = data["reference"][: N - 1]
    save_mat("record-lengths.mat", short, False)


if __name__ == "__main__":
    main()
