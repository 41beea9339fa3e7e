"""A real local Dask cluster for tests and benchmarks: ``dask scheduler`` + ``dask worker`` processes.

    with local_cluster(n_workers=2) as address:
        build_dataset(spec, out, scheduler=address)

The processes run on 127.0.0.1 only, each worker with one thread; they are
terminated when the block ends.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def local_cluster(n_workers: int = 2, timeout_s: float = 60.0) -> Iterator[str]:
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).with_name("dask"))
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL,
             "start_new_session": True, "env": env}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], **quiet)]
    try:
        time.sleep(1.0)
        for _ in range(n_workers):
            procs.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1",
                                           "--nworkers", "1", "--no-dashboard"], **quiet))
        with Client(address, timeout=f"{timeout_s:.0f}s") as c:
            c.wait_for_workers(n_workers, timeout=timeout_s)
        yield address
    finally:
        for p in procs:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
