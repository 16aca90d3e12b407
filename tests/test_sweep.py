"""gearsym sweep on Dask: a local cluster and a scheduler and worker started here on the
loopback give the same ranked designs, and each design's coverage is its map's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import gearsym

pytest.importorskip("distributed")

VARY = {"P_max": "150e3:250e3:2", "i2": "5:7:2"}
ENVELOPE = {"speed_kmh": "10:110:5", "accel": "0:2.5:5"}


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A Dask scheduler and one worker process on 127.0.0.1, stopped at the end."""
    folder = tmp_path_factory.mktemp("dask")
    file = folder / "scheduler.json"
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    procs = [subprocess.Popen([str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert file.exists(), "the Dask scheduler did not start within 60 s"
        address = json.loads(file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(subprocess.Popen(
            [str(bin_dir / "dask"), "worker", address, "--nworkers", "1", "--nthreads", "1",
             "--no-dashboard", "--host", "127.0.0.1"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        from distributed import Client

        with Client(address, timeout=30) as c:
            c.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.fixture(scope="module")
def local():
    return gearsym.sweep("dct", "1:2", vary=VARY, workers=1, **ENVELOPE)


def test_sweep_local_designs_are_their_maps(local):
    """Every combination once; each coverage is the feasible fraction of that design's map
    (computed here without Dask); ranked highest first."""
    designs = local["designs"]
    assert sorted((d["params"]["P_max"], d["params"]["i2"]) for d in designs) == [
        (150e3, 5.0), (150e3, 7.0), (250e3, 5.0), (250e3, 7.0)]
    cov = [d["coverage"] for d in designs]
    assert cov == sorted(cov, reverse=True)
    for d in designs:
        m = gearsym.map("dct", "1:2", params=d["params"], boundary=False, **ENVELOPE)
        assert d["coverage"] == pytest.approx(np.mean(m.feasible == 1.0))
        assert d["coverage_by_shift"] == {"1:2": d["coverage"]}
    # more motor power covers at least as much of the envelope
    by = {(d["params"]["P_max"], d["params"]["i2"]): d["coverage"] for d in designs}
    assert by[(250e3, 5.0)] >= by[(150e3, 5.0)] and by[(250e3, 7.0)] >= by[(150e3, 7.0)]


def test_sweep_on_a_cluster_is_the_local_result(local, cluster):
    remote = gearsym.sweep("dct", "1:2", vary=VARY, scheduler=cluster, **ENVELOPE)
    assert remote == local


def test_sweep_cli_writes_ranking_and_figure(tmp_path, cluster, capsys):
    from gearsym.cli import main

    assert main(["sweep", "dct", "--shift", "1:2", "--vary", "m=5000:8000:2", "--speed",
                 "10:110:4", "--accel", "0:2:4", "--scheduler", cluster, "--format", "json",
                 "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    heavy, light = sorted(data["designs"], key=lambda d: -d["params"]["m"])
    assert light["coverage"] >= heavy["coverage"]
    assert (tmp_path / "sweep.png").stat().st_size > 5_000
    assert len((tmp_path / "sweep.csv").read_text().strip().splitlines()) == 3


def test_sweep_in_this_process_is_the_dask_result(local):
    """The default (no workers, no scheduler) runs the designs here, without Dask: the same
    ranked designs as the local Dask cluster."""
    here = gearsym.sweep("dct", "1:2", vary=VARY, **ENVELOPE)
    assert here == local
