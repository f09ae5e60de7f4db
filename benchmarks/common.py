"""Shared pieces of `make bench` and `make validate`: a resumable JSON store with provenance, and CLI runs.

Every measurement is keyed and carries where it came from (`provenance`: the commit and whether
the code differed from it, the date, the machine and its load at the start and at the end). A key
is measured again unless its record came from the very same code: a record from an older commit
(or from other uncommitted changes) is re-measured, never reused; --force re-measures all. An
interrupted run resumes where it stopped. The store is rewritten atomically after each record.
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import fosc.solver_adapters as _adapters  # noqa: F401  (registers the solvers: the scripts load case specs)
from fosc import provenance
from fosc.history import now_iso
from fosc.io import write_atomic

REPO = Path(__file__).resolve().parent.parent
FOSC = [str(Path(sys.executable).parent / "fosc")]
#: what a benchmark writes itself; changes there do not make the code differ from its commit
PRODUCTS = ("docs",)


def code_state() -> dict:
    """The commit and a hash of the uncommitted changes to the code (tracked files outside docs/)."""
    return provenance.code_state(exclude=PRODUCTS)


def _cpu_times() -> tuple[float, float]:
    """(busy, total) jiffies of the whole machine since boot, from /proc/stat."""
    with open("/proc/stat") as f:
        vals = [float(v) for v in f.readline().split()[1:]]
    idle = vals[3] + (vals[4] if len(vals) > 4 else 0.0)  # idle + iowait
    return sum(vals) - idle, sum(vals)


def machine_load(sample_s: float = 1.0) -> dict:
    """The machine's load now: load averages and the cores kept busy by other processes over
    `sample_s` seconds (taken while this benchmark measures nothing, so all of it is other work)."""
    try:
        b0, t0 = _cpu_times()
        time.sleep(sample_s)
        b1, t1 = _cpu_times()
        busy_cores = (b1 - b0) / (t1 - t0) * (os.cpu_count() or 1) if t1 > t0 else float("nan")
    except OSError:
        busy_cores = float("nan")
    return {"date": now_iso(), "load_average": [round(x, 2) for x in os.getloadavg()],
            "other_processes_busy_cores": round(busy_cores, 2)}


def start_record() -> dict:
    """Call before a measurement; hand the result to Store.put."""
    return {**code_state(), "machine": platform.node(), "cores": os.cpu_count(), "start": machine_load()}


class Store:
    def __init__(self, path: Path, force: bool = False):
        self.path = path
        self.force = force
        self.data = json.loads(path.read_text()) if path.exists() else {}
        self.code = code_state()

    def has(self, key: str) -> bool:
        """A record of this key measured with exactly the code checked out now."""
        if self.force or key not in self.data:
            return False
        prov = self.data[key].get("provenance", {})
        return all(prov.get(k) == v for k, v in self.code.items())

    def put(self, key: str, value: dict, started: dict) -> None:
        """Store a record with its provenance (`started` from start_record(); the end load is taken now)."""
        value = {**value, "provenance": {**started, "end": machine_load()}}
        # re-read first: two benchmark processes may share the store, neither may drop the other's keys
        if self.path.exists():
            self.data = json.loads(self.path.read_text())
        self.data[key] = value
        write_atomic(self.path, json.dumps(self.data, indent=1, sort_keys=True))

    def get(self, key: str, default=None):
        return self.data.get(key, default)


def describe_provenance(records: list[dict]) -> str:
    """One sentence for a report: the commits, dates and machine load the records were measured with."""
    bare = [r for r in records if r.get("provenance") is None]
    provs = [r["provenance"] for r in records if r.get("provenance") is not None]
    if not provs:
        return "These records carry no provenance (measured before records kept it): re-run to re-measure them."
    note = ""
    if bare:
        def name(r: dict) -> str:
            words = [str(r[k]) for k in ("solver", "level", "thickness_ratio") if k in r]
            if "steps_per_cycle" in r:
                words.append(f"{r['steps_per_cycle']} x {r.get('cycles', '?')}")
            return " ".join(words) or "unnamed"

        names = ", ".join(name(r) for r in bare)
        note = (f" {len(bare)} of {len(records)} rows ({names}) carry no provenance: measured at an older commit, before "
                f"records kept it, and not re-run since (re-run to re-measure them).")
    commits = sorted({p["commit"][:10] + ("+changes" if p.get("uncommitted_changes") else "") for p in provs})
    dates = sorted(p["start"]["date"] for p in provs)
    loads = [p[w]["load_average"][0] for p in provs for w in ("start", "end")]
    others = [p[w]["other_processes_busy_cores"] for p in provs for w in ("start", "end")]
    return (f"Measured at commit {', '.join(commits)}, {dates[0]} to {dates[-1]}, on {provs[0]['machine']} "
            f"({provs[0]['cores']} cores); 1-min load average {min(loads):.1f} to {max(loads):.1f}, other processes "
            f"kept {min(others):.1f} to {max(others):.1f} cores busy at the starts and ends." + note)


def drop_results_of_other_code(study: Path) -> bool:
    """Empty `study` of the cases another code state computed; True if it did.

    A store item is measured again when the code has changed, but `fosc run` / `fosc sweep` skip a
    case whose complete history exists (what a user resuming a study wants): the item would then
    fit the old code's histories and record them as this commit's. So where any history in the
    study was written by other code (its `fosc_commit`), the study's results and case directories
    go (no resume from that code's checkpoints either; an LFD case serves several histories); the
    meshes stay (their hash holds what they depend on). Histories of this code, complete or
    interrupted, are kept: an interrupted benchmark resumes."""
    import shutil

    import h5py

    results = study / "results"
    here = provenance.fosc_commit()
    stale = []
    for path in sorted(results.glob("*.h5")) if results.is_dir() else []:
        with h5py.File(path, "r") as f:
            if "solver_version" not in f.attrs:  # not a case history (fosc separate's derivatives.h5)
                continue
            made_by = f.attrs.get("fosc_commit", "")
        if (made_by.decode() if isinstance(made_by, bytes) else str(made_by)) != here:
            stale.append(path.name)
    if not stale:
        return False
    say(f"  {study.name}: {len(stale)} result(s) of other code ({', '.join(stale[:3])}...): computed again")
    shutil.rmtree(results)
    shutil.rmtree(study / "cases", ignore_errors=True)
    return True


def fosc(*args: str, log: Path | None = None) -> float:
    """Run the fosc CLI as a user would; return the wall time. Raises on failure. A run or sweep
    into a study first drops that study's results of other code (drop_results_of_other_code)."""
    if args and args[0] in ("run", "sweep") and "--study" in args:
        drop_results_of_other_code(Path(args[list(args).index("--study") + 1]))
    t0 = time.perf_counter()
    out = subprocess.run(FOSC + list(args), cwd=REPO, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if log is not None:
        log.parent.mkdir(parents=True, exist_ok=True)
        log.write_text(out.stdout + out.stderr)
    if out.returncode != 0:
        raise RuntimeError(f"fosc {' '.join(args)} failed ({out.returncode}):\n{out.stderr[-3000:]}")
    return wall


def run_case(spec: str, mode: str, alpha: float, level: str, study: Path, *extra: str, log_name: str = "run.log"):
    """`fosc run --case <spec> --mode <mode> --alpha <alpha> --level <level> --threads 2 [extra]` into
    `study`, as a user runs it: (wall time, the case's history)."""
    from fosc.history import read_history
    from fosc.layout import Study
    from fosc.names import case_name

    wall = fosc("run", "--case", spec, "--mode", mode, "--alpha", f"{alpha:g}", "--level", level, "--threads", "2",
                *extra, "--study", str(study), log=study / log_name)
    return wall, read_history(Study(study).history_path(case_name(mode, alpha)))


def case_setting(h, key: str):
    """A bundled-solver setting as the case of history `h` ran with it: its spec's [solver.settings],
    else the adapter's default (solver_adapters/bundled.py BundledSettings)."""
    from fosc.solver_adapters.bundled import BundledSettings

    spec = json.loads(h.attrs["case_spec"])
    return spec.get("solver", {}).get("settings", {}).get(key, getattr(BundledSettings(), key))


def say(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)
