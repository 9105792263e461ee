"""stiction: friction compensation for servo drives, from Python.

A scenario (a drive, its friction, a test and the control structures to compare) is read and
validated by the same Rust library as the ``stiction`` command line, with the same error texts.
Each structure is tuned by the damping optimum, analysed exactly as a sampled-data loop, and
simulated with friction exactly at zero speed.

    >>> import stiction
    >>> sc = stiction.Scenario.builtin("low-speed")
    >>> design = sc.design()          # a dict per structure
    >>> runs = sc.simulate()          # a pandas DataFrame per structure
    >>> table = stiction.compare()    # the built-in study's metrics

Every call into Rust releases the GIL. Results come as pandas DataFrames when pandas is
installed (``frame=None``, the default) or when asked (``frame=True``), and as dicts of numpy
arrays otherwise (``frame=False``). Errors are :class:`InputError` (with ``key`` and
``constraint``) or :class:`RunError`.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._errors import InputError, RunError, StictionError

__all__ = [
    "Scenario",
    "Sweep",
    "Experiment",
    "DriveModel",
    "Identification",
    "Replay",
    "compare",
    "builtin_names",
    "InputError",
    "RunError",
    "StictionError",
    "MAX_POINTS",
]

__version__ = "0.1.0"

#: The most points one sweep may have (grid sizes times draws).
MAX_POINTS: int = _native.MAX_POINTS

PathLike = Union[str, "os.PathLike[str]"]
#: A sweep parameter: ``"KEY=START:STOP:N"``, ``"KEY=uniform:LO:HI"`` or ``"KEY=normal:MEAN:STD"``.
ParamText = str


def builtin_names() -> List[str]:
    """The built-in study's scenario files, in report order (``"low-speed.toml"``, ...)."""
    return list(_native.builtin_names())


def _want_frame(frame: Optional[bool]) -> bool:
    if frame is False:
        return False
    try:
        import pandas  # noqa: F401
    except ImportError:
        if frame:
            raise ImportError(
                "frame=True needs pandas (pip install pandas); frame=False gives numpy arrays"
            ) from None
        return False
    return True


def _arrays(columns) -> Dict[str, Any]:
    """The native column list as a dict of numpy arrays (numbers) and lists (text)."""
    out: Dict[str, Any] = {}
    for name, kind, data in columns:
        if kind == "f8":
            out[name] = np.frombuffer(data, dtype="<f8")
        elif kind == "i8":
            out[name] = np.frombuffer(data, dtype="<i8")
        else:
            out[name] = np.array(data, dtype=object)
    return out


class Scenario:
    """A validated scenario: the drive, its friction, the test, and the structures to compare.

    Build one with :meth:`load`, :meth:`parse` or :meth:`builtin`. It pickles as its text, so it
    can be sent to other processes (a Dask cluster).
    """

    __slots__ = ("_s",)

    def __init__(self, native: _native.Scenario):
        self._s = native

    @classmethod
    def load(cls, path: PathLike) -> "Scenario":
        """Reads a scenario file (TOML, or JSON for ``.json``); its ``table`` and ``model`` files
        are read from beside it."""
        return cls(_native.Scenario.load(os.fspath(path)))

    @classmethod
    def parse(
        cls,
        text: str,
        format: str = "toml",
        label: str = "<string>",
        base: Optional[PathLike] = None,
    ) -> "Scenario":
        """A scenario from its text (``format`` ``"toml"`` or ``"json"``); ``label`` names it in
        error messages, ``base`` is the folder of its ``table`` and ``model`` files."""
        return cls(
            _native.Scenario.parse(text, format, label, None if base is None else os.fspath(base))
        )

    @classmethod
    def builtin(cls, name: str) -> "Scenario":
        """A scenario of the built-in study, by file name with or without ``.toml``
        (:func:`builtin_names`)."""
        file = name if name.endswith(".toml") else name + ".toml"
        return cls.parse(_native.builtin_source(name), label="scenarios/" + file)

    # -- what it is -----------------------------------------------------------------------

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self._s.name

    @property
    def description(self) -> str:
        return self._s.description

    @property
    def mode(self) -> str:
        """``"position"`` or ``"speed"``: what the loop controls."""
        return self._s.mode

    @property
    def duration(self) -> float:
        """Simulated time, s."""
        return self._s.duration

    @property
    def headline(self) -> str:
        """The metric that sums the scenario up in a comparison."""
        return self._s.headline

    @property
    def structures(self) -> List[str]:
        """The structures' names, in file order."""
        return list(self._s.structures)

    @property
    def source(self) -> str:
        """The text the scenario was read from."""
        return self._s.source

    @property
    def format(self) -> str:
        return self._s.format

    @property
    def units(self) -> Dict[str, Any]:
        """Units of the trace columns (``columns``) and of the metrics (``metrics``);
        ``per_unit`` is True for a per-unit scenario."""
        return json.loads(self._s.units_json())

    # -- what it gives --------------------------------------------------------------------

    def design(self) -> Dict[str, Dict[str, Any]]:
        """The design and exact discrete analysis of every structure, by name: the gains in the
        file's units, the poles, the damping, max |z|, the noise gain, the low-frequency
        stiffness (the rows of ``stiction design --json``)."""
        rows = json.loads(self._s.design_json())["structures"]
        return {r["name"]: r for r in rows}

    def simulate(self, frame: Optional[bool] = None) -> Dict[str, Any]:
        """Designs and simulates every structure: by name, every sample of the run in the
        scenario's units (``t``, ``reference``, ``position``, ``speed``, ``speed_measured``,
        ``torque_ref``, ``torque``, ``friction``, ``load``, then the controller's own channels).

        A pandas DataFrame per structure (its ``attrs["metrics"]`` the structure's metrics), or
        with ``frame=False`` a dict of numpy arrays with the metrics under ``"metrics"``.
        """
        as_frame = _want_frame(frame)
        out: Dict[str, Any] = {}
        for name, columns, metrics in self._s.simulate():
            arrays = _arrays(columns)
            m = json.loads(metrics)["metrics"]
            if as_frame:
                import pandas as pd

                df = pd.DataFrame(arrays, copy=False)
                df.attrs["metrics"] = m
                df.attrs["scenario"] = self.name
                out[name] = df
            else:
                arrays["metrics"] = m
                out[name] = arrays
        return out

    def metrics(self, frame: Optional[bool] = None):
        """Every structure's metrics (no traces kept): a DataFrame indexed by structure, or a
        dict of dicts with ``frame=False``."""
        return compare([self], frame=frame, index="structure")

    def sweep(
        self,
        params: Union[Sequence[ParamText], Mapping[str, Any]],
        samples: Optional[int] = None,
        seed: Optional[int] = None,
    ) -> "Sweep":
        """A sweep over this scenario's keys (:class:`Sweep`)."""
        return Sweep(self, params, samples=samples, seed=seed)

    def __reduce__(self):
        return (_rebuild_scenario, (self.source, self.format, self._s.label, self._s.base))

    def __repr__(self) -> str:
        return f"Scenario({self.name!r}, {self.mode} mode, structures={self.structures!r})"


def _rebuild_scenario(source, format, label, base):
    return Scenario(_native.Scenario.parse(source, format, label, base))


def compare(
    scenarios: Optional[Iterable[Union[Scenario, PathLike]]] = None,
    frame: Optional[bool] = None,
    index: str = "scenario",
):
    """Every structure's metrics in several scenarios (the built-in study when none are given),
    run in parallel: a DataFrame with one row per scenario and structure (a MultiIndex
    ``(scenario, structure)``), or with ``frame=False`` a list of dicts, one per row.
    ``Scenario.metrics`` uses ``index="structure"`` for one scenario."""
    if scenarios is None:
        scs = [Scenario.builtin(n) for n in builtin_names()]
    else:
        scs = [s if isinstance(s, Scenario) else Scenario.load(s) for s in scenarios]
        if not scs:
            raise InputError(
                "scenarios: an empty list; give at least one scenario, or None for the built-in study",
                "scenarios",
                "an empty list; give at least one scenario, or None for the built-in study",
            )
    results = json.loads(_native.compare([s._s for s in scs]))
    rows = []
    for sr in results:
        for st in sr["structures"]:
            row = {"scenario": sr["scenario"], "structure": st["name"], "kind": st["structure"]}
            row.update(st["metrics"])
            rows.append(row)
    if not _want_frame(frame):
        return rows
    import pandas as pd

    df = pd.DataFrame(rows)
    if index == "structure":
        df = df.drop(columns=["scenario"]).set_index("structure")
    else:
        df = df.set_index(["scenario", "structure"])
    df.attrs["headline"] = {sr["scenario"]: sr["headline"] for sr in results}
    return df


# -- sweeps -----------------------------------------------------------------------------------


def _param_text(key: str, value: Any) -> str:
    """``{"drive.tm_error": (-0.3, 0.3, 7)}`` -> ``"drive.tm_error=-0.3:0.3:7"``;
    ``("uniform", lo, hi)`` and ``("normal", mean, std)`` for draws; a string as written."""
    if isinstance(value, str):
        return f"{key}={value}"
    parts = list(value)
    if len(parts) != 3:
        raise InputError(
            f"{key}: expected (START, STOP, N), ('uniform', LO, HI) or ('normal', MEAN, STD), "
            f"got {value!r}",
            key,
            f"expected (START, STOP, N), ('uniform', LO, HI) or ('normal', MEAN, STD), got {value!r}",
        )

    def text(v: Any) -> str:
        if isinstance(v, str):
            return v
        if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
            return str(int(v))
        return repr(float(v))

    return f"{key}=" + ":".join(text(p) for p in parts)


def _params_list(params: Union[Sequence[ParamText], Mapping[str, Any]]) -> List[str]:
    if isinstance(params, str):
        return [params]
    if isinstance(params, Mapping):
        return [_param_text(k, v) for k, v in params.items()]
    return [str(p) for p in params]


_KINDS = dict(_native.Sweep.metric_kinds())


def _sweep_frame(arrays: Dict[str, Any]):
    """The sweep table as a DataFrame: counts as nullable integers, flags as nullable booleans,
    statuses as categories in a fixed order."""
    import pandas as pd

    data: Dict[str, Any] = {}
    for name, v in arrays.items():
        kind = _KINDS.get(name)
        if kind == "count":
            data[name] = pd.array(
                [None if math.isnan(x) else int(x) for x in v.tolist()], dtype="Int64"
            )
        elif kind == "flag":
            data[name] = pd.array(
                [None if math.isnan(x) else bool(x) for x in v.tolist()], dtype="boolean"
            )
        elif name in ("structure", "message"):
            data[name] = pd.array(list(v), dtype="object")
        elif name == "status":
            data[name] = pd.Categorical(
                list(v), categories=["ok", "invalid", "impossible", "failed"]
            )
        else:
            data[name] = v
    return pd.DataFrame(data)


def _concat(parts: List[Dict[str, Any]]) -> Dict[str, Any]:
    if not parts:
        return {}
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


class Sweep:
    """A grid over scenario keys, or seeded Monte Carlo draws, every structure designed and
    simulated at every point (``stiction sweep``).

    ``params`` is a list of ``"KEY=START:STOP:N"`` (a grid, as ``numpy.linspace``),
    ``"KEY=uniform:LO:HI"`` or ``"KEY=normal:MEAN:STD"`` (draws, ``samples`` of them at each grid
    point, seeded by ``seed``), or a dict ``{KEY: (START, STOP, N)}``, ``{KEY: ("uniform", LO,
    HI)}``. A point's values depend on its index alone, so any part of a sweep on any machine
    gives the same rows. A point whose value is refused or whose design is impossible is a row
    with that status and the message, not an error.
    """

    __slots__ = ("scenario", "_w")

    def __init__(
        self,
        scenario: Union[Scenario, PathLike],
        params: Union[Sequence[ParamText], Mapping[str, Any]],
        samples: Optional[int] = None,
        seed: Optional[int] = None,
    ):
        if not isinstance(scenario, Scenario):
            scenario = Scenario.load(scenario)
        self.scenario = scenario
        self._w = _native.Sweep(scenario._s, _params_list(params), samples, seed)

    @property
    def points(self) -> int:
        """Number of points (grid sizes times draws)."""
        return self._w.points

    @property
    def keys(self) -> List[str]:
        return list(self._w.keys)

    @property
    def params(self) -> List[str]:
        """The parameters as ``KEY=RANGE`` texts."""
        return list(self._w.params)

    @property
    def samples(self) -> Optional[int]:
        return self._w.samples

    @property
    def seed(self) -> Optional[int]:
        return self._w.seed

    @property
    def structures(self) -> List[str]:
        return list(self._w.structures)

    def rows(self, start: int = 0, stop: Optional[int] = None, frame: Optional[bool] = None):
        """The table of the points ``start..stop`` (all by default), run in parallel: one row
        per point and structure, columns ``point``, each key, ``structure``, ``status``,
        ``message`` and every metric. A DataFrame, or a dict of numpy arrays (``frame=False``;
        NaN where a metric is absent)."""
        stop = self.points if stop is None else stop
        arrays = _arrays(self._w.rows(start, stop))
        return _sweep_frame(arrays) if _want_frame(frame) else arrays

    def run(self, frame: Optional[bool] = None, shard: Optional[Tuple[int, int]] = None):
        """Every point, or those of the shard ``(I, N)`` as ``--shard I/N`` takes it (the points
        ``i`` with ``i mod N == I``, ``0 <= I < N``): :meth:`rows` of them, in point order."""
        i, n = (0, 1) if shard is None else shard
        arrays = _arrays(self._w.shard(i, n))
        return _sweep_frame(arrays) if _want_frame(frame) else arrays

    def to_csv(self, path: Optional[PathLike] = None, start: int = 0, stop: Optional[int] = None):
        """The table as CSV text, byte for byte ``points.csv`` of ``stiction sweep`` (numbers in
        shortest round-trip form); written to ``path`` when given."""
        stop = self.points if stop is None else stop
        text = self._w.csv(start, stop)
        if path is not None:
            with open(path, "w", encoding="utf-8", newline="") as f:
                f.write(text)
        return text

    def write(
        self,
        dir: PathLike,
        metric: Optional[str] = None,
        shard: Optional[Tuple[int, int]] = None,
    ) -> Dict[str, Any]:
        """Runs the sweep (or the shard ``(I, N)``) into the folder ``dir`` (new or empty) as
        ``stiction sweep`` does, streaming, so that memory does not grow with the points:
        ``points.csv``, ``points.parquet`` and ``summary.json`` for ``metric`` (default the
        headline), the same bytes as the command line's for the same file and parameters
        (``stiction merge`` combines shards written here too). Returns the summary."""
        i, n = (0, 1) if shard is None else shard
        return json.loads(self._w.write(os.fspath(dir), metric, i, n))

    def summary(self, table: Any = None, metric: Optional[str] = None) -> List[Dict[str, Any]]:
        """Per structure, over ``table`` (``rows()`` by default) for ``metric`` (default the
        scenario's headline): the rows per status, ``applies`` (ok rows where the metric
        applies), ``worst`` (the largest ``|v|``, the first such point on a tie, with its
        value, point and key values), ``p95`` (the 95th percentile of ``|v|`` by nearest rank,
        the ``ceil(0.95 n)``-th smallest), ``mean`` (of a flag, the share where it is true) and
        ``first_failure``: the ``structures`` of ``stiction sweep``'s ``summary.json``."""
        metric = self.scenario.headline if metric is None else metric
        if metric not in _KINDS:
            raise InputError(
                f"metric must be one of {', '.join(_KINDS)}, got `{metric}`",
                "metric",
                f"must be one of {', '.join(_KINDS)}, got `{metric}`",
            )
        t = self.rows(frame=False) if table is None else table
        def column(k: str, numeric: bool = False) -> Any:
            c = t[k]
            if hasattr(c, "to_numpy"):
                # A DataFrame's nullable counts and flags: NA as NaN, flags as 0 and 1.
                return c.to_numpy(dtype="float64", na_value=np.nan) if numeric else c.to_numpy()
            return np.asarray(c, dtype="float64") if numeric else np.asarray(c)

        cols = {k: column(k) for k in ["point", "structure", "status", "message"]}
        cols[metric] = column(metric, numeric=True)
        for k in self.keys:
            cols[k] = column(k, numeric=True)
        out = []
        for name in self.structures:
            mine = [i for i, s in enumerate(cols["structure"]) if s == name]
            status = [str(cols["status"][i]) for i in mine]
            counts = {s: status.count(s) for s in ("ok", "invalid", "impossible", "failed")}
            first = next(
                ({"point": int(cols["point"][i]), "status": st, "message": str(cols["message"][i])}
                 for i, st in zip(mine, status) if st != "ok"),
                None,
            )
            vals = []
            for i, st in zip(mine, status):
                v = float(cols[metric][i])
                if st == "ok" and not math.isnan(v):
                    vals.append((i, v))
            entry: Dict[str, Any] = {
                "name": name, "rows": len(mine), "status": counts, "applies": len(vals),
                "worst": None, "p95": None, "mean": None, "first_failure": first,
            }
            if vals:
                wi, wv = vals[0]
                for i, v in vals[1:]:
                    if abs(v) > abs(wv):
                        wi, wv = i, v
                entry["worst"] = {
                    "value": wv,
                    "point": int(cols["point"][wi]),
                    "values": {k: float(cols[k][wi]) for k in self.keys},
                }
                mags = sorted(abs(v) for _, v in vals)
                entry["p95"] = mags[-(-95 * len(mags) // 100) - 1]
                total = 0.0
                for _, v in vals:
                    total += v
                entry["mean"] = total / len(vals)
            out.append(entry)
        return out

    def __reduce__(self):
        return (_rebuild_sweep, (self.scenario, self.params, self.samples, self._seed_given()))

    def _seed_given(self) -> Optional[int]:
        return self._w.seed if self._w.samples is not None else None

    def __len__(self) -> int:
        return self.points

    def __repr__(self) -> str:
        return f"Sweep({self.scenario.name!r}, {self.params!r}, points={self.points})"


def _rebuild_sweep(scenario, params, samples, seed):
    return Sweep(scenario, params, samples=samples, seed=seed)


# -- measured data ----------------------------------------------------------------------------


class DriveModel:
    """A drive model file: inertia, current-loop lag, friction and units (what
    :meth:`Experiment.identify` gives, or written by hand)."""

    __slots__ = ("_m",)

    def __init__(self, native: _native.DriveModel):
        self._m = native

    @classmethod
    def load(cls, path: PathLike) -> "DriveModel":
        return cls(_native.DriveModel.load(os.fspath(path)))

    @classmethod
    def parse(cls, text: str, label: str = "<string>") -> "DriveModel":
        return cls(_native.DriveModel.parse(text, label))

    @property
    def name(self) -> str:
        return self._m.name

    def to_toml(self) -> str:
        """The model file's text."""
        return self._m.source

    def __reduce__(self):
        return (DriveModel.parse, (self._m.source, self._m.label))

    def __repr__(self) -> str:
        return f"DriveModel({self.name!r})"


@dataclass
class Replay:
    """A record replayed with a drive model: the relative errors in percent and the measured
    and simulated signals."""

    errors: Dict[str, float]
    data: Any = field(repr=False)


@dataclass
class Identification:
    """An identification (``stiction identify``): every method's parameters, errors and replay
    errors (``report``, as ``identification.json``), and the chosen ``model``."""

    report: Dict[str, Any] = field(repr=False)
    model: DriveModel

    @property
    def methods(self) -> List[Dict[str, Any]]:
        return self.report["methods"]

    def parameters(self, frame: Optional[bool] = None):
        """Every method's parameters: rows of (method, friction, name, value, std,
        rel_std_percent)."""
        rows = [
            {"method": m["method"], "friction": m["friction"], **p}
            for m in self.report["methods"]
            for p in m["parameters"]
        ]
        if not _want_frame(frame):
            return rows
        import pandas as pd

        return pd.DataFrame(rows)


class Experiment:
    """An experiment on a real axis: the experiment file (axis, controller, what to identify)
    and its record (CSV or MAT-file)."""

    __slots__ = ("_e",)

    def __init__(self, native: _native.Experiment):
        self._e = native

    @classmethod
    def load(cls, path: PathLike) -> "Experiment":
        """Reads an experiment file and the record it names (relative to the file)."""
        return cls(_native.Experiment.load(os.fspath(path)))

    @classmethod
    def parse(
        cls,
        text: str,
        record: Union[bytes, str],
        label: str = "<string>",
        record_label: str = "record.csv",
    ) -> "Experiment":
        """An experiment from memory: the file's text and the record's content (CSV text or
        bytes; a MAT-file's bytes with ``record_label`` ending in ``.mat``)."""
        data = record.encode("utf-8") if isinstance(record, str) else bytes(record)
        return cls(_native.Experiment.parse(text, data, label, record_label))

    @property
    def name(self) -> str:
        return self._e.name

    @property
    def samples(self) -> int:
        """Samples in the record."""
        return self._e.samples

    def identify(self, validate: Optional["Experiment"] = None) -> Identification:
        """Identifies the drive from the record by the methods the file asks for (IDIM-LS, the
        static map, output error), and replays the chosen model; with ``validate``, the model is
        also replayed on that other experiment."""
        report, model = self._e.identify(None if validate is None else validate._e)
        return Identification(report=json.loads(report), model=DriveModel.parse(model, "model.toml"))

    def replay(self, model: Union[DriveModel, PathLike], frame: Optional[bool] = None) -> Replay:
        """The record's reference and logged control replayed through ``model``: position,
        speed and control, measured and simulated, and their relative errors."""
        if not isinstance(model, DriveModel):
            model = DriveModel.load(model)
        errors, columns = self._e.replay(model._m)
        arrays = _arrays(columns)
        if _want_frame(frame):
            import pandas as pd

            data: Any = pd.DataFrame(arrays, copy=False)
        else:
            data = arrays
        return Replay(errors=json.loads(errors), data=data)

    def __repr__(self) -> str:
        return f"Experiment({self.name!r}, {self.samples} samples)"
