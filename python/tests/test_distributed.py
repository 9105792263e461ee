"""A sweep on a Dask cluster (a LocalCluster of 2 worker processes) gives the table of the
single-process sweep, row for row and bit for bit."""

import pandas as pd
import pytest

import stiction
import stiction.distributed
from stiction import Sweep

distributed = pytest.importorskip("dask.distributed")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_a_dask_sweep_equals_the_local_sweep(client, small_file):
    sw = Sweep(
        small_file,
        {"drive.tm_error": (-0.3, 0.3, 5), "friction.static": ("uniform", 0.075, 0.12)},
        samples=6,
        seed=5,
    )
    local = sw.rows()
    # 30 points in batches of 4: 8 tasks, the last one short.
    remote = stiction.distributed.run(sw, client, batch=4)
    pd.testing.assert_frame_equal(remote, local)
    assert list(remote["point"].unique()) == list(range(30))
    # The work really ran in the worker processes.
    ran = client.run(lambda: __import__("sys").modules.get("stiction") is not None)
    assert len(ran) == 2 and all(ran.values())


def test_numpy_results_and_batches(client, small_file):
    sw = Sweep(small_file, {"drive.tm_error": (-0.1, 0.1, 3)})
    a = stiction.distributed.run(sw, client, batch=1, frame=False)
    b = sw.rows(frame=False)
    assert a.keys() == b.keys()
    for k in a:
        assert list(a[k]) == list(b[k]) or all(
            (x != x and y != y) or x == y for x, y in zip(a[k], b[k])
        ), k
    assert stiction.distributed.batches(10, 4) == [range(0, 4), range(4, 8), range(8, 10)]
    with pytest.raises(ValueError):
        stiction.distributed.batches(10, 0)
