"""Servers the tests start themselves on 127.0.0.1 and stop after: PostgreSQL and a Dask
scheduler with its workers. Each helper skips the test, saying why, only when the
server cannot be had on this machine."""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

STARTUP_TIMEOUT_S = 60
POSTGRES_USER = "mousesim"
SERVER_ACCOUNT = "postgres"
"""PostgreSQL refuses to run as root: as root, the server runs as this account (Debian's)."""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _postgres_bin() -> Path | None:
    found = shutil.which("initdb") or shutil.which("pg_ctl")
    if found:
        return Path(found).resolve().parent
    candidates = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))  # Debian's package
    return Path(candidates[-1]).parent if candidates else None


def _as_server_account() -> list[str]:
    if os.geteuid() != 0:
        return []
    runuser = shutil.which("runuser")
    try:
        import pwd

        pwd.getpwnam(SERVER_ACCOUNT)
    except KeyError:
        runuser = None
    if not runuser:
        pytest.skip(f"running as root without a {SERVER_ACCOUNT!r} account and runuser: "
                    "PostgreSQL will not start as root")
    return [runuser, "-u", SERVER_ACCOUNT, "--"]


@contextlib.contextmanager
def postgres_server():
    """A fresh PostgreSQL cluster on 127.0.0.1; yields its URL (the ``postgres`` database)."""
    pytest.importorskip("psycopg", reason="the PostgreSQL driver (pip install "
                        "'mousesim[postgres]') is not installed")
    bin_dir = _postgres_bin()
    if bin_dir is None:
        pytest.skip("no PostgreSQL server on this machine (Debian: apt-get install postgresql)")
    prefix = _as_server_account()
    folder = Path(tempfile.mkdtemp(prefix="mousesim-pg-"))
    data, port = folder / "data", free_port()
    if prefix:
        import pwd

        account = pwd.getpwnam(SERVER_ACCOUNT)
        os.chown(folder, account.pw_uid, account.pw_gid)
        folder.chmod(0o700)
    try:
        subprocess.run([*prefix, str(bin_dir / "initdb"), "-D", str(data), "-U", POSTGRES_USER,
                        "-A", "trust", "--no-sync", "-E", "UTF8"], check=True,
                       capture_output=True, timeout=STARTUP_TIMEOUT_S)
        subprocess.run([*prefix, str(bin_dir / "pg_ctl"), "-D", str(data), "-l",
                        str(folder / "server.log"), "-w", "-t", str(STARTUP_TIMEOUT_S), "-o",
                        f"-h 127.0.0.1 -p {port} -k {folder} -F", "start"], check=True,
                       capture_output=True, timeout=STARTUP_TIMEOUT_S + 10)
        yield f"postgresql://{POSTGRES_USER}@127.0.0.1:{port}/postgres"
    finally:
        subprocess.run([*prefix, str(bin_dir / "pg_ctl"), "-D", str(data), "-m", "immediate",
                        "stop"], capture_output=True, timeout=STARTUP_TIMEOUT_S, check=False)
        shutil.rmtree(folder, ignore_errors=True)


def _dask_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "distributed.cli.dask_" + args[0], *args[1:]]


@contextlib.contextmanager
def dask_cluster(workers: int = 2):
    """A Dask scheduler and ``workers`` single-thread worker processes (no nanny, so a
    killed worker stays dead) on 127.0.0.1; yields (address, worker processes)."""
    pytest.importorskip("distributed", reason="Dask's distributed (pip install "
                        "'mousesim[cluster]') is not installed")
    from distributed import Client

    address = f"tcp://127.0.0.1:{free_port()}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen(_dask_command("scheduler", "--host", "127.0.0.1", "--port",
                                            address.rsplit(":", 1)[1], "--no-dashboard"),
                              **quiet)]
    try:
        procs += [subprocess.Popen(_dask_command("worker", address, "--nthreads", "1",
                                                 "--no-nanny", "--no-dashboard"), **quiet)
                  for _ in range(workers)]
        with Client(address, timeout=STARTUP_TIMEOUT_S) as client:
            client.wait_for_workers(workers, timeout=STARTUP_TIMEOUT_S)
        yield address, procs[1:]
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


def wait_for(condition, timeout_s: float, poll_s: float = 0.2) -> bool:
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(poll_s)
    return condition()
