"""What the solver adapters share: templates rendered with StrictUndefined, subprocesses streamed
into a log. The contract itself (CaseJob, RawHistory, SolverAdapter) is the core's, fosc.adapter.
"""
from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path
from typing import Any, Callable, Sequence

from fosc.adapter import SolverAdapter
from fosc.errors import FoscError
from fosc.io import write_atomic
from fosc.lock import interrupt_requested, register_child

TEMPLATE_ROOT = Path(__file__).resolve().parent.parent / "templates"


class TemplatedAdapter(SolverAdapter):
    """An adapter whose case files are rendered from templates/<name>/."""

    @property
    def template_dir(self) -> Path:
        return TEMPLATE_ROOT / self.name


def render_text(template_dir: Path, name: str, context: dict[str, Any]) -> str:
    """Render one Jinja template to a string; an undefined variable is an error, never an empty string."""
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template_dir)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        autoescape=False,
    )
    try:
        return env.get_template(name).render(**context)
    except jinja2.UndefinedError as exc:
        raise FoscError(f"template {template_dir.name}/{name}: {exc.message}",
                        "this is a bug in the adapter's context; please report it") from exc


def render_template(template_dir: Path, name: str, dest: Path, context: dict[str, Any]) -> Path:
    """Render one Jinja template into a file (atomically)."""
    write_atomic(dest, render_text(template_dir, name, context))
    return dest


def stream_subprocess(cmd: Sequence[str], cwd: Path, log_path: Path,
                      on_line: Callable[[str], None] | None = None,
                      env: dict[str, str] | None = None) -> int:
    """Run a command (no shell), tee its output into a log file, hand each line to on_line.
    KeyboardInterrupt instead of a start once the work of this thread's case lock is being stopped
    (fosc.lock.interrupt_solvers, from a signal to fosc), and instead of the exit code of a
    command stopped by it or by SIGINT / SIGTERM of its own."""
    if interrupt_requested():
        raise KeyboardInterrupt
    # line-buffered: `tail -f solver.log` follows a slow run as it goes (the solver flushes per line)
    with open(log_path, "a", buffering=1) as log:
        log.write("$ " + " ".join(map(str, cmd)) + "\n")
        proc = subprocess.Popen([str(c) for c in cmd], cwd=cwd, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, bufsize=1,
                                env={**os.environ, **(env or {})})
        register_child(proc.pid)  # the case lock stays held while the solver lives
        assert proc.stdout is not None
        try:
            for line in proc.stdout:
                log.write(line)
                if on_line is not None:
                    on_line(line.rstrip("\n"))
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        rc = proc.wait()
        # stopped, not failed: by interrupt_solvers, or by a signal to the solver itself (Ctrl-C
        # reaches it with fosc, maybe before interrupt_solvers has marked the lock); a run that
        # finished is kept
        if rc in (-signal.SIGINT, -signal.SIGTERM) or (rc != 0 and interrupt_requested()):
            raise KeyboardInterrupt
        return rc
