"""Where evaluation units run: local worker processes that never outlive the sweep, the connection
to a Dask scheduler, and the checks a worker makes before it starts a unit.

- :func:`local_pool`: a :class:`concurrent.futures.ProcessPoolExecutor` whose workers ignore
  SIGINT (the parent decides), die with the parent (Linux ``PR_SET_PDEATHSIG``), and are
  terminated when the sweep is interrupted (SIGINT, or SIGTERM, which the parent turns into
  :class:`SweepInterrupted` while the pool runs). Finished units stay on disk; the rerun resumes.
- :func:`connect_dask`: a ``dask.distributed.Client`` after a handshake with the scheduler bounded
  by ``timeout_s``; an unreachable address raises :class:`SchedulerUnreachable` (one line).
- :func:`unit_path_problems`: what a unit needs to open on its worker (the log, the results
  directory, the asset database, the checkpoint directory), each an absolute path chosen on the
  client, checked on the worker; the message names the worker (Dask address or host and pid).
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

from teleop_sim.evaluate.session import EvaluationError

if TYPE_CHECKING:  # the command line imports this module for a constant: the rest loads when used
    import concurrent.futures as cf

#: Seconds to wait for the Dask scheduler's handshake (``--scheduler-timeout``).
DEFAULT_SCHEDULER_TIMEOUT_S = 5.0
#: Seconds a terminated local worker gets to exit before it is killed.
_TERMINATE_GRACE_S = 5.0


class SweepInterrupted(KeyboardInterrupt):
    """The sweep was stopped by a signal; ``signum`` says which (SIGINT or SIGTERM)."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = int(signum)


class SchedulerUnreachable(EvaluationError):
    """The Dask scheduler did not answer within the timeout (or the address is not one)."""

    def __init__(self, address: str, reason: str):
        super().__init__(f"cannot reach Dask scheduler {address}: {reason}")
        self.address = address


# -- the worker's identity and what it can see -----------------------------------------------------
def worker_name() -> str:
    """``Dask worker tcp://10.0.0.7:40123 on node7`` on a Dask worker, else ``worker process 4242 on HOST``."""
    import socket

    host = socket.gethostname()
    if "distributed" in sys.modules:  # only a Dask worker has imported it without our asking
        try:
            from distributed import get_worker
            return f"Dask worker {get_worker().address} on {host}"
        except ValueError:  # not inside a Dask task
            pass
    return f"worker process {os.getpid()} on {host}"


def unit_path_problems(log: str | None, out_dir: str, assets_dir: str | None,
                       checkpoint_dir: str | None) -> list[str]:
    """Paths a unit needs that this process cannot use, as messages naming this worker.

    Args:
        log: the session log (None: the session travelled with the task).
        out_dir: the results directory; ``out_dir/units`` was made by the client, so a worker
            that does not see it is not on the client's filesystem.
        assets_dir: the asset database directory, when the sweep names one.
        checkpoint_dir: the checkpoint directory, when the unit's method loads checkpoints.
    """
    problems = []
    where = worker_name()
    shared = (" (paths are resolved on the client; every Dask worker must see them, e.g. on a shared filesystem)"
              if where.startswith("Dask") else "")
    if log is not None and not (Path(log).is_file() and os.access(log, os.R_OK)):
        problems.append(f"{where} cannot read log {log}{shared}")
    units = Path(out_dir, "units")
    if not units.is_dir():
        problems.append(f"{where} cannot see the results directory {units}{shared}")
    if assets_dir is not None and not Path(assets_dir, "index.json").is_file():
        problems.append(f"{where} finds no asset database at {assets_dir} (expected {Path(assets_dir, 'index.json')})"
                        f"{shared}")
    if checkpoint_dir is not None and not Path(checkpoint_dir).is_dir():
        problems.append(f"{where} cannot see checkpoint directory {checkpoint_dir}{shared}")
    return problems


# -- local processes -------------------------------------------------------------------------------
def _worker_init(parent_pid: int) -> None:
    """In each local worker: leave SIGINT to the parent, SIGTERM terminates, die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a forked worker inherits the parent's handler
    if sys.platform.startswith("linux"):
        import ctypes
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):  # pragma: no cover - no prctl: rely on the parent's cleanup
            pass
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def _raise_interrupted(signum, frame):
    raise SweepInterrupted(signum)


def stop_workers(pool: cf.ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the pool's worker processes now (terminate, then kill)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        with contextlib.suppress(Exception):
            p.terminate()
    for p in procs:
        with contextlib.suppress(Exception):
            p.join(_TERMINATE_GRACE_S)
            if p.is_alive():
                p.kill()
                p.join(_TERMINATE_GRACE_S)


@contextlib.contextmanager
def local_pool(max_workers: int) -> Iterator[cf.ProcessPoolExecutor]:
    """A process pool that leaves no worker behind, however the block ends.

    Inside the block (main thread only) SIGTERM raises :class:`SweepInterrupted` like SIGINT
    raises KeyboardInterrupt; on any exception the workers are terminated before it propagates.
    On a normal exit the pool shuts down as usual (all submitted work finished).
    """
    import concurrent.futures as cf

    pool = cf.ProcessPoolExecutor(max_workers=max_workers, initializer=_worker_init, initargs=(os.getpid(),))
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _raise_interrupted)
    try:
        yield pool
    except BaseException:
        stop_workers(pool)
        raise
    else:
        pool.shutdown(wait=True)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


# -- Dask ------------------------------------------------------------------------------------------
def connect_dask(address: str, timeout_s: float = DEFAULT_SCHEDULER_TIMEOUT_S):
    """A ``dask.distributed.Client`` for ``address``, or :class:`SchedulerUnreachable` within about
    ``timeout_s`` seconds (a handshake first, so that a failed connection leaves no half-made client)."""
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float)) or not 0 < timeout_s <= 3600:
        raise ValueError(f"the scheduler timeout must be a number of seconds in (0, 3600], got {timeout_s!r}")
    import asyncio

    from dask.distributed import Client
    from distributed.comm import connect

    async def handshake():
        comm = await connect(address, timeout=timeout_s)
        await comm.close()

    def one_line(e: BaseException) -> str:
        text = " ".join(str(e).split()) or type(e).__name__
        cause = e.__cause__ or e.__context__
        why = re.sub(r"^in <[^>]*>:\s*", "", " ".join(str(cause).split())) if cause is not None else ""
        if why and why not in text:  # e.g. "ConnectionRefusedError: [Errno 111] Connection refused"
            text += f" ({why})"
        return text if isinstance(e, OSError) else f"{type(e).__name__}: {text}"

    try:
        asyncio.get_running_loop()
        in_loop = True
    except RuntimeError:
        in_loop = False
    try:
        if not in_loop:  # inside a running event loop the client's own timeout has to do
            asyncio.run(asyncio.wait_for(handshake(), timeout_s + 1.0))
        return Client(address, timeout=timeout_s)
    except (Exception, asyncio.TimeoutError) as e:  # noqa: BLE001 - any failure here means unreachable
        reason = f"no answer within {timeout_s:g} s" if isinstance(e, asyncio.TimeoutError) else one_line(e)
        raise SchedulerUnreachable(address, reason) from None
