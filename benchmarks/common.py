"""Shared pieces of `make bench` and `make validate`: a resumable JSON store and CLI runs.

Every measurement is keyed; a key already in the store is not measured again unless
--force, so an interrupted benchmark resumes where it stopped. The store is rewritten
atomically after each measurement.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FOSC = [str(Path(sys.executable).parent / "fosc")]


class Store:
    def __init__(self, path: Path, force: bool = False):
        self.path = path
        self.force = force
        self.data = json.loads(path.read_text()) if path.exists() else {}

    def has(self, key: str) -> bool:
        return key in self.data and not self.force

    def put(self, key: str, value) -> None:
        # re-read first: two benchmark processes may share the store, neither may drop the other's keys
        if self.path.exists():
            self.data = json.loads(self.path.read_text())
        self.data[key] = value
        tmp = self.path.with_suffix(f".{os.getpid()}.tmp")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps(self.data, indent=1, sort_keys=True))
        os.replace(tmp, self.path)

    def get(self, key: str, default=None):
        return self.data.get(key, default)


def fosc(*args: str, log: Path | None = None) -> float:
    """Run the fosc CLI as a user would; return the wall time. Raises on failure."""
    t0 = time.perf_counter()
    out = subprocess.run(FOSC + list(args), cwd=REPO, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if log is not None:
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text(out.stdout + out.stderr)
    if out.returncode != 0:
        raise RuntimeError(f"fosc {' '.join(args)} failed ({out.returncode}):\n{out.stderr[-3000:]}")
    return wall


def say(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)
