"""A sweep spread over a Dask cluster: each task runs a batch of points, and the batches come
back in point order, so the table equals the one of :meth:`stiction.Sweep.rows` in one process.

    >>> from dask.distributed import Client, LocalCluster
    >>> import stiction, stiction.distributed
    >>> sweep = stiction.Sweep(stiction.Scenario.builtin("low-speed"),
    ...                        {"drive.tm_error": (-0.3, 0.3, 61)})
    >>> with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
    ...     table = stiction.distributed.run(sweep, client, batch=16)

The same code runs on any Dask cluster (``Client("scheduler:8786")``); the workers need the
``stiction`` package, and a scenario that reads ``table`` or ``model`` files needs them at the
same path on the workers.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional

import numpy as np

from . import Sweep, _arrays, _concat, _sweep_frame, _want_frame

__all__ = ["run", "batches"]


def batches(points: int, batch: int) -> List[range]:
    """The points ``0..points`` cut into consecutive batches of at most ``batch`` points."""
    if not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch must be a whole number >= 1 (points per task), got {batch!r}")
    return [range(s, min(s + batch, points)) for s in range(0, points, batch)]


def _run_batch(sweep: Sweep, start: int, stop: int) -> Dict[str, Any]:
    # Runs in a worker: the sweep arrives pickled as its scenario text and parameters.
    return _arrays(sweep._w.rows(start, stop))


def run(sweep: Sweep, client: Any, batch: int = 256, frame: Optional[bool] = None):
    """Runs every point of ``sweep`` on the cluster behind ``client`` (a
    ``dask.distributed.Client``), ``batch`` points per task; the table in point order, equal to
    ``sweep.rows()``. A DataFrame, or a dict of numpy arrays with ``frame=False``."""
    parts = batches(sweep.points, batch)
    # One copy of the sweep on the cluster, shared by every task.
    [remote] = client.scatter([sweep], broadcast=True)
    futures = [
        client.submit(_run_batch, remote, r.start, r.stop, pure=False) for r in parts
    ]
    results = client.gather(futures)
    arrays = _concat(results)
    if not arrays:
        arrays = _arrays(sweep._w.rows(0, 0))
    for k, v in arrays.items():
        if v.dtype == object:
            arrays[k] = np.asarray(v, dtype=object)
    return _sweep_frame(arrays) if _want_frame(frame) else arrays
