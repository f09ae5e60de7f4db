"""`--executor local`: `jobs` threads on this machine, each running one task (a case, or the LFD
group of one angle) and so driving one solver subprocess at a time."""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor, as_completed

from fosc.errors import FoscError
from fosc.lock import interrupt_solvers

from .base import CaseTask, Executor, SweepObserverLike, run_task


class LocalExecutor(Executor):
    name = "local"

    def __init__(self, jobs: int = 1):
        if jobs < 1:
            raise FoscError(f"--jobs: must be >= 1, got {jobs}", "e.g. --jobs 2")
        self.jobs = jobs

    def _run(self, tasks: list[CaseTask], observer: SweepObserverLike) -> list:
        def one(task: CaseTask) -> list:
            for name in task.cases:
                observer.case_started(name)
            outs = run_task(task, observer.case_step, log=observer.message)
            for out in outs:
                observer.case_finished(out)
            return outs

        outcomes = []
        pool = ThreadPoolExecutor(max_workers=self.jobs)
        try:
            for fut in as_completed([pool.submit(one, t) for t in tasks]):
                outcomes.extend(fut.result())
        except BaseException as exc:
            # Ctrl-C or SIGTERM: start no further task, and stop the running solvers. A terminal's
            # Ctrl-C reaches them too, but `kill <fosc>` or a scheduler's SIGTERM reaches fosc alone,
            # and the interpreter's exit would wait for each worker's solver to end its case. Their
            # threads then write the partial histories and release the locks.
            pool.shutdown(wait=False, cancel_futures=True)
            if isinstance(exc, KeyboardInterrupt):
                interrupt_solvers()
            raise
        pool.shutdown()
        return outcomes
