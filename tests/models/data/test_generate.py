"""The Dask run: Parquet chunks, resume, refusal to mix settings, summary."""

import json
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from models.data.chunks import ChunkSpec, cuboid_screws
from models.data.generate import chunk_path, generate_dataset, load_dataset
from screwmetric.errors import InvalidInputError


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("v2")
    start = time.perf_counter()
    summary = generate_dataset("v2", out, cuboids=3, draws=1, seed=5, workers=2, progress=False)
    return out, summary, time.perf_counter() - start


def test_writes_one_chunk_per_cuboid_and_a_summary(small_run):
    out, summary, elapsed_s = small_run
    assert summary.cuboids == 3 and summary.generated == 3 and summary.skipped == 0
    assert sorted(p.name for p in out.glob("chunk-*.parquet")) == [f"chunk-0000{i}.parquet" for i in range(3)]
    assert summary.points == sum(pq.ParquetFile(chunk_path(out, i)).metadata.num_rows for i in range(3))
    # Every screw of every cuboid is solved at every pair of its grid (one friction draw), kept
    # group or dropped: the count from the cuboids' specs and the pairs each group stores.
    expected = 0
    for i in range(3):
        groups = pq.read_table(chunk_path(out, i), columns=["group"]).column("group").to_numpy()
        _, pairs = np.unique(groups, return_counts=True)
        assert (pairs == pairs[0]).all()  # one grid per cuboid
        expected += len(cuboid_screws(ChunkSpec("v2", i, 5, 1))[1]) * int(pairs[0])
    assert summary.solves == expected
    # Seconds: the run's wall time lies within the call's, so the rate is at least solves over it.
    # And no worker solves faster than one SOCP in 10 us (Clarabel's ~10 interior-point iterations
    # take 0.1-0.2 ms a solve here: docs/socp.md).
    assert summary.solves / elapsed_s <= summary.solves_per_s <= summary.workers * 1e5
    assert 0.0 < summary.infeasible_fraction < 1.0
    assert json.loads((out / "manifest.json").read_text())["cuboids"] == 3
    assert not list(out.glob("*.tmp"))


def test_rerun_skips_finished_chunks_and_redoes_only_missing_ones(small_run):
    out, first, _ = small_run
    again = generate_dataset("v2", out, cuboids=3, draws=1, seed=5, workers=1, progress=False)
    assert again.generated == 0 and again.skipped == 3 and again.solves == 0
    before = pq.read_table(chunk_path(out, 1)).to_pydict()
    untouched = chunk_path(out, 0).stat().st_mtime_ns
    chunk_path(out, 1).unlink()
    redo = generate_dataset("v2", out, cuboids=3, draws=1, seed=5, workers=1, progress=False)
    assert redo.generated == 1 and redo.points == first.points
    assert chunk_path(out, 0).stat().st_mtime_ns == untouched
    after = pq.read_table(chunk_path(out, 1)).to_pydict()
    assert after["c1_x"] == before["c1_x"] and after["group"] == before["group"]


def test_other_settings_in_the_same_directory_are_refused(small_run):
    out, _, _ = small_run
    with pytest.raises(InvalidInputError, match="other settings"):
        generate_dataset("v2", out, cuboids=3, draws=2, seed=5, progress=False)


def test_load_dataset_keys_are_unique_across_families(small_run, tmp_path):
    out, _, _ = small_run
    v1 = tmp_path / "v1"
    generate_dataset("v1", v1, cuboids=1, draws=1, seed=5, workers=1, progress=False)
    data = load_dataset([out, v1])
    assert {k.split(":")[0] for k in data["cuboid_key"]} == {"v1", "v2"}
    assert "v1:0" in set(data["cuboid_key"]) and "v2:0" in set(data["cuboid_key"])
    with pytest.raises(InvalidInputError):
        load_dataset([tmp_path / "empty"])


def test_runs_on_an_external_scheduler_address(tmp_path):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        summary = generate_dataset(
            "v1", tmp_path, cuboids=1, draws=1, seed=2, scheduler=cluster.scheduler_address, progress=False
        )
    assert summary.generated == 1 and summary.workers == 1
    assert chunk_path(tmp_path, 0).is_file()
