"""A Dask cluster to run work on (``--scheduler tcp://HOST:PORT``): the optional
``cluster`` extra, ``pip install "mousesim[cluster]"``."""

from __future__ import annotations

from .errors import InputError

CONNECT_TIMEOUT_S = 10
"""How long to wait for a Dask scheduler that does not answer."""


def connect(scheduler: str):
    """A ``distributed.Client`` of the scheduler, or an InputError saying why not."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError(None, None, "--scheduler needs Dask's distributed package: "
                         "pip install 'mousesim[cluster]'") from None
    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except (OSError, ValueError) as error:
        raise InputError(None, None, f"--scheduler {scheduler}: cannot connect: "
                         f"{str(error).splitlines()[0]}") from None
