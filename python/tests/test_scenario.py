"""Scenarios, designs, runs and comparisons: the package gives what the command line gives, built
by the same library from the same file (numbers compared exactly: the command line writes
shortest round-trip digits)."""

import json
import math

import numpy as np
import pandas as pd
import pytest

import stiction
from stiction import InputError, Scenario

from conftest import SMALL, read_csv_exact


def test_builtin_names_are_the_shipped_files(root):
    shipped = {p.name for p in (root / "scenarios").glob("*.toml")}
    assert set(stiction.builtin_names()) <= shipped
    assert "low-speed.toml" in stiction.builtin_names()


def test_load_parse_and_builtin_give_the_same_scenario(root):
    a = Scenario.load(root / "scenarios" / "low-speed.toml")
    b = Scenario.builtin("low-speed")
    c = Scenario.parse((root / "scenarios" / "low-speed.toml").read_text())
    assert a.name == b.name == c.name == "low constant speed (stick-slip)"
    assert a.structures == b.structures == c.structures
    assert a.mode == "speed" and a.duration == 2.0 and a.headline == "speed_ripple_rms"
    assert a.design() == b.design() == c.design()


def test_design_equals_the_command_line(cli, root):
    f = root / "scenarios" / "position-step.toml"
    expected = json.loads(cli("design", f, "--json").stdout)
    got = Scenario.load(f).design()
    assert list(got) == [s["name"] for s in expected["structures"]]
    for s in expected["structures"]:
        assert got[s["name"]] == s


def test_simulate_equals_the_command_line_sample_for_sample(cli, root, tmp_path):
    f = root / "scenarios" / "low-speed.toml"
    cli("simulate", f, "--out", tmp_path / "out", "--quiet")
    sc = Scenario.load(f)
    runs = sc.simulate()
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert [s["name"] for s in metrics["structures"]] == list(runs)
    for s in metrics["structures"]:
        df = runs[s["name"]]
        assert df.attrs["metrics"] == s["metrics"]
        slug = s["name"].lower().replace("/", "-")
        csv = read_csv_exact(tmp_path / "out" / f"{slug}.csv")
        # 2 s at 2 ms: the instants 0, T, ..., 2 s.
        assert len(csv["t"]) == len(df) == 1001
        for col in ["t", "reference", "position", "speed", "speed_measured", "torque_ref",
                    "torque", "friction", "load"]:
            assert np.array_equal(csv[col], df[col].to_numpy()), col
        for col in ["accel_estimate", "disturbance_estimate"]:
            if col in df:
                assert np.array_equal(csv[col], df[col].to_numpy()), col
            else:
                assert np.isnan(csv[col]).all()


def test_simulate_without_pandas_gives_numpy_arrays():
    sc = Scenario.builtin("position-step")
    runs = sc.simulate(frame=False)
    frames = sc.simulate(frame=True)
    for name, arrays in runs.items():
        assert isinstance(arrays["position"], np.ndarray)
        assert arrays["position"].dtype == np.float64
        assert np.array_equal(arrays["position"], frames[name]["position"].to_numpy())
        assert arrays["metrics"] == frames[name].attrs["metrics"]


def test_sampling_instants_are_exact_multiples_of_the_sampling_time():
    # An independent property of the sampled loop: one row per sampling instant k T.
    sc = Scenario.builtin("low-speed")
    df = sc.simulate()["A"]
    k = np.arange(len(df))
    assert np.allclose(df["t"].to_numpy(), k * 0.002, rtol=0, atol=1e-15)
    # The speed by differencing the encoder position (no quantum here): (x[k] - x[k-1]) / T.
    x = df["position"].to_numpy()
    w_meas = df["speed_measured"].to_numpy()
    assert np.allclose(w_meas[1:], np.diff(x) / 0.002, rtol=1e-9, atol=1e-15)


def test_metrics_and_compare_match_simulate(cli, root):
    sc = Scenario.builtin("load-step")
    m = sc.metrics()
    runs = sc.simulate()
    for name, df in runs.items():
        for k, v in df.attrs["metrics"].items():
            got = m.loc[name, k]
            if v is None:
                assert got is None or (isinstance(got, float) and math.isnan(got)), (name, k)
            else:
                assert got == v, (name, k)
    t = stiction.compare([Scenario.builtin("low-speed"), sc])
    assert t.index.names == ["scenario", "structure"]
    assert t.loc[(sc.name, "A"), "iae"] == runs["A"].attrs["metrics"]["iae"]
    assert t.attrs["headline"][sc.name] == sc.headline


def test_the_built_in_study_compares(cli, tmp_path):
    t = stiction.compare()
    assert len(t.index.get_level_values("scenario").unique()) == len(stiction.builtin_names())
    rows = stiction.compare(frame=False)
    assert isinstance(rows, list) and rows[0]["scenario"] == t.index[0][0]
    with pytest.raises(InputError) as e:
        stiction.compare([])
    assert e.value.key == "scenarios"


def test_a_bad_value_is_the_command_lines_error(cli, root, tmp_path):
    src = (root / "scenarios" / "low-speed.toml").read_text().replace("tm = 0.1", "tm = -0.1", 1)
    f = tmp_path / "bad.toml"
    f.write_text(src)
    p = cli("design", f, check=False)
    assert p.returncode == 2
    with pytest.raises(InputError) as e:
        Scenario.load(f)
    assert e.value.key == "drive.tm"
    assert e.value.constraint.startswith("must be ")
    assert "got -0.1" in e.value.constraint
    assert e.value.message in p.stderr
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize(
    "edit, key",
    [
        (("sample_time = 0.002", "sample_time = 0"), "drive.sample_time"),
        (("stribeck_speed = 0.001", "stribeck_speed = -1"), "friction.stribeck_speed"),
        (("duration = 2.0", "duration = 2.0\nspeling = 1"), "speling"),
    ],
)
def test_errors_carry_the_key_and_the_constraint(root, edit, key):
    src = (root / "scenarios" / "low-speed.toml").read_text().replace(*edit, 1)
    with pytest.raises(InputError) as e:
        Scenario.parse(src, label="my.toml")
    assert e.value.key == key
    assert e.value.message.startswith("my.toml")
    assert e.value.constraint and "my.toml" not in e.value.constraint


def test_an_impossible_design_names_the_structure_by_its_place(cli, tmp_path):
    # B's te = 10 s cannot be designed: the command line refuses it with exit 2, and the
    # package's error names the structure by its place, as the server does.
    src = SMALL.replace(
        'name = "C"\nkind = "disturbance-observer"',
        'name = "B"\nkind = "acceleration-feedback"\nestimator = "ideal"\nte = 10',
    )
    f = tmp_path / "b.toml"
    f.write_text(src)
    p = cli("design", f, check=False)
    assert p.returncode == 2
    sc = Scenario.load(f)
    for call in (sc.design, sc.simulate, lambda: stiction.compare([sc])):
        with pytest.raises(InputError) as e:
            call()
        assert e.value.key == "structure[2].te", e.value.message
        assert "`te` = 10" in e.value.message


def test_json_scenarios_and_syntax_errors():
    sc = Scenario.builtin("position-step")
    with pytest.raises(InputError) as e:
        Scenario.parse("{ not json", format="json", label="x.json")
    assert "x.json" in e.value.message
    with pytest.raises(ValueError):
        Scenario.parse(sc.source, format="yaml")


def test_units_name_the_columns():
    u = Scenario.builtin("virtual-lab").units
    assert set(u) == {"per_unit", "columns", "metrics"}
    assert u["columns"]["t"] == "s"


def test_scenarios_pickle_as_their_text():
    import pickle

    sc = Scenario.builtin("reversal")
    back = pickle.loads(pickle.dumps(sc))
    assert back.source == sc.source and back.design() == sc.design()


def test_the_native_module_is_abi3():
    # One wheel for every CPython from 3.9: the stable ABI's file name.
    assert stiction._native.__file__.endswith(".abi3.so")
