"""The ANF study as the reference work runs it (`make anf-study`): 13 angles x 3 modes with
`fosc sweep --method auto`, then `fosc report`, copied to docs/anf-study/<level>/ with the
command, the commit, the machine's load and the wall time.

The study directory keeps every finished case, so an interrupted study resumes (the sweep skips
what is done); the wall time reported is the sum of the cases' own run times (history attributes
`started` .. `finished`, the LFD cases of one angle share one solver run, and an LFD attempt whose
steady start sent the angle to the time domain counts once) plus, separately, the wall time of
each invocation of this script (runs.json in the study, copied beside the report).
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

from common import REPO, FOSC, Store, describe_provenance, machine_load, say, start_record

from fosc.history import read_history, seconds_between
from fosc.lfd_case import lfd_case_name
from fosc.io import write_atomic
from fosc.verification import ANF_RANS_ALPHA0

#: the reference work's angles (../shared/reference/method.md, issue "The derivative in seconds")
ALPHAS = "0,5,10,15,20,25,30,35,45,55,65,75,85"
MODES = "pitch,plunge,flap"


def _lfd_attempt(results: Path, a) -> tuple[str, float] | None:
    """The LFD attempt a time-domain case of `--method auto` fell back from, and its run time:
    from the record (lfd_attempt_case / lfd_attempt_seconds, since 2026-12-24) or, for an older
    record, from the attempt's case.json, if that still describes the run that sent this mode
    to the time domain (a later LFD run of the angle for other modes overwrites it)."""
    if a.get("lfd_attempt_case"):
        return str(a["lfd_attempt_case"]), float(a["lfd_attempt_seconds"])
    if a.get("method") != "time_domain" or not str(a.get("method_note", "")).startswith("auto:"):
        return None
    name = lfd_case_name(round(math.degrees(float(a["alpha0"])), 6))
    try:
        cj = json.loads((results.parent / "cases" / name / "case.json").read_text())
    except (OSError, ValueError):
        return None
    if str(a.get("mode")) not in cj.get("modes", []) or not cj.get("finished"):
        return None
    return name, seconds_between(cj["started"], cj["finished"])


def _case_seconds(results: Path) -> tuple[float, float, list[list[str]], Counter]:
    """Sum of the run times of the cases (an LFD angle counted once), of which the LFD attempts
    that gave no base state (auto then ran the time domain; counted once per angle), one row per
    case and the fosc commits the cases were computed at (with their counts)."""
    total, attempts, seen_lfd, seen_attempts, rows, commits = 0.0, 0.0, set(), set(), [], Counter()
    for p in sorted(results.glob("*_a*.h5")):
        try:
            h = read_history(p)
        except Exception:  # derivatives.h5 or a damaged file: fosc separate names those
            continue
        a = h.attrs
        commits[str(a["fosc_commit"])[:10] if a.get("fosc_commit") else "not recorded"] += 1
        secs = seconds_between(a["started"], a["finished"])
        key = a.get("lfd_case")
        if a.get("method") != "lfd" or key not in seen_lfd:
            total += secs
            seen_lfd.add(key)
        note = str(a.get("method_note", "")) or "-"
        tried = _lfd_attempt(results, a)
        if tried is not None:
            note += f" (LFD attempt {tried[1]:.0f} s)"
            if tried[0] not in seen_attempts:
                total += tried[1]
                attempts += tried[1]
                seen_attempts.add(tried[0])
        rows.append([h.name, str(a.get("method", "")), str(a.get("steady_status", "")), f"{secs:.0f}", note])
    return total, attempts, rows, commits


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="medium")
    ap.add_argument("--alphas", default=ALPHAS)
    ap.add_argument("--modes", default=MODES)
    ap.add_argument("--method", default="auto")
    ap.add_argument("--threads", default="2", help="solver threads per case")
    ap.add_argument("--jobs", default="1", help="cases (an LFD angle: its group) at once; with --jobs 2 use --threads 1")
    ap.add_argument("--study", type=Path, default=None, help="study directory (default: study-anf-<level>)")
    ap.add_argument("--out", type=Path, default=None, help="default: docs/anf-study/<level>")
    ap.add_argument("--note", default="", help="a sentence for the README (e.g. what the runs.json misses)")
    ap.add_argument("--report-only", action="store_true",
                    help="no sweep: report the study as it stands (its cases run by `fosc sweep` by hand, say; "
                         "a failed case is then not retried)")
    args = ap.parse_args(argv)
    study = (args.study or REPO / f"study-anf-{args.level}").resolve()
    args.out = args.out or REPO / "docs" / "anf-study" / args.level
    sweep = ["sweep", "--case", "anf", "--level", args.level, "--alphas", args.alphas, "--modes", args.modes,
             "--method", args.method, "--jobs", args.jobs, "--threads", args.threads, "--study", str(study)]
    started = start_record()
    rc, wall = 0, 0.0
    if not args.report_only:
        say(f"fosc {' '.join(sweep)}")
        t0 = time.perf_counter()
        # the sweep's own progress and table go to the terminal; a failed case does not stop the report
        try:
            rc = subprocess.run(FOSC + sweep, cwd=REPO).returncode
        except KeyboardInterrupt:  # the sweep got the same Ctrl-C and kept what it had
            say("interrupted: run the same command again to resume")
            return 130
        wall = time.perf_counter() - t0
    # the published points (transient RANS at alpha 0) drawn beside the study's
    ref = study / "reference.csv"
    write_atomic(ref, ",".join(ANF_RANS_ALPHA0) + "\n" + ",".join(str(v) for v in ANF_RANS_ALPHA0.values()) + "\n")
    rep = subprocess.run(FOSC + ["report", "--study", str(study), "--reference", str(ref)], cwd=REPO,
                         capture_output=True, text=True)
    if rep.returncode != 0:
        print(rep.stderr, file=sys.stderr)
        return rep.returncode
    study.mkdir(parents=True, exist_ok=True)
    store = Store(study / "runs.json")
    runs = store.get("runs", {}).get("runs", [])
    if not args.report_only:  # an invocation that ran nothing is not a run
        runs.append({"command": "fosc " + " ".join(sweep).replace(str(study), study.name), "sweep_exit": rc,
                     "wall_s": round(wall, 1), "date": started["start"]["date"],
                     "provenance": {**started, "end": machine_load()}})
        store.put("runs", {"runs": runs}, started)
    case_s, attempt_s, rows, commits = _case_seconds(study / "results")

    tmp = args.out.with_name(args.out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(study / "report", tmp)
    shutil.copy2(study / "runs.json", tmp / "runs.json")
    lines = [f"# ANF study: {len(args.alphas.split(','))} angles x {args.modes}, {args.level} mesh, --method {args.method}",
             "", ("Written by `python benchmarks/anf_study.py --report-only` from the study as it stood; its "
                  "cases were run by `make anf-study` (benchmarks/anf_study.py) and by `fosc sweep` by hand, "
                  "as the notes below say. The whole study is" if args.report_only else
                  "Made by `make anf-study` (benchmarks/anf_study.py), which runs"), "",
             "```", f"fosc {' '.join(sweep).replace(str(study), study.name)}",
             f"fosc report --study {study.name} --reference {study.name}/reference.csv", "```",
             "", f"and copies `{study.name}/report/` here. The report itself: [summary.md](summary.md). Crosses in "
             "its plots: the transient RANS (SA) values at alpha 0 of docs/reference.md.", "",
             f"**Wall time: {case_s / 60:.1f} min** of solver runs (the cases' own run times summed, an LFD angle "
             f"once; the study may have been run in several invocations: runs.json), of which "
             f"{attempt_s / 60:.1f} min were LFD steady starts that gave no base state, after which `--method "
             f"auto` ran the time domain (the table's \"LFD attempt\"; an attempt whose case.json a later LFD run "
             f"of the angle overwrote is not counted).",
             f"Invocations: " + "; ".join(f"{r['date']}: {r['wall_s'] / 60:.1f} min (sweep exit {r['sweep_exit']})"
                                           for r in runs) + ".",
             "", describe_provenance([r for r in runs if "provenance" in r]),
             "Cases by the fosc commit they were computed at (a study resumed over several versions "
             "mixes them): " + ", ".join(f"{c} {k}" for c, k in sorted(commits.items())) + ".",
             *([args.note] if args.note else []), "",
             "| case | method | steady start | run time [s] | note |", "|---|---|---|---:|---|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    write_atomic(tmp / "README.md", "\n".join(lines) + "\n")
    old = args.out.with_name(args.out.name + ".old")
    shutil.rmtree(old, ignore_errors=True)
    if args.out.exists():
        args.out.rename(old)
    tmp.rename(args.out)
    shutil.rmtree(old, ignore_errors=True)
    ran = "report only, no sweep" if args.report_only else f"sweep exit {rc}"
    say(f"report: {args.out / 'README.md'} ({case_s / 60:.1f} min of solver runs, {ran})")
    return 0 if rc == 0 else rc


if __name__ == "__main__":
    sys.exit(main())
