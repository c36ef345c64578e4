"""The cluster path and the local worker pool: absolute paths, worker-side checks, an unreachable
scheduler, and no worker process left behind when ``teleop-sim evaluate`` is killed."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pandas as pd
import pytest

from teleop_sim.evaluate import EvalConfig, SweepConfig, read_results, run_sweep
from teleop_sim.resources import checkpoint_dir

REPO = Path(__file__).resolve().parents[1]
#: Columns that hold measured times (they differ between any two runs); everything else must be equal.
TIMED = ("compute", "latency", "ready", "finish", "wall", "hz", "_s_", "elapsed")


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """``root/`` with ``logs/`` (two bedroom sessions recorded by the rendered robot over an ideal
    link, ids 3 and 7), ``oracle-logs/room5.mcap`` (one by the oracle robot), ``assets/`` (a small
    procedural database), ``ckpt/`` (the packaged oracle Incremental3D bedroom model) and
    ``rendered-set/`` (a tiny untrained Incremental3D model saved as trained for the rendered robot)."""
    from teleop_sim.link import LinkConfig
    from teleop_sim.record import SessionConfig, record_session
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_split

    root = tmp_path_factory.mktemp("cluster")
    assets = build_asset_database(seed=0, per_class=2)
    assets.save(root / "assets")
    cfg = SessionConfig(link=LinkConfig(model="ideal"), streams=())
    rooms = generate_split("bedroom", "test", 8, 0, assets)
    for i in (3, 7):
        record_session(rooms[i], root / "logs" / f"room{i}.mcap", cfg, seed=i, assets=assets)
    record_session(rooms[5], root / "oracle-logs" / "room5.mcap", replace(cfg, perception_mode="oracle"), seed=5,
                   assets=assets)
    (root / "ckpt").mkdir()
    shutil.copy(checkpoint_dir() / "incremental3d-bedroom.pt", root / "ckpt")
    import torch
    from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
    from inc3d.train.checkpoint import save_checkpoint
    from inc3d.vocab import DEFAULT_VOCABULARY
    torch.manual_seed(0)
    net = SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4), DEFAULT_VOCABULARY, assets.feature_dim,
                        NormStats.identity(assets.feature_dim))
    save_checkpoint(root / "rendered-set" / "incremental3d-bedroom.pt", net, "incremental3d", "bedroom",
                    NormStats.identity(assets.feature_dim), perception="rendered")
    return root


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A one-worker ``distributed.LocalCluster`` (a separate process) whose worker runs in another
    working directory than this process; yields ``(client, worker cwd)``."""
    distributed = pytest.importorskip("distributed")
    elsewhere = tmp_path_factory.mktemp("worker-cwd")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                  worker_dashboard_address=None) as c, distributed.Client(c) as client:
        client.run(os.chdir, str(elsewhere))
        assert set(client.run(os.getcwd).values()) == {str(elsewhere)}
        yield client, elsewhere


def _untimed(df: pd.DataFrame) -> pd.DataFrame:
    keep = [c for c in df.columns if not any(t in c for t in TIMED)]
    return df[keep].sort_values([c for c in ("session", "method", "step", "object_id") if c in keep],
                                ignore_index=True)


def _relative_sweep(out: str, **kw) -> SweepConfig:
    """The sweep with every path relative to the working directory (the root of ``world``); the
    oracle checkpoint on the rendered robot's logs, allowed."""
    return SweepConfig(["logs/room3.mcap", "logs/room7.mcap"], ["passthrough", "incremental3d"], out,
                       eval=EvalConfig(n_points=60), assets_dir="assets", checkpoint_dir="ckpt",
                       allow_perception_mismatch=True, **kw)


def test_dask_workers_in_another_directory_give_the_local_results(world, cluster, monkeypatch):
    client, elsewhere = cluster
    monkeypatch.chdir(world)
    local = run_sweep(_relative_sweep("out-local", workers=0))
    assert not local.failed and len(local.computed) == 4
    # through the scheduler address, as `teleop-sim evaluate --scheduler` does (connect_dask)
    dask = run_sweep(_relative_sweep("out-dask", scheduler=client.scheduler.address))
    assert not dask.failed, dask.failed
    assert sorted(dask.computed) == sorted(local.computed)
    assert not list(elsewhere.iterdir())  # nothing was written where the worker runs
    a, b = read_results(world / "out-local"), read_results(world / "out-dask")
    for table in ("sessions", "updates", "objects"):
        assert len(a[table]) > 0
        pd.testing.assert_frame_equal(_untimed(a[table]), _untimed(b[table]))


def test_dask_units_use_the_set_of_each_logs_perception(world, cluster, tmp_path, monkeypatch):
    """The set directories are resolved on the client: the worker, started before the variable
    was set, still evaluates the rendered log with the set the client points at."""
    client, _ = cluster
    monkeypatch.setenv("TELEOP_SIM_CHECKPOINTS_RENDERED", str(world / "rendered-set"))
    cfg = SweepConfig([world / "logs" / "room3.mcap", world / "oracle-logs" / "room5.mcap"], ["incremental3d"],
                      tmp_path / "out", eval=EvalConfig(n_points=60), assets_dir=world / "assets")
    res = run_sweep(cfg, client=client)
    assert not res.failed, res.failed
    s = read_results(tmp_path / "out")["sessions"].set_index("session")
    assert s.loc["room3", ["perception", "checkpoint_set", "checkpoint_dir"]].tolist() == \
        ["rendered", "rendered", str(world / "rendered-set")]
    assert s.loc["room5", ["perception", "checkpoint_set", "checkpoint_dir"]].tolist() == \
        ["oracle", "oracle", str(checkpoint_dir("oracle"))]


def test_a_worker_that_cannot_see_a_path_names_itself_and_the_path(world, cluster, tmp_path):
    client, _ = cluster
    missing = tmp_path / "not-on-the-worker"
    (address,) = client.scheduler_info()["workers"]
    cfg = SweepConfig([world / "logs" / "room3.mcap"], ["incremental3d", "passthrough"], tmp_path / "out",
                      eval=EvalConfig(n_points=60), assets_dir=world / "assets", checkpoint_dir=missing)
    res = run_sweep(cfg, client=client)
    # the trained method needs the checkpoints; passthrough does not, and runs
    assert res.computed == ["room3__passthrough__none__realtime"]
    (err,) = res.failed.values()
    assert err.startswith(f"Dask worker {address} on {socket.gethostname()} cannot see checkpoint directory "
                          f"{missing} (paths are resolved on the client")


def test_unit_paths_are_absolute_and_checked_where_the_unit_runs(world, tmp_path, monkeypatch):
    from teleop_sim.evaluate.sweep import run_unit
    from teleop_sim.evaluate.workers import unit_path_problems

    monkeypatch.chdir(world)
    (unit,) = _relative_sweep("out-abs", workers=0).units()[:1]
    assert unit.source == str(world / "logs" / "room3.mcap") and unit.out_dir == str(world / "out-abs")
    assert unit.assets_dir == str(world / "assets") and unit.checkpoint_dir == str(world / "ckpt")
    me = f"worker process {os.getpid()} on {socket.gethostname()}"
    assert unit_path_problems(str(world / "logs"), str(tmp_path), str(tmp_path), str(tmp_path / "c")) == [
        f"{me} cannot read log {world / 'logs'}",
        f"{me} cannot see the results directory {tmp_path / 'units'}",
        f"{me} finds no asset database at {tmp_path} (expected {tmp_path / 'index.json'})",
        f"{me} cannot see checkpoint directory {tmp_path / 'c'}"]
    out = run_unit(unit)  # out-abs/units was never made: the unit fails, naming it, and writes nothing
    assert out["status"] == "failed" and out["error"] == f"{me} cannot see the results directory " \
                                                         f"{world / 'out-abs' / 'units'}"
    assert not (world / "out-abs").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_scheduler_is_one_line_within_the_timeout(world, capsys):
    from teleop_sim.cli import main

    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.monotonic()
    rc = main(["evaluate", str(world / "logs"), "--out", str(world / "out-unreachable"), "--scheduler", address,
               "--scheduler-timeout", "0.5"])
    elapsed = time.monotonic() - t0
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith(f"teleop-sim evaluate: error: cannot reach Dask scheduler {address}: ")
    assert err.count("\n") == 1 and "Traceback" not in err
    assert elapsed < 15  # dask's own default waits 30 s, then raises a traceback
    assert not (world / "out-unreachable").exists()
    for bad in ("0", "nan", "-2"):
        assert main(["evaluate", str(world / "logs"), "--out", str(world / "o"), "--scheduler", address,
                     "--scheduler-timeout", bad]) == 2
        assert "scheduler timeout must be a number of seconds in (0, 3600]" in capsys.readouterr().err


def _descendants(pid: int) -> list[int]:
    import psutil
    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _alive(pid: int) -> bool:
    import psutil
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_killing_evaluate_leaves_no_worker_process(world, tmp_path, signum):
    pytest.importorskip("psutil")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    cmd = [sys.executable, "-m", "teleop_sim.cli", "evaluate", str(world / "logs"), "--methods", "passthrough",
           "--noise-sweep", "--points", "60", "--assets", str(world / "assets"), "--workers", "2", "--out", str(out)]
    # A non-interactive shell that runs the suite as a background job (as CI may) starts its children
    # with SIGINT ignored, and Python keeps an inherited ignore; restore the default, as an
    # interactive terminal has it, so that the SIGINT case tests the command and not the launcher.
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    workers = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:  # both workers up, one unit done
            workers = _descendants(proc.pid)
            if len(workers) >= 2 and list((out / "units").glob("*/session.json")):
                break
            time.sleep(0.05)
        assert proc.poll() is None and len(workers) >= 2, "evaluate ended before it could be killed"
        proc.send_signal(signum)  # to the parent only, as `kill` does
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 128 + signum, err
        assert f"interrupted by {signal.Signals(signum).name}" in err and "Traceback" not in err
        deadline = time.monotonic() + 10
        while any(map(_alive, workers)) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert [p for p in workers if _alive(p)] == []
        done = list((out / "units").glob("*/session.json"))
        assert 1 <= len(done) < 42  # 2 logs x 21 noise settings: interrupted, finished units kept
    finally:  # whatever happened, leave nothing of ours running
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        for pid in workers:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
