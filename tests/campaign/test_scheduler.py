"""A campaign on a running Dask scheduler with two worker processes (started here, on loopback) gives the
same summary as on a local cluster of one worker; and batch -j gives the same table as batch alone."""

import csv
import json
import subprocess
import sys
import time

import pytest
from campaign_helpers import SCENARIOS, campaign_text

from taxitest.cli import main

pytestmark = pytest.mark.slow

GRID = (
    '[parameters."disturbance.force[0]"]\nvalues = [-4.0, -1.0]\n[parameters."controller.horizon"]\nvalues = [8, 20]\n'
)


def _rows(path, drop=("wall_s",)):
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(fh)]


@pytest.fixture
def scheduler(tmp_path):
    """A dask scheduler and a dask worker with two worker processes, all on 127.0.0.1."""
    address_file = tmp_path / "scheduler.json"
    common = ["--no-dashboard"]
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--scheduler-file",
                str(address_file),
                *common,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while not address_file.exists() or not address_file.read_text().strip():
            assert time.monotonic() < deadline, "the scheduler did not start"
            time.sleep(0.2)
        address = json.loads(address_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_worker",
                    address,
                    "--nworkers",
                    "2",
                    "--nthreads",
                    "1",
                    "--host",
                    "127.0.0.1",
                    *common,
                ],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        from distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=120)
            pids = client.run(lambda: __import__("os").getpid())
        yield address, set(pids.values())
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_the_same_grid_on_a_scheduler_with_two_workers_gives_the_same_summary(tmp_path, scheduler, capsys):
    address, worker_pids = scheduler
    assert len(worker_pids) == 2
    campaign = tmp_path / "grid.toml"
    campaign.write_text(campaign_text("klaf_mpc_crosswind.toml", GRID, method="grid", samples=None))
    main(["sweep", str(campaign), "--out", str(tmp_path / "cluster"), "--scheduler", address])
    assert f"scheduler {address} with 2 worker processes" in capsys.readouterr().out
    main(["sweep", str(campaign), "--out", str(tmp_path / "local"), "--workers", "1"])
    cluster, local = _rows(tmp_path / "cluster" / "summary.csv"), _rows(tmp_path / "local" / "summary.csv")
    assert len(cluster) == 4 and cluster == local
    assert {r["failed"] for r in cluster} == {"True", "False"}


def test_an_unreachable_scheduler_is_one_line_and_exit_2(tmp_path):
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    campaign = tmp_path / "grid.toml"
    campaign.write_text(campaign_text("klaf_mpc_crosswind.toml", GRID, method="grid", samples=None))
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "taxitest",
            "sweep",
            str(campaign),
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            f"tcp://127.0.0.1:{port}",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot connect" in lines[0] and f"127.0.0.1:{port}" in lines[0], result.stderr


def test_batch_on_two_workers_gives_the_same_table(tmp_path):
    files = []
    for condition in ("none", "crosswind"):
        text = (SCENARIOS / f"klaf_mpc_{condition}.toml").read_text().replace('to = "RWY 28"', 'to = "HS 05/23 A#24"')
        files.append(tmp_path / f"{condition}.toml")
        files[-1].write_text(text)
    assert main(["batch", *map(str, files), "--out", str(tmp_path / "serial"), "--no-plots"]) == 0
    assert main(["batch", *map(str, files), "--out", str(tmp_path / "parallel"), "--no-plots", "-j", "2"]) == 0
    timing = ("solve_ms_median", "solve_ms_p95", "real_time_factor")
    serial, parallel = (_rows(tmp_path / d / "summary.csv", timing) for d in ("serial", "parallel"))
    assert serial == parallel and [r["scenario"] for r in parallel] == ["klaf_mpc_none", "klaf_mpc_crosswind"]
    for name in ("klaf_mpc_none", "klaf_mpc_crosswind"):
        assert (tmp_path / "parallel" / name / "log.csv").read_bytes() == (
            tmp_path / "serial" / name / "log.csv"
        ).read_bytes() or _same_log_but_timing(tmp_path, name)


def _same_log_but_timing(tmp_path, name):
    from taxitest.recorder import read_log

    a, b = (read_log(tmp_path / d / name / "log.csv") for d in ("serial", "parallel"))
    return {k: v for k, v in a.items() if k != "solve_ms"} == {k: v for k, v in b.items() if k != "solve_ms"}
