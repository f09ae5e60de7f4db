"""Benchmark records (benchmarks/common.py, benchmarks/bench.py): every record carries its
provenance, a record of other code is measured again, the inner-iteration rate comes from a real
run, and a record that lacks a figure says so instead of printing nan."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "benchmarks"))

import bench  # noqa: E402
import common  # noqa: E402


def test_a_record_keeps_its_provenance_and_is_reused_only_by_the_same_code(tmp_path):
    path = tmp_path / "results.json"
    store = common.Store(path)
    assert not store.has("k")
    store.put("k", {"x": 1.0}, common.start_record())
    rec = json.loads(path.read_text())["k"]
    prov = rec["provenance"]
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    assert prov["commit"] == head and rec["x"] == 1.0
    for when in ("start", "end"):
        assert len(prov[when]["load_average"]) == 3 and prov[when]["date"].endswith("Z")
        assert 0.0 <= prov[when]["other_processes_busy_cores"] <= prov["cores"] + 0.5
    assert common.Store(path).has("k")

    data = json.loads(path.read_text())
    data["k"]["provenance"]["commit"] = "0" * 40  # measured with an older commit
    path.write_text(json.dumps(data))
    assert not common.Store(path).has("k")
    data["k"]["provenance"].update(commit=head, uncommitted_changes="someotherdiff")
    path.write_text(json.dumps(data))
    assert not common.Store(path).has("k")
    assert not common.Store(path, force=True).has("k")


@pytest.mark.usefixtures("solver_available")
def test_inner_iterations_are_timed_in_a_real_run(tmp_path, anf_tiny_mesh):
    from fosc.history import read_history

    rec = bench.inner_iterations(tmp_path / "st", anf_tiny_mesh, "tiny", 1, case=str(REPO / "cases" / "smoke.toml"))
    assert rec["inner_run_steps"] == bench.INNER_STEPS
    assert rec["inner_run_iterations_per_step"] == bench.INNER_ITERS
    h = read_history(tmp_path / "st" / "results" / "pitch_a0.h5")
    assert len(h.data) == bench.INNER_STEPS and (h.data["inner_iters"] == bench.INNER_ITERS).all()
    expected = anf_tiny_mesh.n_cells * bench.INNER_STEPS * bench.INNER_ITERS / rec["inner_run_seconds"]
    assert rec["inner_iterations_per_second"] == pytest.approx(expected, rel=1e-12)
    # the operator bench reads the config fosc rendered for that case (it has no settings of its own)
    out = subprocess.run([str(bench.solver_exe()), "--bench", "1", "solver.cfg", "--threads", "1"],
                         cwd=tmp_path / "st" / "cases" / bench.PITCH_CASE, capture_output=True, text=True, check=True).stdout
    figures = dict(re.findall(r"^(\w+) ([-+0-9.eE]+)$", out, re.M))
    assert int(figures["cells"]) == anf_tiny_mesh.n_cells and float(figures["cell_residuals_per_second"]) > 0


def test_report_names_a_missing_figure_instead_of_printing_nan(tmp_path):
    """An OpenFOAM record without the solver clock times (stored by code older than the logging)."""
    store = common.Store(tmp_path / "results.json")
    store.data = {
        "compare/coarse/bundled": {"damping_sum": -266.9, "Cm_alpha": -16.34, "r2": 0.9999, "wall_s": 54.0},
        "compare/coarse/openfoam": {"damping_sum": -303.4, "Cm_alpha": -15.41, "r2": 0.9991, "wall_s": 9134.0},
    }
    text = bench.write_report(store, tmp_path / "performance.md").read_text()
    assert not re.search(r"\bnan\b", text)
    assert "solver CPU not recorded" in text
    assert "carry no provenance" in text


def test_a_study_result_of_other_code_is_computed_again_not_restamped(tmp_path):
    """`fosc run` skips a case whose complete history exists; the benchmarks re-measure an item
    when the code changed, so they must not fit (and record as this commit's) a history that
    older code wrote. A real solver run: the tiny ANF smoke case."""
    import h5py

    study = tmp_path / "s"
    args = ("run", "--case", str(REPO / "cases" / "smoke.toml"), "--mode", "pitch", "--alpha", "0",
            "--threads", "1", "--study", str(study))
    h5 = study / "results" / "pitch_a0.h5"

    def made():
        with h5py.File(h5, "r") as f:
            return str(f.attrs["fosc_commit"]), str(f.attrs["started"])

    common.fosc(*args)
    first = made()
    common.fosc(*args)  # the same code: the finished case is kept (an interrupted benchmark resumes)
    assert made() == first
    with h5py.File(h5, "r+") as f:
        f.attrs["fosc_commit"] = "0" * 40  # as an older commit wrote it
    marker = study / "cases" / "pitch_a0" / "old-code-was-here"
    marker.touch()
    common.fosc(*args)
    assert made()[0] == first[0]  # written again, by this code
    assert not marker.exists() and (study / "cases" / "pitch_a0" / "solver.log").exists()
    assert not common.drop_results_of_other_code(study)
