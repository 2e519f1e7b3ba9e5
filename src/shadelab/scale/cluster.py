"""Where the frames of a sweep or an animation, and the bands of a tiled render, are rendered.

- ``workers=1``: in this process, one after another, each on all the cores; Dask is not imported.
- By default: a Dask ``LocalCluster`` sized to the machine, one worker process per core, one
  thread each, made for the work and closed after it.
- ``scheduler`` (an address such as ``tcp://host:8786``, or the environment's
  ``DASK_SCHEDULER_ADDRESS``): the workers of an existing cluster.
- ``client``: a ``dask.distributed.Client`` of the caller's, left open.

Dask's distributed scheduler is an extra (``pip install "shadelab[scale]"``). Work goes to the
workers as tasks; a task on a worker that dies is run again on another, so a killed worker
costs only its own frames. In a notebook the cluster's dashboard link is printed when it is made.
"""

import logging
import os
import sys
from contextlib import contextmanager

from ..scene.fields import SceneError, integer
from .jobs import Job

INSTALL = 'pip install "shadelab[scale]"'
ADDRESS = "DASK_SCHEDULER_ADDRESS"


def distributed():
    """The ``distributed`` module, or the SceneError saying what to install."""
    try:
        import distributed as module
    except ImportError as error:
        missing = (error.name or "distributed").split(".")[0]
        raise SceneError(f"rendering on several workers needs Dask's distributed scheduler ({missing} is missing): "
                         f"{INSTALL}, or --workers 1 (workers=1) renders in this process", "workers") from None
    return module


def check(client=None, workers=None, scheduler=None):
    """(workers, scheduler) as ``connect`` takes them, checked (Dask importable where it is
    needed), so that a command stops before any work where they are wrong."""
    if workers is not None:
        workers = integer(workers, "workers", 1)
    if scheduler is None and workers != 1:
        scheduler = os.environ.get(ADDRESS) or None
    if client is None and workers == 1 and scheduler is not None:
        raise SceneError(f"1 worker renders in this process: leave it out to render on {scheduler}", "workers")
    if client is None and workers != 1:
        distributed()
    return workers, scheduler


@contextmanager
def connect(client=None, workers=None, scheduler=None):
    """A Client to render on, or None for this process (see the module); a cluster made here
    is closed on the way out, whatever ends the work (Ctrl-C too)."""
    workers, scheduler = check(client, workers, scheduler)
    if client is not None or workers == 1:
        yield client
        return
    module = distributed()
    if scheduler is not None:
        try:
            client = module.Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as error:
            raise SceneError(f"cannot reach the Dask scheduler at {scheduler}: {error}", "scheduler") from None
        cluster = None
    else:
        cluster = module.LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                      processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL)
        client = module.Client(cluster)
    try:
        _show_dashboard(client)
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def results(client, function, items):
    """(index, ``function(*item)``) for each of ``items`` (tuples of arguments), as each is done:
    in order in this process (``client`` None), else as Dask tasks, each Job among the
    arguments sent once, as a task of its own that the others depend on (each worker fetches
    it once; Dask runs it again if the workers holding it die). Work not done when the caller
    stops (an error, Ctrl-C) is cancelled."""
    if client is None:
        for index, item in enumerate(items):
            yield index, function(*item)
        return
    module = distributed()
    held = {}
    for item in items:
        for part in item:
            if isinstance(part, Job) and part.digest not in held:
                held[part.digest] = client.submit(_same, part, pure=False)
    futures = [client.submit(function, *[held[p.digest] if isinstance(p, Job) else p for p in item], pure=False)
               for item in items]
    pending = {future.key: (index, future) for index, future in enumerate(futures)}
    done = module.as_completed(futures)
    del futures
    try:
        for future in done:
            index = pending.pop(future.key)[0]
            try:
                result = future.result()
            except module.KilledWorker as error:
                raise SceneError(f"the workers died rendering item {index} ({error})", "workers") from None
            del future
            yield index, result
    finally:
        client.cancel([future for _, future in pending.values()] + list(held.values()))


def _same(value):
    return value


def _show_dashboard(client):
    """In a Jupyter notebook, the link to the cluster's dashboard."""
    shell = getattr(sys.modules.get("IPython"), "get_ipython", lambda: None)()
    if shell is not None and hasattr(shell, "kernel"):
        print(f"Dask dashboard: {client.dashboard_link}")
