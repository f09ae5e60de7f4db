"""The presentation of a study's results: the derivative table (text, rich, Markdown), plots and
a Markdown summary (`study/report/*.png` + `summary.md`).

matplotlib is loaded by the first plot, not on import: the CLI prints a table without it.
"""
from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
import pandas as pd

from fosc.errors import BAD_INPUT, IO_FAILED, FoscError
from fosc.fit import CaseFit
from fosc.history import force_parts, now_iso, read_history
from fosc.io import replace_atomically, write_atomic
from fosc.lfd import FIT_TYPE
from fosc.motion import Kinematics
from fosc.names import OSCILLATING_MODES
from fosc.separate import SeparationResult, separate


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt

MODE_STYLE = {"pitch": ("C0", "o"), "plunge": ("C1", "s"), "flap": ("C2", "^"), "steady": ("k", "D")}
#: table column -> panel of the derivatives figure it belongs to
PANELS = {
    "static": ["Cm_alpha_pitch", "Cm_alpha_plunge", "Cm_theta_flap"],
    "damping": ["damping_sum", "Cm_alphadot", "Cmq", "plunge_plus_flap"],
    "closure": ["closure_damping", "closure_Cm_alpha"],
    "cm0": ["Cm0_steady", "Cm0_pitch", "Cm0_plunge", "Cm0_flap"],
}
ALIASES = {"Cm_alpha": "Cm_alpha_pitch", "Cmq+Cm_alphadot": "damping_sum", "Cmq_plus_Cm_alphadot": "damping_sum",
           "Cm0": "Cm0_steady", "Cm_theta": "Cm_theta_flap"}
LABELS = {
    "Cm_alpha_pitch": "Cm_alpha (pitch)", "Cm_alpha_plunge": "Cm_alpha (plunge)", "Cm_theta_flap": "Cm_theta (flap)",
    "damping_sum": "Cmq + Cm_alphadot", "Cm_alphadot": "Cm_alphadot", "Cmq": "Cmq",
    "plunge_plus_flap": "plunge + flap", "closure_damping": "closure, damping sum",
    "closure_Cm_alpha": "closure, Cm_alpha", "Cm0_steady": "steady", "Cm0_pitch": "pitch",
    "Cm0_plunge": "plunge", "Cm0_flap": "flap",
}
COLUMN_STYLE = {
    "Cm_alpha_pitch": ("C0", "o"), "Cm_alpha_plunge": ("C1", "s"), "Cm_theta_flap": ("C2", "^"),
    "damping_sum": ("C0", "o"), "Cm_alphadot": ("C1", "s"), "Cmq": ("C2", "^"), "plunge_plus_flap": ("C3", "x"),
    "closure_damping": ("C0", "o"), "closure_Cm_alpha": ("C1", "s"),
    "Cm0_steady": ("k", "D"), "Cm0_pitch": ("C0", "o"), "Cm0_plunge": ("C1", "s"), "Cm0_flap": ("C2", "^"),
}


# --- the derivative table -------------------------------------------------------------------
def _fmt(v, pct=False, derived=False) -> str:
    try:
        v = float(v)
    except (TypeError, ValueError):
        return str(v)
    if not np.isfinite(v):
        return "-"
    s = f"{100 * v:+.2f} %" if pct else f"{v:.4g}"
    return s + ("*" if derived else "")


DISPLAY = [
    ("alpha [deg]", "alpha_deg"), ("Cm0", "Cm0"), ("Cm_alpha", "Cm_alpha_pitch"),
    ("Cm_alpha plunge", "Cm_alpha_plunge"), ("Cm_theta flap", "Cm_theta_flap"),
    ("Cmq+Cm_alphadot", "damping_sum"), ("Cm_alphadot", "Cm_alphadot"), ("Cmq", "Cmq"),
    # the damping terms' uncertainty: their spread over the last two cycles (time domain)
    ("± sum", "damping_sum_spread"), ("± Cm_alphadot", "Cm_alphadot_spread"), ("± Cmq", "Cmq_spread"),
    ("closure damping", "closure_damping"), ("closure Cm_alpha", "closure_Cm_alpha"),
]


def table_cells(row: pd.Series) -> list[str]:
    """Display strings for one table row (derived values marked '*')."""
    derived = set(filter(None, str(row.get("derived", "")).split(",")))
    out = []
    for _, col in DISPLAY:
        if col == "alpha_deg":
            out.append(f"{row['alpha_deg']:g}")
        elif col == "Cm0":
            v = row["Cm0_steady"]
            if not np.isfinite(v):
                vals = [row[f"Cm0_{m}"] for m in OSCILLATING_MODES if np.isfinite(row[f"Cm0_{m}"])]
                v = vals[0] if vals else math.nan
            out.append(_fmt(v))
        else:
            out.append(_fmt(row.get(col, math.nan), pct=col.startswith("closure"), derived=col in derived))
    return out


def rich_table(result: SeparationResult):
    """The derivative table as a rich.table.Table (for a CLI that prints with its own console)."""
    from rich.table import Table

    t = Table(title="Longitudinal derivatives (per rad, rates scaled by L/2V)", show_lines=False)
    for title, _ in DISPLAY:
        t.add_column(title, justify="right")
    t.add_column("modes", justify="left")
    for _, row in result.table.iterrows():
        t.add_row(*table_cells(row), str(row["modes"]))
    return t


def format_table(result: SeparationResult, width: int = 200) -> str:
    """The derivative table as plain text (rich, no colour), with notes and warnings below it."""
    from rich.console import Console

    buf = io.StringIO()
    console = Console(file=buf, width=width, color_system=None, force_terminal=False, legacy_windows=False)
    console.print(rich_table(result))
    lines = [buf.getvalue().rstrip()]
    lines.append("* derived from the other two modes; Cm0 from the steady case when there is one, else the first mode; "
                 "closure = (plunge + flap - pitch) / pitch; ± = spread of the damping term over the last two cycles")
    if result.warnings:
        lines.append("warnings:")
        lines.extend(f"  - {w}" for w in result.warnings)
    if result.files:
        lines.append("written: " + ", ".join(str(p) for p in result.files.values()))
    return "\n".join(lines)


# --- plots ----------------------------------------------------------------------------------
def _save(fig, path: Path) -> Path:
    try:
        replace_atomically(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        _pyplot().close(fig)
    return path


def _case_regressors(f: CaseFit, data: pd.DataFrame):
    """x signals for the loops: (label, values) pairs for the mode's two excited regressors."""
    L, V = float(f.attrs.get("reference_length", 1.0)), float(f.attrs.get("velocity", 1.0))
    s = L / (2 * V)
    if f.mode == "plunge":  # theta and q vanish in plunge: show its own regressors instead
        return [("dalpha [deg]", np.degrees(data["alpha"].to_numpy() - f.alpha0)),
                ("alphadot_hat", data["alpha_dot"].to_numpy() * s)]
    return [("theta [deg]", np.degrees(data["theta"].to_numpy())), ("q_hat", data["q"].to_numpy() * s)]


def _plot_lfd_loops(f: CaseFit, h, out_dir: Path) -> Path:
    """An LFD record has no time history: its loop is the linear response to the first harmonic,
    Cm - Cm0 = Re(Cm_hat e^{i w t}), over one period of the mode's motion (fosc.motion)."""
    a = h.attrs
    kin = Kinematics.for_mode(f.mode, float(a["alpha0"]), float(a["amplitude"]), float(a["omega"]),
                              float(a["velocity"]))
    t = np.linspace(0.0, 2 * math.pi / kin.omega, 257)
    d = pd.DataFrame(kin.signals(t)).drop(columns="h")
    row = h.data.iloc[-1]
    dcm = np.real(complex(row["Cm_hat_re"], row["Cm_hat_im"]) * np.exp(1j * kin.omega * t))
    return _plot_loops(f, d, dcm, [(np.ones(t.size, bool), dict(lw=1.2, color=MODE_STYLE[f.mode][0],
                                                                  label="LFD: first harmonic"))],
                       "loops of the linear (LFD) response", out_dir)


def _plot_loops(f: CaseFit, data: pd.DataFrame, dcm: np.ndarray, curves, title: str, out_dir: Path) -> Path:
    """`<case>_loops.png`: Cm - Cm0 against the mode's two regressors; curves: (mask, plot style)."""
    fig, axes = _pyplot().subplots(1, 2, figsize=(9, 3.8))
    for ax, (label, x) in zip(axes, _case_regressors(f, data)):
        for sel, style in curves:
            ax.plot(x[sel], dcm[sel], **style)
        ax.set(xlabel=label, ylabel="Cm - Cm0")
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 3))
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(f"{f.case}: {title}")
    fig.tight_layout()
    return _save(fig, out_dir / f"{f.case}_loops.png")


def plot_case(f: CaseFit, out_dir: Path) -> list[Path]:
    h = read_history(f.path)
    if f.fit_type == FIT_TYPE:
        return [_plot_lfd_loops(f, h, out_dir)]
    d = h.data.sort_values("time", kind="stable")
    out = []
    if f.mode == "steady":
        fig, ax = _pyplot().subplots(figsize=(7, 3.5))
        x = d["step"].to_numpy() if "step" in d else np.arange(len(d))
        ax.plot(x, d["Cm"], lw=1)
        ax.axhline(f.coefficients["Cm0"], color="k", ls="--", lw=0.8, label=f"Cm0 = {f.coefficients['Cm0']:.5g}")
        ax.set(xlabel="iteration", ylabel="Cm", title=f"{f.case}: steady convergence")
        ax.legend(loc="best")
        fig.tight_layout()
        out.append(_save(fig, out_dir / f"{f.case}_history.png"))
        return out

    t = d["time"].to_numpy()
    cm = d["Cm"].to_numpy()
    fig, ax = _pyplot().subplots(figsize=(8, 3.8))
    ax.axvspan(min(t[0], 0.0), f.t_start, color="0.85", label=f"transient ({f.transient_cycles:g} cycle(s), discarded)")
    if t[-1] > f.t_end:
        ax.axvspan(f.t_end, t[-1], color="0.93", label="incomplete cycle (not fitted)")
    ax.plot(t, cm, lw=1, label="Cm")
    for i in range(int(math.floor(t[-1] / f.period)) + 1):
        ax.axvline(i * f.period, color="0.6", lw=0.5, ls=":")
    damp = f.damping_term
    ax.set(xlabel="time [s]", ylabel="Cm",
           title=f"{f.case}: {damp} = {f.coefficients[damp]:.5g} ± {f.std.get(damp, math.nan):.2g}, R² = {f.r2:.6f}")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    out.append(_save(fig, out_dir / f"{f.case}_history.png"))

    sel = (t >= f.t_start - 1e-9 * f.period) & (t < f.t_end - 1e-9 * f.period)
    out.append(_plot_loops(f, d, cm - f.coefficients["Cm0"],
                           [(~sel, dict(color="0.75", lw=0.8, label="transient")),
                            (sel, dict(lw=1.2, color=MODE_STYLE[f.mode][0], label="fitted cycles"))],
                           "hysteresis loops", out_dir))
    return out


def read_reference(reference_csv) -> tuple[pd.DataFrame, list[str]]:
    """Reference points: alpha_deg plus derivative columns (table names or aliases)."""
    p = Path(reference_csv)
    if not p.exists():
        raise FoscError(f"reference CSV {p} not found", "check the path of --reference", IO_FAILED)
    try:
        ref = pd.read_csv(p, comment="#", skipinitialspace=True)
    except Exception as exc:
        raise FoscError(f"cannot read reference CSV {p}: {exc}", "a CSV with a header line", BAD_INPUT) from None
    ref.columns = [str(c).strip() for c in ref.columns]
    if "alpha_deg" not in ref.columns:
        raise FoscError(f"reference CSV {p.name} has no column 'alpha_deg' (found: {', '.join(ref.columns)})",
                        "columns: alpha_deg plus derivative names such as damping_sum, Cm_alpha_pitch, Cmq",
                        BAD_INPUT)
    ref = ref.rename(columns={c: ALIASES[c] for c in ref.columns if c in ALIASES and ALIASES[c] not in ref.columns})
    known = {c for cols in PANELS.values() for c in cols}
    unused = [c for c in ref.columns if c != "alpha_deg" and c not in known]
    return ref, unused


def _panel(ax, table: pd.DataFrame, cols: list[str], ref: pd.DataFrame | None, scale: float = 1.0):
    a = table["alpha_deg"].to_numpy(float)
    for col in cols:
        y = table[col].to_numpy(float) * scale
        if not np.isfinite(y).any():
            continue
        color, marker = COLUMN_STYLE[col]
        src = table.get(f"source_{col}")
        derived = np.array([bool(s) and s not in OSCILLATING_MODES for s in src]) if src is not None \
            else np.zeros(len(a), bool)
        std = table[f"{col}_std"].to_numpy(float) * scale if f"{col}_std" in table else None
        ax.plot(a, y, color=color, lw=0.8)
        m = ~derived & np.isfinite(y)
        if m.any():
            ax.errorbar(a[m], y[m], yerr=None if std is None else np.nan_to_num(std[m]), fmt=marker, color=color,
                        capsize=3, label=LABELS[col])
        if derived.any():
            ax.plot(a[derived], y[derived], marker, mfc="none", color=color, label=f"{LABELS[col]} (derived)")
        if ref is not None and col in ref.columns:
            r = ref[["alpha_deg", col]].dropna()
            ax.plot(r["alpha_deg"], r[col] * scale, "x", color=color, ms=8, mew=2, label=f"{LABELS[col]} (reference)")
    ax.set_xlabel("alpha0 [deg]")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=7)


def plot_derivatives(table: pd.DataFrame, out_dir: Path, ref: pd.DataFrame | None) -> list[Path]:
    fig, axes = _pyplot().subplots(1, 3, figsize=(14, 4.2))
    _panel(axes[0], table, PANELS["static"], ref)
    axes[0].set(ylabel="per rad", title="static: Cm_alpha per mode")
    _panel(axes[1], table, PANELS["damping"], ref)
    axes[1].set(ylabel="per rad", title="damping terms")
    _panel(axes[2], table, PANELS["closure"], ref, scale=100.0)
    axes[2].axhspan(-5, 5, color="0.9", zorder=0)
    axes[2].set(ylabel="%", title="closure (plunge + flap - pitch) / pitch")
    fig.tight_layout()
    paths = [_save(fig, out_dir / "derivatives.png")]
    fig, ax = _pyplot().subplots(figsize=(6.5, 4.2))
    _panel(ax, table, PANELS["cm0"], ref)
    ax.set(ylabel="Cm0", title="mean pitching moment against alpha0")
    fig.tight_layout()
    paths.append(_save(fig, out_dir / "cm0.png"))
    return paths


def plot_static(fits: list[CaseFit], out_dir: Path) -> Path | None:
    """static.png: the mean normal and axial force of each case (its steady state for LFD and
    steady cases, the mean over the fitted cycles otherwise) against alpha0, by mode."""
    if not fits:
        return None
    fig, axes = _pyplot().subplots(1, 2, figsize=(11, 4.2))
    for ax, name in zip(axes, ("CN0", "CA0")):
        for mode, (color, marker) in MODE_STYLE.items():
            pts = sorted((f.alpha0_deg, f.coefficients[name]) for f in fits
                         if f.mode == mode and np.isfinite(f.coefficients.get(name, math.nan)))
            if pts:
                ax.plot(*zip(*pts), marker=marker, color=color, lw=0.8, label=mode)
        ax.set(xlabel="alpha0 [deg]", ylabel=name, title=f"{name}: mean {'normal' if name == 'CN0' else 'axial'} "
               "force against alpha0")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    return _save(fig, out_dir / "static.png")


def case_note(f: CaseFit) -> str:
    """Why a case's numbers deserve a second look (or how they were obtained), for the cases table."""
    # (an unsteady steady start is no defect of a time-domain case, whose transient cycle absorbs
    # it; the fit says so for an LFD record, in its warnings)
    notes = [str(f.attrs["method_note"])] if f.attrs.get("method_note") else []
    notes += [w.split(": ", 1)[-1] for w in f.warnings]
    return "; ".join(dict.fromkeys(notes)) or "-"


#: estimate.csv column -> the CFD table column it is drawn beside (fosc estimate, docs/estimate.md)
ESTIMATE_BESIDE = {"Cm_alpha": "Cm_alpha_pitch", "damping_sum": "damping_sum", "Cmq": "Cmq",
                   "Cm_alphadot": "Cm_alphadot"}


def plot_estimate(table: pd.DataFrame, estimate_csv: Path, out_dir: Path) -> Path | None:
    """estimate.png: the component estimate's totals (lines) beside the CFD derivatives (markers)
    against alpha; None when the study has no estimate.csv."""
    if not Path(estimate_csv).is_file():
        return None
    est = pd.read_csv(estimate_csv, comment="#")
    est = est[est["component"] == "total"].sort_values("alpha_deg")
    fig, axes = _pyplot().subplots(1, 2, figsize=(11, 4.2))
    for ax, cols, title in ((axes[0], ["Cm_alpha"], "static"),
                            (axes[1], ["damping_sum", "Cmq", "Cm_alphadot"], "damping terms")):
        for col in cols:
            cfd = ESTIMATE_BESIDE[col]
            color, marker = COLUMN_STYLE[cfd]
            ax.plot(est["alpha_deg"], est[col], "--", color=color, lw=1.2, label=f"{LABELS.get(col, col)} (estimate)")
            if cfd in table:
                y = table[cfd].to_numpy(float)
                m = np.isfinite(y)
                ax.plot(table["alpha_deg"].to_numpy(float)[m], y[m], marker, color=color, label=f"{LABELS[cfd]} (CFD)")
        ax.set(xlabel="alpha0 [deg]", ylabel="per rad", title=f"{title}: CFD and component estimate")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    return _save(fig, out_dir / "estimate.png")


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---:" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


#: the force split of the report: total, pressure and viscous part of each
SPLIT_COLUMNS = ("CA", "CN", "Cm")


def viscous_force_rows(results_dir: Path) -> list[list[str]]:
    """One row per history with viscous force columns: case, flow model, and for CA, CN, Cm the
    total, the pressure and the viscous part (fosc.history.force_parts)."""
    rows = []
    for path in sorted(Path(results_dir).glob("*.h5")):
        try:
            hist = read_history(path)
        except FoscError:  # not a case history (derivatives.h5) or damaged: separate says so
            continue
        parts = force_parts(hist, SPLIT_COLUMNS)
        if parts is None:
            continue
        row = [hist.name, str(hist.attrs.get("flow_model", "")), str(hist.attrs.get("mesh_level", ""))]
        for c in SPLIT_COLUMNS:
            row += [f"{parts[c]:.6g}", f"{parts[c + '_pressure']:.6g}", f"{parts[c + '_visc']:.6g}"]
        rows.append(row)
    return rows


def make_report(results_dir, out_dir, reference_csv=None) -> Path:
    """Write the plots and `summary.md` into out_dir; returns the summary path."""
    results_dir, out_dir = Path(results_dir), Path(out_dir)
    ref, unused = (read_reference(reference_csv) if reference_csv is not None else (None, []))
    result: SeparationResult = separate(results_dir, write=False)
    out_dir.mkdir(parents=True, exist_ok=True)
    case_plots: dict[str, list[Path]] = {}
    warnings = list(result.warnings)
    for f in result.fits:
        try:
            case_plots[f.case] = plot_case(f, out_dir)
        except Exception as exc:  # a plot must not lose the whole report
            warnings.append(f"{f.case}: plot failed ({exc})")
    summary_plots = plot_derivatives(result.table, out_dir, ref)
    static_plot = plot_static(result.fits, out_dir)
    estimate_plot = plot_estimate(result.table, results_dir / "estimate.csv", out_dir)
    if unused:
        warnings.append(f"reference columns not plotted (unknown names): {', '.join(unused)}")

    md = [f"# fosc report: {results_dir}", "", f"Generated {now_iso()} from {len(result.fits)} case(s).", ""]
    md += ["## Derivatives", "", "Per radian, rates scaled by L/(2V), Cm positive nose-up about the moment "
           "reference; `*` marks a value derived from the other two modes; closure = (plunge + flap - pitch) / pitch; "
           "± = spread of the damping term over the last two cycles (time domain).",
           ""]
    md.append(_md_table([t for t, _ in DISPLAY] + ["modes"],
                        [table_cells(r) + [str(r["modes"])] for _, r in result.table.iterrows()]))
    md += ["", "![derivatives](derivatives.png)", "", "![Cm0](cm0.png)", ""]
    if static_plot is not None:
        md += [f"![static forces]({static_plot.name})", ""]
    if estimate_plot is not None:
        md += ["Component estimate (`fosc estimate`, lines) beside the CFD (markers):", "",
               f"![estimate]({estimate_plot.name})", ""]
    if ref is not None:
        md += [f"Reference points (crosses) from `{Path(reference_csv).name}`.", ""]
    md += ["## Cases", ""]
    rows = []
    for f in result.fits:
        damp = f.damping_term
        rows.append([f.case, f.mode, f"{f.alpha0_deg:g}", f"{f.coefficients.get('Cm0', math.nan):.5g}",
                     (f"{damp} = {f.coefficients[damp]:.5g}"
                      + (f" ± {f.damping_spread:.2g}" if np.isfinite(f.damping_spread) else "")) if damp else "-",
                     f"{f.r2:.6f}" if np.isfinite(f.r2) else "-", f"{f.rms:.3g}" if np.isfinite(f.rms) else "-",
                     str(f.n_cycles) if f.n_cycles else "-", f.fit_type, "yes" if f.converged else "no", case_note(f), f.source])
    md.append(_md_table(["case", "mode", "alpha [deg]", "Cm0", "damping term", "R²", "RMS", "cycles",
                         "method", "converged", "note", "source"], rows))
    md.append("")
    for case, paths in case_plots.items():
        md.append(f"### {case}")
        md.append("")
        md += [f"![{p.stem}]({p.name})" for p in paths]
        md.append("")
    visc = viscous_force_rows(results_dir)
    if visc:
        md += ["## Pressure and viscous forces", "",
               "Converged values (steady: last iteration; oscillating: mean over the last cycle); "
               "viscous = the wall shear stress integrated, pressure = total - viscous.", ""]
        md.append(_md_table(["case", "model", "mesh"] + [f"{c} {part}" for c in SPLIT_COLUMNS
                                                         for part in ("total", "pressure", "viscous")], visc))
        md.append("")
    if any(f.mode == "plunge" for f in result.fits):
        md += ["Plunge loops are drawn against dalpha and alphadot_hat (theta and q vanish in plunge).", ""]
    if warnings:
        md += ["## Warnings", ""] + [f"- {w}" for w in warnings] + [""]
    summary = out_dir / "summary.md"
    write_atomic(summary, "\n".join(md))
    return summary
