"""Where the frames of a sweep or an animation, and the bands of a tiled render, are rendered.

- By default (and with ``workers=1``): in this process, one after another, each on all the
  cores (one process already uses every core through the compiled loops' threads), what comes
  after a frame's render (its PNG, its file) done on a second thread while the next one renders.
  Dask is not imported.
- ``workers=K``, K >= 2: a Dask ``LocalCluster`` of K worker processes, one thread each, made
  for the work and closed after it.
- ``scheduler`` (an address such as ``tcp://host:8786``; with neither given, the environment's
  ``DASK_SCHEDULER_ADDRESS``): the workers of an existing cluster.
- ``client``: a ``dask.distributed.Client`` of the caller's, left open.

Dask's distributed scheduler is an extra (``pip install "shadelab[scale]"``). Before the first
task each worker is asked which shadelab it imports: another version is refused, a worker that
has none is left out with a warning, and a cluster with no worker that can render, after
``wait()`` seconds, is one line saying so. The scene's Jobs are scattered to the workers, once
each; a task on a worker that dies is run again on another, so a killed worker costs only its
own frames. Dask's log lines are not shown: what stops the work is one line (a SceneError).
"""

import json
import logging
import os
import signal
import sys
import urllib.parse
import urllib.request
import warnings
from concurrent.futures import CancelledError, ThreadPoolExecutor
from contextlib import contextmanager
from typing import NamedTuple

from .. import __version__
from ..scene.fields import SceneError, integer
from .jobs import Job, Rendered

INSTALL = 'pip install "shadelab[scale]"'
ADDRESS = "DASK_SCHEDULER_ADDRESS"
WAIT = "distributed.comm.timeouts.connect"      # Dask's setting (30 s): the wait for a scheduler, and for a worker
DASHBOARD_WAIT = 2.0                            # seconds the dashboard has to answer before its link is printed
LOST = "scheduler-connection-lost"              # why Dask cancels the futures of a client whose scheduler went
STOP = 0.2                                      # seconds a LocalCluster's worker has to stop on Ctrl-C, then killed


class Lost(Exception):
    """The scheduler went away in the middle of the work (``str``: which)."""


class Cluster(NamedTuple):
    """Where work goes on Dask: the ``client``, and the addresses of the ``workers`` that can
    render it (None: every worker)."""

    client: object
    workers: list = None


def distributed():
    """The ``distributed`` module, or the SceneError saying what to install."""
    try:
        import distributed as module
    except ImportError as error:
        missing = (error.name or "distributed").split(".")[0]
        raise SceneError(f"rendering on a Dask cluster needs Dask's distributed scheduler ({missing} is missing): "
                         f"{INSTALL}, or leave out workers and scheduler to render in this process",
                         "workers") from None
    return module


def check(client=None, workers=None, scheduler=None, option=""):
    """(workers, scheduler) as ``connect`` takes them: ``scheduler`` the environment's where
    neither is given; a SceneError (naming ``option`` + the argument) where they are wrong or
    Dask is needed and missing, so that a command stops before any work."""
    if workers is not None:
        workers = integer(workers, f"{option}workers", 1)
    if client is None and workers is not None and scheduler is not None:
        raise SceneError(f"cannot be given with {option}workers ({option}workers K renders on K processes of this "
                         f"machine, {option}scheduler on the workers of an existing cluster)", f"{option}scheduler")
    if client is None and workers is None and scheduler is None:
        scheduler = os.environ.get(ADDRESS) or None
    if on_dask(client, workers, scheduler):
        distributed()
    return workers, scheduler


def on_dask(client, workers, scheduler):
    """Whether the work goes to Dask (``workers`` and ``scheduler`` as ``check`` returns them)."""
    return client is not None or scheduler is not None or (workers or 1) > 1


@contextmanager
def connect(client=None, workers=None, scheduler=None, announce=False):
    """The Cluster to render on, its workers ``ready``, or None for this process (see the
    module); a cluster made here is closed on the way out, whatever ends the work (Ctrl-C too).
    ``announce``: print the link to the cluster's dashboard on stderr."""
    workers, scheduler = check(client, workers, scheduler)
    if not on_dask(client, workers, scheduler):
        yield None
        return
    module = distributed()
    cluster, own = None, client is None
    with silenced_dask():
        if own and scheduler is not None:
            try:
                client = module.Client(scheduler, timeout=wait())
            except (OSError, TimeoutError, ValueError) as error:
                raise SceneError(f"cannot reach the Dask scheduler at {scheduler}: {error}", "scheduler") from None
        elif own:
            cluster = module.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                          dashboard_address=":0", silence_logs=logging.CRITICAL, preload=[__name__])
            client = module.Client(cluster)
        try:
            able = ready(client)
            _show_dashboard(client, announce)
            yield Cluster(client, able)
        except KeyboardInterrupt:
            if cluster is not None:
                _stop_workers(cluster)
            raise
        finally:
            if own:
                client.close()
            if cluster is not None:
                cluster.close()


@contextmanager
def silenced_dask():
    """Dask's own log lines (a lost worker's "Couldn't gather 1 keys, rescheduling", the
    scheduler's CRITICAL tracebacks of a client gone on Ctrl-C) are not shown while this is
    open: every ``distributed`` logger, each with its own level and handler, above CRITICAL;
    their levels are restored on the way out."""
    names = [name for name in logging.root.manager.loggerDict if name.split(".")[0] == "distributed"]
    loggers = [logging.getLogger(name) for name in ["distributed", *names]]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


def _stop_workers(cluster):
    """Stop the worker processes of a LocalCluster made here now, not once the frames they are
    rendering are done: each is asked to stop, and killed STOP seconds later."""
    import asyncio

    async def stop():
        await asyncio.gather(*(nanny.close(timeout=STOP, reason="interrupted") for nanny in cluster.workers.values()),
                             return_exceptions=True)

    cluster.sync(stop)


def wait():
    """Seconds to wait for a scheduler to answer, and for a first worker to join it (Dask's
    ``distributed.comm.timeouts.connect``, ``DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT``)."""
    import dask.config
    from dask.utils import parse_timedelta

    return parse_timedelta(dask.config.get(WAIT), "s")


def dask_setup(worker):
    """A LocalCluster's worker process (this module is its preload) leaves Ctrl-C to this one:
    a terminal sends it to the whole process group, and this process closes the cluster."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def ready(client):
    """The addresses of the workers that can render, or None where all of them can: a
    SceneError where no worker joins within ``wait()`` seconds, where none can import shadelab,
    or where one imports another version of it than this process; a warning naming those that
    cannot import it, where others can."""
    address = client.scheduler.address
    seconds = wait()
    try:
        client.wait_for_workers(1, timeout=seconds)
    except TimeoutError:
        raise SceneError(f"no worker joined the Dask scheduler at {address} within {seconds:g} s: start workers "
                         f"with `dask worker {address}` where shadelab {__version__} is installed ({INSTALL})",
                         "scheduler") from None
    answers = client.run(_version, on_error="return")
    versions = {worker: answer for worker, answer in answers.items() if isinstance(answer, str)}
    other = sorted((worker, version) for worker, version in versions.items() if version != __version__)
    if other:
        raise SceneError(f"{len(other)} of {len(answers)} workers run another shadelab than this process's "
                         f"{__version__} ({other[0][0]} runs {other[0][1]}): install shadelab {__version__} with the "
                         "same extras on every worker", "scheduler")
    broken = sorted(set(answers) - set(versions))
    if not broken:
        return None
    why = answers[broken[0]]
    if not versions:
        raise SceneError(f"no worker of the Dask scheduler at {address} can render: {len(broken)} cannot import "
                         f"shadelab ({why}): install shadelab {__version__} with the same extras where they run",
                         "scheduler")
    warnings.warn(f"{len(broken)} of {len(answers)} workers cannot import shadelab ({broken[0]}: {why}): the work "
                  f"goes to the other {len(versions)}", RuntimeWarning, stacklevel=2)
    return sorted(versions)


def _version():
    """On a worker: the version of the shadelab it imports (unpickling this fails where it has none)."""
    return __version__


def results(cluster, function, items, finish=None):
    """(index, ``finish(index, function(*item))``) for each of ``items`` (tuples of arguments),
    as each is done (``finish`` None: the function's value).

    In this process (``cluster`` None) the items are done in order, each one's ``finish`` on a
    second thread while the next one's ``function`` runs; whatever stops the work lets the
    finish under way end. Else ``function`` runs as Dask tasks on the Cluster's workers, each
    Job among the arguments scattered to them once (not sent inside every task), and
    ``finish`` here as each result comes, a Rendered of another shadelab version refused; work
    not done when the caller stops is cancelled. Lost: the scheduler went away."""
    finish = finish or (lambda index, result: result)
    if cluster is None:
        yield from _here(function, items, finish)
        return
    module = distributed()
    client, good = cluster
    address = client.scheduler.address
    where = {} if good is None else {"workers": good, "allow_other_workers": False}
    held = {}
    for item in items:
        for part in item:
            if isinstance(part, Job) and part.digest not in held:
                held[part.digest] = client.scatter(part, broadcast=True, hash=False, workers=good)
    futures = [client.submit(function, *[held[p.digest] if isinstance(p, Job) else p for p in item], pure=False,
                             **where) for item in items]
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
            except (CancelledError, OSError) as error:     # OSError: the scheduler's connection closed
                reason = getattr(error, "reason", None)
                if isinstance(error, CancelledError) and reason != LOST and client.status == "running":
                    raise SceneError(f"the cluster dropped item {index} ({reason})", "workers") from None
                raise Lost(f"lost the Dask scheduler at {address}") from None
            del future
            if isinstance(result, Rendered) and result.version != __version__:
                raise SceneError(f"a worker that joined during the work runs shadelab {result.version}, this process "
                                 f"{__version__}: install shadelab {__version__} on every worker", "scheduler")
            yield index, finish(index, result)
    finally:
        if client.status == "running":
            client.cancel([future for _, future in pending.values()] + list(held.values()))


def _here(function, items, finish):
    """``results`` in this process."""
    with ThreadPoolExecutor(1, thread_name_prefix="shadelab-finish") as writer:
        previous = None
        for index, item in enumerate(items):
            result = function(*item)            # while the writer finishes the previous item
            if previous is not None:
                yield previous[0], previous[1].result()
            previous = index, writer.submit(finish, index, result)
        if previous is not None:
            yield previous[0], previous[1].result()


def _show_dashboard(client, announce):
    """The link to the cluster's dashboard, where its scheduler serves one (its list of plots,
    beside the link, is empty without bokeh): on stderr where ``announce``, in a Jupyter
    notebook on its output."""
    shell = getattr(sys.modules.get("IPython"), "get_ipython", lambda: None)()
    notebook = shell is not None and hasattr(shell, "kernel")
    if not (notebook or announce) or "dashboard" not in client.scheduler_info().get("services", {}):
        return
    link = client.dashboard_link
    try:
        with urllib.request.urlopen(urllib.parse.urljoin(link, "individual-plots.json"),
                                    timeout=DASHBOARD_WAIT) as answer:
            if not json.loads(answer.read()):
                return
    except (OSError, ValueError):
        return
    if notebook:
        print(f"Dask dashboard: {link}")
    else:
        print(f"shadelab: Dask dashboard: {link}", file=sys.stderr)
