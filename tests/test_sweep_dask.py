"""Sweeps on a real Dask cluster (``distributed.LocalCluster``) and the ``webtension sweep`` CLI."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from webtension.cli.main import main
from webtension.sweep import parse_spec, run_sweep

distributed = pytest.importorskip("distributed")

PASSIVE = {"sweep": {"model": "passive", "name": "passive-grid"},
           "axes": {"dancer.mass": {"start": 0.5, "stop": 6.0, "num": 7},
                    "dancer.spring": [0.0, 200.0, 400.0, 800.0, 1600.0]}}
ACTIVE = {"sweep": {"model": "active", "duration": 2.0, "settle_time": 1.0, "compiled": False},
          "controller": {"name": "pi", "kp": 0.0003},
          "axes": {"controller.ki": [0.0, 0.002, 0.004]}}

SPEC_TOML = """
[sweep]
model = "passive"
name = "cli-grid"
metric = "reduction_percent"

[base]
"section.speed" = "200 fpm"

[axes]
"dancer.mass" = {start = 0.5, stop = 6.0, num = 4}
"dancer.spring" = [0, 400, 1600]
"""


@pytest.fixture(scope="module")
def client() -> Iterator[object]:
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                       dashboard_address=None)
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def test_dask_matches_local_for_the_passive_model(client: object) -> None:
    spec = parse_spec(PASSIVE)
    local = run_sweep(spec)
    seen: list[int] = []
    remote = run_sweep(spec, scheduler=client, chunk_size=4,
                       progress=lambda done, total: seen.append(done))
    for name in local.dataset.data_vars:
        np.testing.assert_array_equal(remote.dataset[name].values, local.dataset[name].values)
    assert remote.n_chunks == 9 and sorted(seen) == seen and seen[-1] == 35
    assert remote.scheduler.startswith(("inproc://", "tcp://"))


def test_dask_by_address_for_the_active_model(client: object) -> None:
    spec = parse_spec(ACTIVE)
    local = run_sweep(spec)
    address = client.scheduler.address  # type: ignore[attr-defined]
    remote = run_sweep(spec, scheduler=address, chunk_size=1)
    np.testing.assert_allclose(remote.dataset["rms_error"].values,
                               local.dataset["rms_error"].values, rtol=1e-12)
    assert remote.scheduler == address


def test_bad_scheduler_address_is_a_parameter_error() -> None:
    from webtension.errors import ParameterError

    with pytest.raises(ParameterError, match="scheduler"):
        run_sweep(parse_spec(PASSIVE), scheduler="tcp://127.0.0.1:9")


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
        raise SystemExit(0)
    out = capsys.readouterr()
    return int(info.value.code or 0), out.out, out.err


def test_cli_sweep_local_writes_csv_netcdf_and_plot(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    import pandas as pd

    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC_TOML)
    csv, nc, png = tmp_path / "grid.csv", tmp_path / "grid.nc", tmp_path / "grid.png"
    code, out, _ = _run(["sweep", str(spec), "--csv", str(csv), "--netcdf", str(nc),
                         "--plot", str(png), "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["n_points"] == 12 and data["scheduler"] == "local"
    assert data["points_per_s"] == pytest.approx(12 / data["elapsed_s"], rel=1e-12)
    frame = pd.read_csv(csv)
    assert len(frame) == 12 and {"dancer.mass", "dancer.spring", "reduction_percent"} <= set(
        frame.columns)
    assert data["best"]["reduction_percent"] == pytest.approx(frame["reduction_percent"].max())
    assert nc.stat().st_size > 0 and png.stat().st_size > 1000


def test_cli_sweep_on_a_cluster(tmp_path: Path, client: object,
                                capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "grid.toml"
    spec.write_text(SPEC_TOML)
    address = client.scheduler.address  # type: ignore[attr-defined]
    code, out, err = _run(["sweep", str(spec), "--scheduler", address,
                           "--csv", str(tmp_path / "r.csv")], capsys)
    assert code == 0, err
    assert "12 points" in out and address in out


@pytest.mark.parametrize(("text", "match"), [
    ("[sweep]\nmodel = 'x'\n[axes]\n'dancer.mass' = [1]\n", "sweep.model"),
    ("[sweep\n", "valid TOML"),
])
def test_cli_sweep_bad_spec_exits_2(tmp_path: Path, text: str, match: str,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    code, _, err = _run(["sweep", str(spec), "--no-progress"], capsys)
    assert code == 2 and match in err and err.strip().count("\n") == 0
