"""A sweep killed mid-run (SIGKILL to the client; SIGKILL to one worker) and restarted loses
no point and duplicates none."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from tests.test_sweep import _spec, smc_gains  # noqa: F401  (the fixture)

pytestmark = pytest.mark.slow

CLI = "from optnano_cli.main import main; raise SystemExit(main())"
#: points of the killed sweeps: enough work (about 2 s on two workers) that a kill sent a poll
#: after the third chunk lands mid-run (24 points ran out before the kill once the batched
#: points got faster: 24 of 24 done)
N = 240


def _start(spec: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", CLI, "sweep", str(spec), "--out", str(out),
                             "--workers", "2", "--no-report"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)


def _wait_chunks(out: Path, n: int, proc: subprocess.Popen, limit_s: float = 240.0) -> None:
    t0 = time.monotonic()
    while len(list((out / "chunks").glob("part-*.parquet"))) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < limit_s, "no chunk written in time"
        time.sleep(0.05)


def _end_group(proc: subprocess.Popen) -> None:
    """The sweep's own process group (the client and the workers it started), ended."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


def _check_complete(out: Path, spec: Path) -> None:
    from optnano.sweep.api import _setup

    ids = [p.id for p in _setup(str(spec)).points]
    table = pq.read_table(out / "results.parquet")
    got = table.column("point_id").to_pylist()
    assert got == ids  # every point once, in order
    assert set(table.column("status").to_pylist()) == {"ok"}
    chunk_ids = [i for f in (out / "chunks").glob("part-*.parquet")
                 for i in pq.read_table(f).column("point_id").to_pylist()]
    assert sorted(chunk_ids) == sorted(ids)  # no point computed into two chunks


def test_client_killed_then_restarted(tmp_path, smc_gains):  # noqa: F811
    spec = _spec(tmp_path, smc_gains, count=N, batch=2)
    out = tmp_path / "o"
    proc = _start(spec, out)
    try:
        _wait_chunks(out, 3, proc)
        os.kill(proc.pid, signal.SIGKILL)  # the client only
        proc.wait(timeout=30)
    finally:
        _end_group(proc)
    done = sum(pq.read_table(f).num_rows for f in (out / "chunks").glob("part-*.parquet"))
    assert 4 <= done < N and not (out / "results.parquet").exists(), done
    from optnano.sweep.api import run_sweep

    again = run_sweep(spec, out, workers=0, report=False)
    assert again.summary["engine"]["skipped"] == done
    assert again.summary["engine"]["computed"] == N - done
    _check_complete(out, spec)


def test_worker_killed_mid_run(tmp_path, smc_gains):  # noqa: F811
    import psutil

    spec = _spec(tmp_path, smc_gains, count=N, batch=2)
    out = tmp_path / "o"
    proc = _start(spec, out)
    try:
        _wait_chunks(out, 3, proc)  # the two timing points, then a worker's first batch
        workers = [c for c in psutil.Process(proc.pid).children()
                   if "spawn_main" in " ".join(c.cmdline())]
        assert len(workers) == 2, [c.cmdline() for c in psutil.Process(proc.pid).children()]
        rows = sum(pq.read_table(f).num_rows for f in (out / "chunks").glob("part-*.parquet"))
        assert rows < N and not (out / "results.parquet").exists(), rows  # mid-run
        os.kill(workers[0].pid, signal.SIGKILL)
        code = proc.wait(timeout=300)
        err = proc.stderr.read().decode() if proc.stderr else ""
        assert code == 0, err
    finally:
        _end_group(proc)
    _check_complete(out, spec)
