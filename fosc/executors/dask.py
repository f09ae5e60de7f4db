"""`--executor dask --scheduler tcp://HOST:PORT`: the cases as tasks on a dask.distributed cluster.

One task (a case, or the LFD group of one angle: fosc.executors.base) is one Dask task running
fosc.executors.base.run_task (the same code as the local path) on the shared study folder.
Workers report start, progress and messages as Dask events (topic "fosc-case"), so the client
draws the same bars as a local sweep. A worker that dies mid-case
(SIGKILL, lost node) costs the task: the scheduler itself reschedules it up to its
`distributed.scheduler.allowed-failures` times and then reports KilledWorker, after which fosc
resubmits it up to `retries` times more. Either way the next attempt finds the case lock of
the dead worker stale, takes it over and the bundled solver resumes from checkpoint.bin.
"""
from __future__ import annotations

import os
import threading
import time
import uuid
from typing import Any

from fosc.errors import FoscError

from fosc.spec.cluster import DEFAULT_RETRIES

from .base import CaseTask, Executor, SweepObserverLike, run_task, worker_cores

TOPIC = "fosc-case"
PROGRESS_INTERVAL = 0.5  # s between progress events of one case (the scheduler keeps them all)


def solver_threads() -> int:
    """Solver threads for a case on this worker: the cores this worker may use, shared by the
    task slots that use them (the worker's own threads in a Slurm job, which fosc gives one
    worker; all workers of this host otherwise)."""
    from distributed import get_worker

    worker = get_worker()
    slots = worker.state.nthreads
    if not os.environ.get("SLURM_JOB_ID"):
        try:
            info = worker.client.scheduler_info(n_workers=-1)["workers"].values()
            slots = sum(w["nthreads"] for w in info if w["host"] == worker.ip) or slots
        except Exception:  # noqa: BLE001 - the scheduler did not answer: stay conservative
            slots = max(slots, 1)
    return max(1, worker_cores() // max(1, slots))


def _run_on_worker(task: CaseTask, sweep: str, attempt: int, registry: tuple[str, ...] = ()):
    """The task body, on a worker thread: the task's outcomes. `registry`: the modules that
    register the client's solvers (the worker imports them, so it knows the same solvers)."""
    import importlib
    from pathlib import Path

    from distributed import get_worker

    for module in registry:
        importlib.import_module(module)
    worker = get_worker()
    if not Path(task.study_root).is_dir():
        return task.failed(FoscError(
            f"case {task.name}: the study folder {task.study_root} is not visible on worker {worker.address}",
            "run the workers where the study folder is shared (same path on every node)"))
    threads = task.threads or solver_threads()
    worker.log_event(TOPIC, {"sweep": sweep, "cases": list(task.cases), "event": "started", "attempt": attempt,
                             "worker": worker.address, "threads": threads})
    last: dict[str, float] = {}

    def progress(name: str, step: int, total: int, res: float) -> None:
        now = time.monotonic()
        if now - last.get(name, 0.0) >= PROGRESS_INTERVAL or step >= total:
            last[name] = now
            worker.log_event(TOPIC, {"sweep": sweep, "case": name, "event": "step", "step": int(step),
                                     "total": int(total), "res": float(res)})

    def log(text: str) -> None:
        worker.log_event(TOPIC, {"sweep": sweep, "event": "message", "text": text})

    return run_task(task, progress, threads, log)


def _interrupt_running() -> int:
    """On a worker: stop the solvers of the cases this worker process holds (Ctrl-C on the
    client); they write their partial histories and release their locks."""
    from fosc.lock import interrupt_solvers

    return interrupt_solvers()


def _lost_worker(exc: BaseException) -> bool:
    from distributed import KilledWorker
    from distributed.comm.core import CommClosedError

    return isinstance(exc, (KilledWorker, CommClosedError, ConnectionError))


class DaskExecutor(Executor):
    name = "dask"

    def __init__(self, scheduler: str | None = None, *, client=None, retries: int = DEFAULT_RETRIES,
                 connect_timeout: float = 10.0):
        if retries < 0:
            raise FoscError(f"--retries: must be >= 0, got {retries}", "e.g. --retries 2")
        self.retries = retries
        self._own_client = client is None
        if client is None:
            if not scheduler:
                raise FoscError("--executor dask needs --scheduler tcp://HOST:PORT",
                                "start one with `dask scheduler` and `dask worker tcp://HOST:PORT`, "
                                "or use --executor local")
            client = self._connect(scheduler, connect_timeout)
        self.client = client

    @staticmethod
    def _connect(address: str, timeout: float):
        from distributed import Client

        try:
            return Client(address, timeout=f"{timeout}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise FoscError(f"--scheduler: no Dask scheduler reachable at {address} ({exc})",
                            "give the address the scheduler prints, e.g. tcp://10.0.0.5:8786") from None

    def close(self) -> None:
        if self._own_client and self.client is not None:
            self.client.close()
            self.client = None

    def on_pending(self, unfinished: int) -> None:
        """Called whenever the number of unfinished tasks changes (the Slurm executor scales)."""

    def _run(self, tasks: list[CaseTask], observer: SweepObserverLike) -> list:
        from distributed import as_completed

        from fosc.adapter import registry_modules

        client, sweep, registry = self.client, uuid.uuid4().hex, registry_modules()
        started: dict[str, int] = {}
        guard = threading.Lock()

        def ensure_started(name: str) -> None:
            with guard:
                if name not in started:
                    started[name] = 1
                    observer.case_started(name)

        def on_event(event: tuple[float, Any]) -> None:
            msg = event[1]
            if not isinstance(msg, dict) or msg.get("sweep") != sweep:
                return  # another sweep on the same scheduler
            if msg["event"] == "started":
                for name in msg["cases"]:
                    with guard:
                        again = name in started
                        started[name] = started.get(name, 0) + 1
                    if again:
                        observer.message(f"{name}: started again on {msg['worker']} (the worker that ran it "
                                         f"was lost); resuming from its checkpoint")
                    else:
                        observer.case_started(name)
            elif msg["event"] == "step":
                ensure_started(msg["case"])
                observer.case_step(msg["case"], msg["step"], msg["total"], msg["res"])
            elif msg["event"] == "message":
                observer.message(msg["text"])

        client.subscribe_topic(TOPIC, on_event)
        futures: dict[Any, tuple[CaseTask, int]] = {}

        def submit(task: CaseTask, attempt: int):
            fut = client.submit(_run_on_worker, task, sweep, attempt, registry, pure=False,
                                key=f"fosc-{task.name}-{uuid.uuid4().hex[:8]}")
            futures[fut] = (task, attempt)
            return fut

        outcomes = []
        pending = as_completed([submit(t, 1) for t in tasks], loop=client.loop)
        self.on_pending(len(tasks))
        try:
            for fut in pending:
                task, attempt = futures.pop(fut)
                if fut.status == "finished":
                    outs = fut.result()
                else:
                    exc = fut.exception() if fut.status == "error" else RuntimeError(f"task {fut.status}")
                    if _lost_worker(exc) and attempt <= self.retries:
                        observer.message(f"{task.name}: its worker was lost ({type(exc).__name__}); "
                                         f"retry {attempt} of {self.retries}, from its checkpoint")
                        pending.add(submit(task, attempt + 1))
                        continue
                    outs = task.failed(exc)
                for out in outs:
                    ensure_started(out.name)
                    observer.case_finished(out)
                outcomes.extend(outs)
                self.on_pending(len(futures))
        except BaseException:
            # Ctrl-C: no further case starts; the running ones stop and keep what they computed
            client.cancel(list(futures))
            try:
                client.run(_interrupt_running)
            except Exception:  # noqa: BLE001 - the workers may be gone already
                pass
            raise
        finally:
            client.unsubscribe_topic(TOPIC)
        return outcomes
