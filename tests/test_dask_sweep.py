"""Sweeps beyond one machine: compare() and a closed-loop Monte Carlo on a dask.distributed cluster."""

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    # one in-process worker thread: the recipe of the docs, kept light for the test machine
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                       dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_compare_runs_on_a_dask_executor(client):
    from setmembership.experiments.compare import SerialExecutor, compare

    ex = client.get_executor()
    on_dask = compare(plant="arx", trials=2, samples=40, seed=3, executor=ex)
    here = compare(plant="arx", trials=2, samples=40, seed=3, executor=SerialExecutor())
    assert on_dask["trials"] == 2
    np.testing.assert_allclose(on_dask["summary"]["width_ratio_median"], here["summary"]["width_ratio_median"])


def _closed_loop(seed):
    from setmembership.control import UnfalsifiedController, physical_prior
    from setmembership.estimators.ellipsoid import EllipsoidEstimator
    from setmembership.simulate import paper_scenario, simulate

    sc = paper_scenario(t_final=0.6)
    rng = np.random.default_rng(seed)
    sc.disturbance_frequency = sc.disturbance_frequency * rng.uniform(0.8, 1.2, 2)
    res = simulate(sc, UnfalsifiedController(EllipsoidEstimator.from_box(*physical_prior(),
                                                                         on_inconsistent="status")))
    return bool(res.stable), int(res.falsification_times.size)


def test_closed_loop_monte_carlo_on_dask(client):
    futures = client.map(_closed_loop, range(3))
    out = client.gather(futures)
    assert all(stable for stable, _ in out) and all(n > 0 for _, n in out)
