"""Where the points of a sweep run: in this process, a local process pool, or a Dask cluster.

Every executor takes the same tasks, ``(indices, args)`` for a top-level function
``fn(*args) -> rows`` (a list of dicts, one per index, each with at least ``index`` and
``status``; a task may batch several points), and calls ``on_start(index)`` for each
point when its task is handed to a worker and ``on_result(row)`` as each finishes, in the
calling thread: one writer. Tasks are independent.

* ``serial``: one after the other in this process.
* ``local``: ``workers`` processes (spawned: each imports the package once and loads the
  compiled kernels from numba's cache once). Each worker holds one task at a time, so the
  pool knows which point a worker was running: when a worker dies (SIGKILL, out of
  memory) only that point is lost; it is run again (at most ``retries`` more times) and a
  new worker takes the dead one's place. Each worker sends its results on a pipe of its
  own: a worker killed while it was sending leaves a torn message and a held lock on its
  own pipe only (with one queue shared by all, that lock blocked every other worker's
  results and the sweep hung).
* ``dask``: a ``dask.distributed.Client`` to the scheduler at ``scheduler`` (a cluster
  whose workers can import ``sim`` and write to the output's folder), or, without an
  address, a ``LocalCluster`` of ``workers`` single-threaded worker processes. A task
  whose worker dies is rescheduled by Dask (``retries``). A scheduler that does not answer
  within :data:`CONNECT_TIMEOUT` seconds is an InputError (exit 2).
"""

import collections
import contextlib
import os
import signal
import threading

from sim.errors import InputError

EXECUTORS = ("serial", "local", "dask")
#: seconds to wait for a Dask scheduler before giving up (exit 2)
CONNECT_TIMEOUT = 10
#: how often (s) the local pool looks for dead workers while it waits for results
POLL = 0.2


class Stopped(BaseException):
    """SIGINT or SIGTERM reached the sweep (``exit_code`` 130 / 143). A BaseException, as
    KeyboardInterrupt is, so that no point's ``except Exception`` takes it for the point's error."""

    def __init__(self, exit_code):
        super().__init__(exit_code)
        self.exit_code = exit_code


@contextlib.contextmanager
def stop_on_signals():
    """Within this block SIGINT and SIGTERM raise :class:`Stopped` (in the main thread only: elsewhere
    the handlers cannot be set, and the caller's own stay). A point that runs in this process sets its
    own handlers for its run (sim.runner) and returns interrupted instead; the serial executor then
    raises Stopped itself."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, _frame):
        raise Stopped(130 if signum == signal.SIGINT else 143)

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def default_workers():
    return max(1, os.cpu_count() or 1)


class SerialExecutor:
    name = "serial"
    workers = 1

    def run(self, fn, tasks, on_start, on_result, retries=2):
        for indices, args in tasks:
            for index in indices:
                on_start(index)
            for row in fn(*args):
                on_result(row)
                if row.get("interrupted"):
                    # the point's run took the signal (it saved its history as interrupted, or finished it):
                    # the sweep stops here, as it does when the signal reaches it between points
                    raise Stopped(int(row["interrupted"]))

    def close(self):
        pass


def _worker_loop(task_q, results, wid):
    """A local pool worker: run the tasks handed to it until it gets None, each task's rows sent on its
    own pipe ``results`` (a synchronous send: no feeder thread outlives the worker's last task)."""
    try:
        while True:
            item = task_q.get()
            if item is None:
                return
            fn, args = item
            results.send((wid, fn(*args)))
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group: the parent cleans up
        return


def _connection_wait(pipes, timeout):
    """The pipes of ``pipes`` that have a message or have ended, waiting at most ``timeout`` s (none to
    wait on: the wait alone, so that a pool whose workers all ended does not spin until they are reaped)."""
    import time
    from multiprocessing.connection import wait

    if not pipes:
        time.sleep(timeout)
        return []
    return wait(pipes, timeout=timeout)


class LocalExecutor:
    """A pool of ``workers`` spawned processes, one task each at a time (see the module doc)."""

    name = "local"

    def __init__(self, workers=None):
        import multiprocessing

        self.workers = int(workers or default_workers())
        if self.workers < 1:
            raise InputError(f"--workers must be >= 1, got {self.workers}")
        self.ctx = multiprocessing.get_context("spawn")
        self.procs = {}
        self._next_id = 0

    def _spawn(self):
        wid = self._next_id
        self._next_id += 1
        task_q = self.ctx.Queue()
        reader, writer = self.ctx.Pipe(duplex=False)
        p = self.ctx.Process(target=_worker_loop, args=(task_q, writer, wid), daemon=True)
        p.start()
        writer.close()  # the worker's end only: its death then reads as the end of its pipe
        self.procs[wid] = {"proc": p, "queue": task_q, "task": None, "results": reader}
        return wid

    def worker_pids(self):
        return [w["proc"].pid for w in self.procs.values()]

    def run(self, fn, tasks, on_start, on_result, retries=2):
        todo = collections.deque(tasks)
        deaths = collections.Counter()
        done = set()
        while len(self.procs) < min(self.workers, max(len(todo), 1)):
            self._spawn()
        while todo or any(w["task"] is not None for w in self.procs.values()):
            for w in self.procs.values():
                if w["task"] is None and todo:
                    indices, args = todo.popleft()
                    w["task"] = (indices, args)
                    for index in indices:
                        on_start(index)
                    w["queue"].put((fn, args))
            open_pipes = {w["results"]: wid for wid, w in self.procs.items() if w["results"] is not None}
            ready = _connection_wait(list(open_pipes), POLL)
            for pipe in ready:
                self._receive(open_pipes[pipe], on_result, done)
            if not ready or any(w["results"] is None for w in self.procs.values()):
                self._reap(fn, todo, deaths, on_result, retries, done)

    def _receive(self, wid, on_result, done):
        """Take one message of worker ``wid``'s pipe; a pipe that ended (its worker died, maybe while
        sending: a torn message) is closed, and :meth:`_reap` then replaces the worker."""
        w = self.procs[wid]
        try:
            got, rows = w["results"].recv()
        except (EOFError, OSError, ValueError, TypeError, AttributeError, ImportError, IndexError):
            # ValueError and the others: what unpickling a torn message raises
            w["results"].close()
            w["results"] = None
            return
        self._finish(got, rows, on_result, done)

    def _finish(self, wid, rows, on_result, done):
        if wid in self.procs:
            self.procs[wid]["task"] = None
        for row in rows:
            if row["index"] not in done:  # a result can only come twice if a worker died after sending it
                done.add(row["index"])
                on_result(row)

    def _reap(self, fn, todo, deaths, on_result, retries, done):
        """Replace dead workers; put the task each was running back in front (or give it up)."""
        dead = [wid for wid, w in self.procs.items() if not w["proc"].is_alive()]
        if not dead:
            return
        for wid in dead:  # results a worker sent before it died are kept
            while self.procs[wid]["results"] is not None and self.procs[wid]["results"].poll():
                self._receive(wid, on_result, done)
        for wid in dead:
            w = self.procs.pop(wid)
            if w["results"] is not None:
                w["results"].close()
            task, code = w["task"], w["proc"].exitcode
            if task is not None and not set(task[0]) <= done:
                key = task[0]
                deaths[key] += 1
                if deaths[key] <= retries:
                    # the whole task again: the points it finished before it died are taken from
                    # their complete histories, not run again (sim.sweep.task.run_points)
                    todo.appendleft(task)
                else:
                    for index in key:
                        if index not in done:
                            done.add(index)
                            on_result({"index": index, "status": "error", "exit_class": 1,
                                       "error": f"its worker died {deaths[key]} times (last exit code {code})"})
            if todo or any(x["task"] is not None for x in self.procs.values()):
                self._spawn()

    def close(self):
        for w in self.procs.values():
            try:
                w["queue"].put(None)
            except (OSError, ValueError):
                pass
        for w in self.procs.values():
            w["proc"].join(timeout=5)
            if w["proc"].is_alive():
                w["proc"].terminate()
            if w["results"] is not None:
                w["results"].close()
        self.procs = {}


class DaskExecutor:
    """Points as Dask tasks on an existing scheduler or a LocalCluster (see the module doc)."""

    name = "dask"

    def __init__(self, scheduler=None, workers=None):
        try:
            import distributed
        except ImportError:
            raise InputError("--executor dask needs dask.distributed: pip install 'sim[dask]'") from None
        import logging

        self.cluster = None
        if scheduler:
            try:
                self.client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(f"--scheduler {scheduler}: no Dask scheduler answered within "
                                 f"{CONNECT_TIMEOUT} s ({type(exc).__name__})") from None
            self.workers = len(self.client.scheduler_info().get("workers", {}))
        else:
            self.workers = int(workers or default_workers())
            if self.workers < 1:
                raise InputError(f"--workers must be >= 1, got {self.workers}")
            self.cluster = distributed.LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                                    dashboard_address=None, silence_logs=logging.CRITICAL)
            self.client = distributed.Client(self.cluster)

    def worker_pids(self):
        return list(self.client.run(os.getpid).values())

    def run(self, fn, tasks, on_start, on_result, retries=2):
        import uuid

        import distributed

        tag = uuid.uuid4().hex[:8]
        futures = {}
        for indices, args in tasks:
            for index in indices:
                on_start(index)
            futures[self.client.submit(fn, *args, key=f"sim-point-{tag}-{indices[0]}", pure=False,
                                       retries=retries)] = indices
        for fut in distributed.as_completed(list(futures)):
            try:
                rows = fut.result()
            except Exception as exc:  # KilledWorker after too many deaths, a lost scheduler
                rows = [{"index": index, "status": "error", "exit_class": 1, "error": f"{type(exc).__name__}: {exc}"}
                        for index in futures[fut]]
            for row in rows:
                on_result(row)

    def close(self):
        import logging

        # a worker that loses the scheduler while the cluster shuts down logs a traceback: not news
        for name in ("distributed.worker", "distributed.nanny", "distributed.core", "distributed.comm"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def make_executor(name, workers=None, scheduler=None):
    """The executor of ``--executor`` (InputError for an unknown name or an unreachable scheduler)."""
    if name not in EXECUTORS:
        raise InputError(f"--executor must be one of {', '.join(EXECUTORS)}, got `{name}`")
    if scheduler and name != "dask":
        raise InputError("--scheduler is the address of a Dask scheduler: it needs --executor dask")
    if workers is not None and int(workers) < 1:  # every executor: a count of zero is a mistake, not "default"
        raise InputError(f"--workers must be >= 1, got {workers}")
    if name == "serial":
        return SerialExecutor()
    if name == "local":
        return LocalExecutor(workers)
    return DaskExecutor(scheduler, workers)
