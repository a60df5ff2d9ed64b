"""Sweeps under faults (issue 11 item 8) and the Dask warm-up once per worker (issue 12 item 4).

- every worker runs the warm-up exactly once before the map, and its time is ``warmup_s``;
- a worker killed (SIGKILL) mid-sweep on a process ``LocalCluster``: the sweep finishes with
  results identical to a local run (Dask reschedules the lost worker's tasks);
- an unwritable output folder or a full disk: exit 2 with one line, no file left behind.
"""

from __future__ import annotations

import errno
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from webtension.cli.main import run
from webtension.sweep import parse_spec, run_sweep, runner

distributed = pytest.importorskip("distributed")

ACTIVE = {"sweep": {"model": "active", "duration": 2.0, "settle_time": 1.0, "compiled": False},
          "controller": {"name": "pi", "kp": 0.0003},
          "axes": {"controller.ki": [0.0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007]}}

SPEC_TOML = """
[sweep]
model = "passive"
name = "faults-grid"

[axes]
"dancer.mass" = {start = 0.5, stop = 6.0, num = 4}
"dancer.spring" = [0, 400, 1600]
"""


#: Simulated duration of every evaluation on an in-process worker.
EVALUATED: list[float] = []
_REAL_EVALUATE = runner.evaluate_chunk


def _recording_evaluate(spec: Any, indices: list[int]) -> dict[str, Any]:
    # Looked up by name on the worker (in-process workers share this module), never pickled.
    EVALUATED.append(spec.duration)
    return _REAL_EVALUATE(spec, indices)


@pytest.fixture(scope="module")
def threads_client() -> Iterator[Any]:
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                       dashboard_address=None)
    with distributed.Client(cluster) as client:
        yield client
    cluster.close()


def test_each_worker_warms_up_once_and_the_sweep_reports_it(
        threads_client: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = parse_spec(ACTIVE)
    EVALUATED.clear()
    monkeypatch.setattr(runner, "evaluate_chunk", _recording_evaluate)
    start = time.perf_counter()
    result = run_sweep(spec, scheduler=threads_client, chunk_size=1)
    elapsed = time.perf_counter() - start
    monkeypatch.undo()
    workers = sorted(threads_client.scheduler_info()["workers"])
    warm = [duration for duration in EVALUATED if duration < spec.duration]
    tasks = [duration for duration in EVALUATED if duration == spec.duration]
    assert len(warm) == len(workers) == 2  # once per worker (client.run), not once per task
    assert len(tasks) == result.n_chunks == 8
    assert 0 < result.warmup_s < elapsed and result.dataset.attrs["warmup_s"] == result.warmup_s
    local = run_sweep(spec)
    np.testing.assert_allclose(result.dataset["rms_error"].values,
                               local.dataset["rms_error"].values, rtol=1e-12)


def test_a_worker_killed_mid_sweep_changes_nothing() -> None:
    spec = parse_spec(ACTIVE)
    local = run_sweep(spec)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None,
                                       worker_dashboard_address=None)
    killed: list[int] = []
    try:
        with distributed.Client(cluster) as client:
            pids = client.run(os.getpid)  # worker address -> its process id

            def kill_one(done: int, total: int) -> None:
                # After the first finished task, SIGKILL a worker (it holds queued tasks).
                if not killed and done < total:
                    pid = sorted(pids.values())[0]
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)

            remote = run_sweep(spec, scheduler=client, chunk_size=1, progress=kill_one)
            after = client.run(os.getpid)
    finally:
        cluster.close()
    assert killed and killed[0] not in after.values()  # the worker really died
    for name in local.dataset.data_vars:
        np.testing.assert_array_equal(remote.dataset[name].values, local.dataset[name].values)


def _sweep_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = run(args)
    return code, capsys.readouterr().err


def test_unwritable_output_folder_is_one_line(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC_TOML)
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the output folder should be\n")
    targets = [blocker / "out.csv"]
    if os.geteuid() != 0:  # root writes into a 0o500 folder anyway
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        targets.append(locked / "out.csv")
    for target in targets:
        code, err = _sweep_cli(["sweep", str(spec), "--no-progress", "--csv", str(target)],
                               capsys)
        assert code == 2, err
        assert err.startswith("error: ") and err.strip().count("\n") == 0, err
        assert "Traceback" not in err and str(target.parent.name) in err, err
        assert not target.exists()


def test_full_disk_is_one_line_and_leaves_nothing(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str],
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    from webtension.sweep import output

    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC_TOML)
    out = tmp_path / "out"
    out.mkdir()

    def disk_full(path: Any, text: str) -> None:
        # As a full disk fails a write: part of the data lands, then ENOSPC.
        with open(path, "w") as handle:
            handle.write(text[: len(text) // 2])
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(output, "write_text_atomic", disk_full)
    code, err = _sweep_cli(["sweep", str(spec), "--no-progress", "--csv", str(out / "grid.csv"),
                            "--plot", str(out / "grid.png")], capsys)
    assert code == 2, err
    assert err.startswith("error: ") and err.strip().count("\n") == 0, err
    assert "cannot write " in err and "grid.csv: no space left on device" in err, err
    assert sorted(p.name for p in out.iterdir()) == []  # no temporary or partial file left
