"""The same small sweep through one and two local processes and a local Dask cluster: same rows.

The planner's default work budget caps every IPOPT solve by iterations, not seconds, so the
runs do not depend on the machine's load or on which worker ran them: every column but the wall
times and the worker must be equal.
"""

from dataclasses import replace

import pytest
from distributed import LocalCluster

from agv_core.sim.fields import FieldSpec
from app.sweep.engine import SweepConfig, run_sweep
from app.sweep.pools import DaskPool, LocalPool
from app.sweep.rows import COLUMNS, WALL_COLUMNS, key_of

# 110 m corridors at 10 m/s, seed 11: one obstacle on or next to the straight line per field.
COMPARED = [c for c in COLUMNS if c not in (*WALL_COLUMNS, "worker")]


def small_sweep(out) -> SweepConfig:
    return SweepConfig(
        n=2,
        seed=11,
        speeds=(10.0,),
        modes=("variable", "constant"),
        out=out,
        base=replace(FieldSpec(), corridor_length=110.0),
        progress=False,
    )


def by_key(rows):
    return {key_of(r): r for r in rows}


def local_sweep(out, workers: int):
    config = small_sweep(out)
    pool = LocalPool(workers)
    try:
        return config, run_sweep(config, pool)
    finally:
        pool.close()


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    local_config, local = local_sweep(tmp_path_factory.mktemp("local"), 2)
    dask_config = small_sweep(tmp_path_factory.mktemp("dask"))
    # One worker process with two threads, as `dask worker` starts by default on 2 cores: the
    # runs of one process must take turns (app/sweep/task.py).
    with LocalCluster(
        n_workers=1, processes=True, threads_per_worker=2, dashboard_address=None
    ) as cluster:
        dask_pool = DaskPool(cluster.scheduler_address)
        try:
            dask = run_sweep(dask_config, dask_pool)
        finally:
            dask_pool.close()
    return (local_config, local), (dask_config, dask)


def test_one_worker_gives_the_rows_two_give(both, tmp_path):
    (_, two), _ = both
    _, one = local_sweep(tmp_path, 1)
    a, b = by_key(two.rows), by_key(one.rows)
    assert set(a) == set(b)
    for key, row in a.items():
        assert {c: row[c] for c in COMPARED} == {c: b[key][c] for c in COMPARED}
    assert len({r["worker"] for r in one.rows}) == 1


def test_local_and_dask_pools_give_the_same_rows(both):
    (_, local), (_, dask) = both
    a, b = by_key(local.rows), by_key(dask.rows)
    assert len(a) == 4 and set(a) == set(b)
    for key, row in a.items():
        assert {c: row[c] for c in COMPARED} == {c: b[key][c] for c in COMPARED}
        assert row["outcome"] == "reached" and row["obstacles"] == 1
    assert {r["worker"] for r in local.rows} != {r["worker"] for r in dask.rows}


def test_both_pools_write_the_same_fields_and_a_complete_report(both):
    (local_config, local), (dask_config, _) = both
    for config in (local_config, dask_config):
        names = sorted(p.name for p in (config.out / "fields").iterdir())
        assert names == ["field_s11_0000_v10.toml", "field_s11_0001_v10.toml"]
        for name in ("summary.md", "success_rate.png", "time_ratio.png", "sweep.json"):
            assert (config.out / name).stat().st_size > 0
    for path in (local_config.out / "fields").iterdir():
        assert path.read_text() == (dask_config.out / "fields" / path.name).read_text()
    summary = (local_config.out / "summary.md").read_text()
    assert "| variable | 10 | 2 | 2 | 1.00 | [0.342, 1.000] |" in summary
    assert "The modes do not part" in summary
    assert local.ran == 4 and [g.runs for g in local.groups] == [2, 2]
