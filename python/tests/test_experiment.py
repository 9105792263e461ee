"""Experiments: identification and replay give what `stiction identify` and `stiction replay`
give for the same record; the identified inertia is the example axis's true mass."""

import json

import numpy as np
import pytest

from stiction import DriveModel, Experiment, InputError


def test_identify_equals_the_command_line(cli, root, tmp_path):
    f = root / "examples" / "axis" / "run1.toml"
    cli("identify", f, "--out", tmp_path / "id")
    ident = Experiment.load(f).identify()
    assert ident.model.to_toml() == (tmp_path / "id" / "model.toml").read_text()
    assert ident.report == json.loads((tmp_path / "id" / "identification.json").read_text())
    p = ident.parameters()
    assert {"method", "friction", "name", "value", "std"} <= set(p.columns)


def test_the_identified_mass_is_the_true_one(root):
    # examples/axis/lab.toml made the record: mass 8 kg, coulomb 18 N, viscous 60 N/(m/s).
    ident = Experiment.load(root / "examples" / "axis" / "run1.toml").identify()
    chosen = ident.report["model"]["method"]
    [m] = [m for m in ident.methods if m["method"] == chosen]
    values = {p["name"]: p["value"] for p in m["parameters"]}
    mass = next(v for k, v in values.items() if k in ("M", "mass", "m", "inertia"))
    assert mass == pytest.approx(8.0, rel=0.02)


def test_replay_equals_the_command_line(cli, root, tmp_path):
    f = root / "examples" / "axis" / "run1.toml"
    model = root / "examples" / "axis" / "true-model.toml"
    cli("replay", f, "--model", model, "--out", tmp_path / "rp")
    r = Experiment.load(f).replay(DriveModel.load(model))
    expected = json.loads((tmp_path / "rp" / "replay.json").read_text())
    for k in ("position_error_percent", "speed_error_percent", "control_error_percent"):
        assert r.errors[k] == expected[k]
    assert r.errors["samples"] == expected["samples"] == len(r.data)
    # The true model replays its own record closely (noise and quantization only).
    assert r.errors["position_error_percent"] < 1.0
    assert np.isfinite(r.data["position"].to_numpy()).all()


def test_an_experiment_from_memory(root):
    d = root / "examples" / "axis"
    a = Experiment.load(d / "run2.toml")
    b = Experiment.parse((d / "run2.toml").read_text(), (d / "run2.csv").read_bytes(),
                         label="run2.toml", record_label="run2.csv")
    assert a.name == b.name and a.samples == b.samples > 1000
    ra = a.replay(d / "true-model.toml", frame=False)
    rb = b.replay(DriveModel.parse((d / "true-model.toml").read_text()), frame=False)
    assert ra.errors == rb.errors
    assert np.array_equal(ra.data["speed"], rb.data["speed"])


def test_bad_experiments_name_the_key(root):
    d = root / "examples" / "axis"
    text = (d / "run1.toml").read_text().replace("sample_time = 0.001", "sample_time = -1", 1)
    with pytest.raises(InputError) as e:
        Experiment.parse(text, (d / "run1.csv").read_bytes(), label="x.toml")
    assert e.value.key == "controller.sample_time", e.value.message
    with pytest.raises(InputError) as e:
        DriveModel.parse("[drive]\nmass = -3\n", label="m.toml")
    assert e.value.message.startswith("m.toml")
