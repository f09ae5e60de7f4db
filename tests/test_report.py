"""Report: plots and summary.md for a small synthetic study."""
import math

import pytest

from fosc.errors import FoscError
from fosc.fit import synthetic_history
from fosc.history import write_history
from fosc.report import make_report

D = dict(Cm0=0.01, Cm_alpha=-16.5, Cm_alphadot=-68.7, Cmq=-200.0, CN0=0.1, CN_alpha=22.0, CA0=0.45)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    res = root / "results"
    for a, modes in ((0, ("steady", "pitch", "plunge", "flap")), (20, ("pitch", "plunge"))):
        for m in modes:
            data, attrs = synthetic_history(m, math.radians(a), D, cycles=3, steps_per_cycle=60, noise=0.01, seed=a)
            write_history(res / f"{attrs['case']}.h5", data, attrs, True, "complete")
    return root


def test_report_writes_plots_and_summary(study):
    ref = study / "ref.csv"
    ref.write_text("alpha_deg,damping_sum,Cm_alpha,unknown_col\n0,-274,-18.8,1\n20,-250,,2\n")
    summary = make_report(study / "results", study / "report", reference_csv=ref)
    assert summary == study / "report" / "summary.md"
    out = study / "report"
    expected = ["derivatives.png", "cm0.png", "steady_a0_history.png"]
    for case in ("pitch_a0", "plunge_a0", "flap_a0", "pitch_a20", "plunge_a20"):
        expected += [f"{case}_history.png", f"{case}_loops.png"]
    for name in expected:
        p = out / name
        assert p.exists(), name
        assert p.stat().st_size > 10_000, name  # a real figure, not an empty canvas
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob("*.tmp*"))
    text = summary.read_text()
    assert len(text) > 1000
    for name in expected:
        assert f"]({name})" in text, name  # linked
    table = derivative_table(text)
    assert set(table) == {"0", "20"}
    full, two_modes = table["0"], table["20"]
    # the fitted values of the synthetic study (1 % noise), in the right columns
    assert float(full["Cm_alpha"]) == pytest.approx(D["Cm_alpha"], rel=0.01)
    assert float(full["Cmq+Cm_alphadot"]) == pytest.approx(D["Cmq"] + D["Cm_alphadot"], rel=0.01)
    assert float(full["Cmq"]) == pytest.approx(D["Cmq"], rel=0.02)
    # at 20 deg there is no flap case: Cmq is derived from pitch - plunge and marked so; at 0 it is fitted
    assert two_modes["Cmq"].endswith("*") and not full["Cmq"].endswith("*")
    assert float(two_modes["Cmq"].rstrip("*")) == pytest.approx(D["Cmq"], rel=0.02)
    assert full["modes"] == "steady+pitch+plunge+flap" and two_modes["modes"] == "pitch+plunge"
    assert "unknown_col" in text  # unknown reference columns reported
    assert not (study / "results" / "derivatives.csv").exists()  # the report does not write products


def derivative_table(summary: str) -> dict[str, dict[str, str]]:
    """The rows of the Markdown derivative table of summary.md, by alpha: {column title: cell}."""
    lines = summary.split("## Derivatives", 1)[1].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("| alpha [deg]"))
    header = [c.strip() for c in lines[start].strip("|").split("|")]
    rows = {}
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        rows[cells[0]] = dict(zip(header, cells))
    return rows


def test_report_reference_needs_alpha(study, tmp_path):
    bad = tmp_path / "ref.csv"
    bad.write_text("alpha,damping_sum\n0,-274\n")
    with pytest.raises(FoscError, match="alpha_deg"):
        make_report(study / "results", tmp_path / "report", reference_csv=bad)
    assert not (tmp_path / "report").exists()


def test_report_draws_lfd_records_as_first_harmonic_loops(tmp_path):
    """An LFD record has one row and no motion columns: the report draws its loops from the
    complex amplitude over one period of the motion (no 'plot failed' warning), lists the case
    with its method and the reason a point is suspect, and plots the static forces."""
    from fosc import lfd
    from fosc.motion import Kinematics

    res = tmp_path / "results"
    _, attrs = synthetic_history("pitch", 0.0, D, cycles=3, steps_per_cycle=60)
    kin = Kinematics.for_mode("pitch", 0.0, attrs["amplitude"], attrs["omega"], attrs["velocity"])
    r = lfd.regressor_harmonics(kin, attrs["reference_length"])
    cm_hat = D["Cm_alpha"] * r["dalpha"] + (D["Cmq"] + D["Cm_alphadot"]) * r["q_hat"]
    cn_hat = D["CN_alpha"] * r["dalpha"]
    row = {"Cm0": D["Cm0"], "CN0": D["CN0"], "CA0": D["CA0"], "Cm_re": cm_hat.real, "Cm_im": cm_hat.imag,
           "CN_re": cn_hat.real, "CN_im": cn_hat.imag, "CA_re": 0.0, "CA_im": 0.0, "linear_residual": 1e-6,
           "gmres_iters": 10, "residual_evals": 21, "status": "solved", "steady_status": "unsteady",
           "steady_iters": 800, "seconds": 1.0}
    data, extra = lfd.record(row)
    write_history(res / "pitch_a0.h5", data, {**attrs, **extra}, True, "complete")
    summary = make_report(res, tmp_path / "report")
    text = summary.read_text()
    assert "plot failed" not in text
    for name in ("pitch_a0_loops.png", "static.png"):
        assert (tmp_path / "report" / name).stat().st_size > 10_000, name
        assert f"]({name})" in text, name
    case_row = next(line for line in text.splitlines() if line.startswith("| pitch_a0 |"))
    assert "| lfd |" in case_row and "steady start that is unsteady" in case_row
    assert float(derivative_table(text)["0"]["Cmq+Cm_alphadot"]) == pytest.approx(D["Cmq"] + D["Cm_alphadot"],
                                                                                    rel=1e-9)
