"""Sweeps: the grid is numpy.linspace, the draws are seeded and reproducible byte for byte, the
table is the command line's `points.csv` byte for byte, shards make up the whole, and a point
that cannot be designed is a row, not an error."""

import json
import threading
import time

import numpy as np
import pandas as pd
import pytest

import stiction
from stiction import InputError, Scenario, Sweep

from conftest import SMALL, read_csv_exact


def test_the_grid_is_linspace(small_file):
    sw = Sweep(small_file, {"drive.tm_error": (-0.3, 0.3, 7), "friction.static": (0.08, 0.12, 3)})
    assert sw.points == 21 and sw.keys == ["drive.tm_error", "friction.static"]
    t = sw.rows()
    assert len(t) == 21 * 2
    per_point = t[t["structure"] == "A"]
    a = np.repeat(np.linspace(-0.3, 0.3, 7), 3)  # the first key varies slowest
    b = np.tile(np.linspace(0.08, 0.12, 3), 7)
    assert np.array_equal(per_point["drive.tm_error"].to_numpy(), a)
    assert np.array_equal(per_point["friction.static"].to_numpy(), b)
    assert list(per_point["point"]) == list(range(21))


def test_the_table_is_points_csv_of_the_command_line(cli, small_file, tmp_path):
    params = ["drive.tm_error=-0.3:0.3:4", "friction.static=uniform:0.075:0.12"]
    cli("sweep", small_file, *sum((["--param", p] for p in params), []),
        "--samples", 3, "--seed", 9, "--out", tmp_path / "out", "--quiet")
    sw = Sweep(small_file, params, samples=3, seed=9)
    assert sw.to_csv() == (tmp_path / "out" / "points.csv").read_text()
    # pandas reads the same numbers back (shortest round-trip digits).
    back = read_csv_exact(tmp_path / "out" / "points.csv")
    t = sw.rows()
    assert np.array_equal(back["friction.static"], t["friction.static"].to_numpy())
    assert np.array_equal(back["iae"], t["iae"].to_numpy(), equal_nan=True)


def test_draws_are_reproducible_byte_for_byte_and_seeded(small_file):
    p = {"friction.static": ("uniform", 0.075, 0.12), "drive.tm_error": ("normal", 0.0, 0.1)}
    one = Sweep(small_file, p, samples=40, seed=3).to_csv()
    two = Sweep(small_file, p, samples=40, seed=3).to_csv()
    other = Sweep(small_file, p, samples=40, seed=4).to_csv()
    assert one == two
    assert one != other


def test_uniform_and_normal_draws_have_their_distribution():
    # The values alone (no run): a sweep whose every point is refused still records them. The
    # key is swept far outside its range so that each point is an `invalid` row at once.
    sc = Scenario.parse(_tiny_invalid())
    n = 4000
    sw = Sweep(sc, {"friction.static": ("uniform", -2.0, -1.0), "drive.tm_error": ("normal", 5.0, 2.0)},
               samples=n, seed=11)
    t = sw.rows(frame=False)
    a = t["structure"] == "A"
    u = t["friction.static"][a]
    g = t["drive.tm_error"][a]
    assert ((u >= -2.0) & (u < -1.0)).all()
    # Mean and standard deviation within 4.5 standard errors (a false failure ~1e-5).
    assert abs(u.mean() + 1.5) < 4.5 * (1 / np.sqrt(12)) / np.sqrt(n)
    assert abs(g.mean() - 5.0) < 4.5 * 2.0 / np.sqrt(n)
    assert abs(g.std() - 2.0) < 4.5 * 2.0 / np.sqrt(2 * n)
    assert set(t["status"]) == {"invalid"}


def _tiny_invalid():
    return SMALL


def test_shards_make_up_the_whole(small_file):
    sw = Sweep(small_file, {"drive.tm_error": (-0.2, 0.2, 10)})
    whole = sw.run()
    parts = pd.concat([sw.run(shard=(i, 3)) for i in (0, 1, 2)])
    parts = parts.sort_values(["point", "structure"], kind="stable").reset_index(drop=True)
    whole = whole.sort_values(["point", "structure"], kind="stable").reset_index(drop=True)
    pd.testing.assert_frame_equal(parts, whole)
    assert set(sw.run(shard=(1, 3))["point"]) == {1, 4, 7}
    with pytest.raises(InputError) as e:
        sw.run(shard=(3, 3))
    assert "shard" in e.value.message
    pd.testing.assert_frame_equal(sw.run(), sw.rows())


def test_an_impossible_or_refused_point_is_a_row(small_file):
    # tm_error <= -1 makes the design's TM non-positive: refused by the scenario's check.
    sw = Sweep(small_file, {"drive.tm_error": (-1.0, 0.0, 3)})
    t = sw.rows()
    first = t[t["point"] == 0]
    assert set(first["status"]) == {"invalid"}
    assert first["message"].str.contains("tm_error").all()
    assert first["iae"].isna().all()
    last = t[t["point"] == 2]
    assert set(last["status"]) == {"ok"}
    assert last["iae"].notna().all()


def test_metric_columns_are_typed():
    sc = Scenario.parse(_tiny_invalid())
    t = Sweep(sc, {"drive.tm_error": (0.0, 0.1, 2)}).rows()
    assert str(t["stick_phases"].dtype) == "Int64"
    assert str(t["limit_cycle"].dtype) == "boolean"
    assert t["iae"].dtype == np.float64
    assert list(t["status"].cat.categories) == ["ok", "invalid", "impossible", "failed"]


@pytest.mark.parametrize(
    "params, samples, key",
    [
        (["drive.nonsense=0:1:3"], None, "drive.nonsense"),
        (["drive.tm_error=0:1:0"], None, "drive.tm_error"),
        (["friction.static=uniform:1:0"], 10, "friction.static"),
        ({"drive.tm_error": (0, 1)}, None, "drive.tm_error"),
    ],
)
def test_bad_parameters_name_the_key(small_file, params, samples, key):
    with pytest.raises(InputError) as e:
        Sweep(small_file, params, samples=samples)
    assert e.value.key == key, e.value.message


def test_draws_need_samples(small_file):
    with pytest.raises(InputError) as e:
        Sweep(small_file, {"friction.static": ("uniform", 0.08, 0.1)})
    assert "samples" in e.value.message
    with pytest.raises(ValueError):
        Sweep(small_file, {"drive.tm_error": (0, 1, 11)}).rows(0, 12)


def test_the_gil_is_released_while_a_sweep_runs(small_file):
    sw = Sweep(small_file, {"drive.tm_error": (-0.3, 0.3, 1500)})

    def spin(seconds):
        n, end = 0, time.perf_counter() + seconds
        while time.perf_counter() < end:
            n += 1
        return n / seconds

    alone = spin(0.2)
    done = threading.Event()
    worker = threading.Thread(target=lambda: (sw.rows(), done.set()))
    n, t0 = 0, time.perf_counter()
    worker.start()
    while not done.is_set():
        n += 1
    elapsed = time.perf_counter() - t0
    worker.join()
    assert elapsed > 0.05, f"the sweep took {elapsed} s: too short to tell"
    # With the GIL held by the sweep this thread would not run until it returned; released, it
    # runs at a good part of its own rate (it shares two cores with the sweep's threads).
    assert n / elapsed > 0.1 * alone, (n / elapsed, alone, elapsed)


def test_sweeps_pickle(small_file):
    import pickle

    sw = Sweep(small_file, {"friction.static": ("uniform", 0.08, 0.1)}, samples=5, seed=2)
    back = pickle.loads(pickle.dumps(sw))
    assert back.to_csv() == sw.to_csv()


@pytest.mark.parametrize("metric", ["final_error", "limit_cycle", "stick_phases", "iae"])
def test_the_summary_is_the_command_lines(cli, tmp_path, metric):
    # An independent implementation (sorting, sequential sums in Python) of what the command
    # line computes while streaming (a radix selection over a spill file): equal exactly.
    from conftest import SMALL as text

    f = tmp_path / "s.toml"
    f.write_text(text)
    params = ["drive.tm_error=-0.5:0.5:5", "friction.static=uniform:0.0:0.12"]
    cli("sweep", f, *sum((["--param", p] for p in params), []), "--samples", 8,
        "--metric", metric, "--out", tmp_path / "out", "--quiet")
    expected = json.loads((tmp_path / "out" / "summary.json").read_text())["structures"]
    sw = Sweep(f, params, samples=8)
    assert sw.summary(metric=metric) == expected
    assert sw.summary(sw.rows(frame=False), metric) == expected
    assert sw.summary(sw.rows(frame=True), metric) == expected
    # Some draws fall below friction.coulomb (0.07): refused points, counted and named.
    assert expected[0]["status"]["invalid"] > 0
    assert expected[0]["first_failure"]["status"] == "invalid"


def test_write_streams_the_command_lines_files(cli, tmp_path):
    # points.csv, points.parquet and summary.json written by the package equal the command
    # line's byte for byte (the same library streams them), for a whole sweep and a shard.
    from conftest import SMALL as text

    f = tmp_path / "s.toml"
    f.write_text(text)
    params = ["drive.tm_error=-0.5:0.5:3", "friction.static=uniform:0.0:0.12"]
    args = sum((["--param", p] for p in params), []) + ["--samples", 3, "--metric", "iae", "--quiet"]
    cli("sweep", f, *args, "--out", tmp_path / "cli")
    cli("sweep", f, *args, "--shard", "1/2", "--out", tmp_path / "cli-shard")
    sw = Sweep(f, params, samples=3)
    summary = sw.write(tmp_path / "py", metric="iae")
    sw.write(tmp_path / "py-shard", metric="iae", shard=(1, 2))
    for a, b in [("cli", "py"), ("cli-shard", "py-shard")]:
        for name in ("points.csv", "points.parquet", "summary.json"):
            assert (tmp_path / a / name).read_bytes() == (tmp_path / b / name).read_bytes(), (a, name)
    assert summary == json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert summary["structures"] == sw.summary(metric="iae")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(InputError) as e:
        sw.write(tmp_path / "full")
    assert "empty" in e.value.message
