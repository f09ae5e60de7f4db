"""Linearised frequency domain (fosc/lfd.py, solver/src/lfd.cpp; docs/lfd.md), at small size."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import real_job
from fosc import lfd
from fosc.fit import REGRESSORS, fit_case, synthetic_history
from fosc.history import History
from fosc.motion import OSCILLATING_MODES, Kinematics, time_levels

A = math.radians(1.0)


# ---------------------------------------------------------------------------- no solver
def test_first_harmonics_of_the_pitching_motion_are_the_exact_amplitudes():
    w, V, L = 40.0, 500.0, 0.1
    kin = Kinematics.for_mode("pitch", 0.0, A, w, V)
    h = lfd.frame_harmonics(kin)
    assert h["theta"] == pytest.approx(-1j * A, abs=1e-14)          # A sin wt
    assert h["theta_dot"] == pytest.approx(A * w, abs=1e-12)        # A w cos wt
    assert abs(h["vz"]) < 1e-14
    r = lfd.regressor_harmonics(kin, L)
    assert r["dalpha"] == pytest.approx(-1j * A, abs=1e-14)
    assert r["q_hat"] == pytest.approx(A * w * L / (2 * V), abs=1e-14)


def test_plunge_velocity_harmonic_is_that_of_v_tan_of_a_sine():
    """hdot = -V tan(A sin wt) along n; tan(A sin x) has the sine coefficient A + A^3/4 + A^5/12 + ..."""
    w, V, a0 = 40.0, 500.0, math.radians(10.0)
    kin = Kinematics.for_mode("plunge", a0, A, w, V)
    h = lfd.frame_harmonics(kin)
    hdot_hat = -V * (-1j) * (A + A**3 / 4 + A**5 / 12)
    n = kin.normal
    assert h["vx"] == pytest.approx(hdot_hat * n[0], rel=1e-9)
    assert h["vz"] == pytest.approx(hdot_hat * n[2], rel=1e-9)
    assert abs(h["theta"]) < 1e-15


@pytest.mark.parametrize("mode", OSCILLATING_MODES)
def test_lfd_derivatives_mean_what_the_time_domain_fit_means(mode):
    """A linear-model history fitted by fosc.fit and its first harmonic turned into derivatives
    by fosc.lfd give the same numbers: the two methods measure the same coefficients."""
    true = {"Cm0": 0.01, "Cm_alpha": -17.0, "Cm_alphadot": -12.0, "Cmq": -280.0,
            "CN0": 0.02, "CN_alpha": 13.0, "CN_alphadot": 40.0, "CNq": 90.0}
    data, attrs = synthetic_history(mode, math.radians(10.0), true, amplitude=A, cycles=3,
                                    steps_per_cycle=200, transient_cycles=1)
    fitted = fit_case(History(data, attrs, complete=True)).coefficients
    kin = Kinematics.for_mode(mode, attrs["alpha0"], A, attrs["omega"], attrs["velocity"])
    last = data.iloc[-200:]  # one whole period, equally spaced
    amps = {c: lfd.first_harmonic(last[c], attrs["omega"], last["time"]) for c in ("Cm", "CN")}
    got = lfd.derivatives(kin, attrs["reference_length"], amps, {"Cm": 0.01, "CN": 0.02, "CA": 0.0})
    for name in REGRESSORS[mode][1][1:] + REGRESSORS[mode][2][1:]:
        assert got[name] == pytest.approx(fitted[name], rel=1e-9, abs=1e-9), name


def test_bdf2_symbol_tends_to_i_omega():
    w = 30.0
    for n in (50, 200, 800):
        s = lfd.bdf2_symbol(w, 2 * math.pi / w / n)
        # BDF2: s = i w - (i w)^3 dt^2 / 3 + O(dt^3): relative error (w dt)^2 / 3
        assert abs(s - 1j * w) / w == pytest.approx((2 * math.pi / n) ** 2 / 3, rel=0.1)


# ---------------------------------------------------------------------------- solver runs
def _run_lfd(job, kins, extra=None, dt=None):
    """Render the steady case, add the lfd keys, run the solver; lfd_result.csv as a frame."""
    from fosc.solver_adapters import get_adapter
    from fosc.solver_adapters.bundled import solver_binary

    get_adapter("bundled").prepare(job)
    lfd.lfd_modes_table(kins, dt).to_csv(job.case_dir / "lfd_modes.csv", index=False, float_format="%.17g")
    _set_keys(job.case_dir / "solver.cfg", {"lfd": 1, **(extra or {})})
    out = subprocess.run([str(solver_binary()), "solver.cfg"], cwd=job.case_dir, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr
    return lfd.read_result(job.case_dir / "lfd_result.csv").set_index("mode")


def _set_keys(cfg, keys):
    """Set solver.cfg keys (each key appears once: fosc-solver requires every key exactly once)."""
    lines = [ln for ln in cfg.read_text().splitlines() if ln.split("=")[0].strip() not in keys]
    cfg.write_text("\n".join(lines + [f"{k} = {v}" for k, v in keys.items()]) + "\n")


def _time_domain_from_steady(job, spec_t, job_t):
    """The fitted coefficients of the time-accurate case job_t started from the steady state the
    LFD case `job` converged (its solution.bin as the initial solution)."""
    from fosc.case import merge_history
    from fosc.provenance import solver_history_attributes as history_attrs
    from fosc.solver_adapters import get_adapter

    adapter = get_adapter("bundled")
    adapter.prepare(job_t)
    _set_keys(job_t.case_dir / "solver.cfg", {"initial_solution": job.case_dir / "solution.bin"})
    raw = adapter.launch(job_t)
    data = merge_history(job_t, raw.data)
    return fit_case(History(data, history_attrs(spec_t, job_t, raw.solver_version, "", ""), complete=True)).coefficients


def _kinematics(job, spec, modes):
    return {m: Kinematics.for_mode(m, job.alpha0, math.radians(spec.motion.amplitude_deg), spec.omega,
                                   job.flow.velocity) for m in modes}


def _derivs(res, kins, L):
    return {m: lfd.derivatives(kins[m], L, {"Cm": r["Cm_hat"], "CN": r["CN_hat"]},
                               {"Cm": r["Cm0"], "CN": r["CN0"], "CA": r["CA0"]}) for m, r in res.iterrows()}


@pytest.mark.slow
@pytest.mark.usefixtures("solver_available")
def test_linearised_motion_preserves_the_free_stream(tmp_path, mesh_cache):
    """verification.md 3 for the linearised motion: uniform flow, every boundary a far field, the
    ANF tiny mesh; the state amplitude of all three modes is round-off (measured 4e-11 of A)."""
    spec, job = real_job("smoke", "steady", 10.0, tmp_path, mesh_cache)
    job.boundary_conditions = {m: "farfield" for m in job.mesh.markers}
    job.solver_settings = {**job.solver_settings, "order": 2, "steady_max_iter": 2}
    amp = math.radians(5.0)
    w = 2 * 0.3 * job.flow.velocity / job.reference_length
    kins = {m: Kinematics.for_mode(m, job.alpha0, amp, w, job.flow.velocity) for m in OSCILLATING_MODES}
    res = _run_lfd(job, kins, {"lfd_write_field": 1, "lfd_max_iter": 20, "limiter_freeze": 0})
    V, rho = job.flow.velocity, job.flow.rho
    scale = np.array([rho, rho * V, rho * V, rho * V, rho * V * V] * 2)
    for m in kins:
        raw = np.fromfile(job.case_dir / f"lfd_{m}.bin", dtype=np.float64)
        n = int(raw[:1].view(np.int64)[0])
        x = raw[1:].reshape(n, 10) / scale
        assert np.abs(x).max() < 1e-9 * amp, f"{m}: response {np.abs(x).max() / amp:.3e} of the amplitude"
        assert res.loc[m, "Cm_hat"] == 0  # no wall: no force at all


@pytest.mark.slow
@pytest.mark.usefixtures("solver_available")
def test_plate_lfd_against_linear_theory_and_the_time_domain(tmp_path, mesh_cache):
    """Plate tiny, M 1.96, pivot c/4 (verification.md 1): LFD of the three modes against theory
    within the distance the time domain has on this mesh (tiny, 1990 cells: 200 x 3 time domain
    Cm_alpha -0.568, damping sum -0.3234, Cm_alphadot 0.3414, Cmq -0.6643, docs/lfd.md), and
    against a time-accurate pitching run (40 steps x 2 cycles) with the LFD given the BDF2 symbol
    of that time step: the same discrete equations, so within 0.5 %."""
    spec, job = real_job("plate", "steady", 0.0, tmp_path / "lfd", mesh_cache, level="tiny")
    kins = _kinematics(job, spec, OSCILLATING_MODES)
    d = _derivs(_run_lfd(job, kins), kins, job.reference_length)
    beta = math.sqrt(1.96**2 - 1)
    theory = {"Cm_alpha": -(4 / beta) * 0.25, "Cmq": -(8 / beta) * (1 / 3 - 0.25 + 0.0625),
              "Cm_alphadot": (8 / beta**3) * (1 / 3 - 0.125)}
    theory["damping_sum"] = theory["Cmq"] + theory["Cm_alphadot"]
    assert d["pitch"]["Cm_alpha"] == pytest.approx(theory["Cm_alpha"], rel=0.06)
    assert d["pitch"]["damping_sum"] == pytest.approx(theory["damping_sum"], rel=0.08)
    assert d["plunge"]["Cm_alphadot"] == pytest.approx(theory["Cm_alphadot"], rel=0.04)
    assert d["flap"]["Cmq"] == pytest.approx(theory["Cmq"], rel=0.06)
    # linear: the three modes close exactly
    assert d["plunge"]["Cm_alphadot"] + d["flap"]["Cmq"] == pytest.approx(d["pitch"]["damping_sum"], rel=1e-3)

    # time domain, 40 steps x 2 cycles from the same steady state, against LFD with BDF2's symbol
    steps = 40
    spec_t, job_t = real_job("plate", "pitch", 0.0, tmp_path / "td", mesh_cache, level="tiny", cycles=2,
                             steps_per_cycle=steps)
    job_t.solver_settings = {**job_t.solver_settings, "inner_tol": 1e-4, "inner_max_iter": 100}
    td = _time_domain_from_steady(job, spec_t, job_t)
    kp = {"pitch": kins["pitch"]}
    d2 = _derivs(_run_lfd(job, kp, dt=float(job_t.dt)), kp, job.reference_length)["pitch"]
    assert d2["Cm_alpha"] == pytest.approx(td["Cm_alpha"], rel=0.005)
    assert d2["damping_sum"] == pytest.approx(td["damping_sum"], rel=0.005)


def test_lfd_records_go_through_separate_unchanged(tmp_path):
    """LFD records of the three modes (amplitudes made from known derivatives) give those
    derivatives in the derivative table, with fit type lfd and the closure of a linear method."""
    from fosc.history import write_history
    from fosc.separate import separate

    true = {"Cm_alpha": -17.0, "Cm_alphadot": -12.0, "Cmq": -280.0}
    a0, V, L, w = math.radians(10.0), 516.97, 0.03175, 2 * 0.0898 * 516.97 / 0.03175
    for mode in OSCILLATING_MODES:
        kin = Kinematics.for_mode(mode, a0, A, w, V)
        r = lfd.regressor_harmonics(kin, L)
        cm_hat = {"pitch": true["Cm_alpha"] * r.get("dalpha", 0) + (true["Cmq"] + true["Cm_alphadot"]) * r.get("q_hat", 0),
                  "plunge": true["Cm_alpha"] * r.get("dalpha", 0) + true["Cm_alphadot"] * r.get("alphadot_hat", 0),
                  "flap": true["Cmq"] * r.get("q_hat", 0)}[mode]
        row = {"Cm0": 0.01, "CN0": 0.02, "CA0": 0.9, "Cm_re": cm_hat.real, "Cm_im": cm_hat.imag, "CN_re": 0.0,
               "CN_im": 0.0, "CA_re": 0.0, "CA_im": 0.0, "linear_residual": 1e-6, "gmres_iters": 50,
               "residual_evals": 110, "status": "solved", "steady_status": "converged", "steady_iters": 300,
               "seconds": 1.0}
        data, extra = lfd.record(row)
        attrs = {"case": f"{mode}_a10", "mode": mode, "alpha0": a0, "amplitude": A, "omega": w, "velocity": V,
                 "reference_length": L, "source": "solver", **extra}
        write_history(tmp_path / f"{mode}_a10.h5", data, attrs, complete=True, status="complete")
    res = separate(tmp_path)
    row = res.row(10.0)
    assert row["damping_sum"] == pytest.approx(true["Cmq"] + true["Cm_alphadot"], rel=1e-9)
    assert row["Cm_alphadot"] == pytest.approx(true["Cm_alphadot"], rel=1e-9)
    assert row["Cmq"] == pytest.approx(true["Cmq"], rel=1e-9)
    assert row["Cm_alpha_pitch"] == pytest.approx(true["Cm_alpha"], rel=1e-9)
    assert abs(row["closure_damping"]) < 1e-9
    assert set(res.fits_table["fit_type"]) == {"lfd"}
    assert bool(row["converged"])


@pytest.mark.slow
@pytest.mark.usefixtures("solver_available")
@pytest.mark.parametrize("model", ["euler", "laminar"])
def test_anf_lfd_equals_the_time_domain_on_a_tiny_mesh(tmp_path, mesh_cache, model):
    """ANF tiny (8199 cells), first order (a smooth operator: no limiter), pitching 1 deg at
    k = 0.0898, 12 steps per cycle: the time-accurate run from the converged steady state and the
    LFD with BDF2's symbol of that step solve the same discrete equations (to the inner tolerance
    and the amplitude's non-linearity): within 0.5 %, inviscid and with the Navier-Stokes terms
    (laminar, no-slip walls moving with the body: the viscous fluxes and the wall velocity are in
    the linearised residual and in its motion derivative)."""
    settings = {"order": 1, "steady_max_iter": 1500, "steady_tol": 1e-5}
    spec, job = real_job("smoke", "steady", 0.0, tmp_path / "lfd", mesh_cache, model=model)
    job.solver_settings = {**job.solver_settings, **settings}
    steps = 12
    spec_t, job_t = real_job("smoke", "pitch", 0.0, tmp_path / "td", mesh_cache, cycles=2, steps_per_cycle=steps,
                             model=model)
    kins = _kinematics(job, spec_t, ["pitch"])
    res = _run_lfd(job, kins, dt=float(job_t.dt))
    assert res.loc["pitch", "steady_status"] in ("converged", "settled")
    lfd_bdf2 = _derivs(res, kins, job.reference_length)["pitch"]
    job_t.solver_settings = {**job_t.solver_settings, **settings, "inner_tol": 1e-4, "inner_max_iter": 200}
    td = _time_domain_from_steady(job, spec_t, job_t)
    assert lfd_bdf2["Cm_alpha"] == pytest.approx(td["Cm_alpha"], rel=0.005)
    assert lfd_bdf2["damping_sum"] == pytest.approx(td["damping_sum"], rel=0.005)


@pytest.mark.slow
@pytest.mark.usefixtures("solver_available")
def test_auto_method_uses_lfd_where_the_steady_start_converges_else_the_time_domain(tmp_path, mesh_cache):
    """`--method auto` on the plate tiny: with the steady start converged every mode is an LFD
    record; with a steady start cut at 20 iterations (not converged) the solver skips the linear
    solves and the modes run in the time domain, their histories saying why and what the LFD
    attempt cost (so that a study's wall time counts it: benchmarks/anf_study.py)."""
    import json
    from conftest import spec_with_settings
    from fosc.history import read_history, seconds_between
    from fosc.separate import separate
    from fosc.spec import apply_overrides
    from fosc.sweep import run_sweep

    spec = apply_overrides(spec_with_settings("plate"), method="auto", level="tiny")
    res = run_sweep(spec, [0.0], ["pitch", "flap"], study_dir=tmp_path / "ok")
    assert [o.status for o in res.outcomes] == ["done", "done"]
    for o in res.outcomes:
        assert read_history(o.history).attrs["method"] == "lfd"
    table = separate(tmp_path / "ok" / "results").row(0.0)
    assert np.isfinite(table["Cm_alphadot"])  # derived: pitch - flap

    short = apply_overrides(spec_with_settings("plate", steady_max_iter=20, inner_max_iter=5), method="auto",
                            level="tiny", cycles=2, steps_per_cycle=8)
    res = run_sweep(short, [0.0], ["pitch"], study_dir=tmp_path / "fallback")
    (o,) = res.outcomes
    assert o.status == "done" and "time domain" in o.message
    attrs = read_history(o.history).attrs
    assert attrs["method"] == "time_domain" and "unsteady" in attrs["method_note"]
    attempt = json.loads((tmp_path / "fallback" / "cases" / "lfd_a0" / "case.json").read_text())
    assert attrs["lfd_attempt_case"] == "lfd_a0"
    assert attrs["lfd_attempt_seconds"] == seconds_between(attempt["started"], attempt["finished"])
    assert attrs["started"] >= attempt["finished"]  # the time domain's own run time excludes the attempt
    # the study's wall time (make anf-study's README) is the time domain's run plus the attempt, once
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    from anf_study import _case_seconds

    total, attempts, rows, _ = _case_seconds(tmp_path / "fallback" / "results")
    assert attempts == attrs["lfd_attempt_seconds"]
    assert total == seconds_between(attrs["started"], attrs["finished"]) + attempts
    assert "LFD attempt" in rows[0][4]


@pytest.mark.slow
def test_auto_method_falls_back_to_the_time_domain_when_the_steady_start_fails(tmp_path, mesh_cache):
    """`--method auto` with a steady start that diverges (plate tiny, LU-SGS under-relaxed to omega
    0.2, which is unstable): the LFD case directory says failed, and each mode is still tried in
    the time domain, the reason in its outcome (here that diverges too: both modes failed)."""
    import json

    from conftest import spec_with_settings
    from fosc.spec import apply_overrides
    from fosc.sweep import run_sweep

    spec = apply_overrides(spec_with_settings("plate", lusgs_omega=0.2),
                           method="auto", level="tiny", cycles=2, steps_per_cycle=8)
    res = run_sweep(spec, [0.0], ["pitch", "flap"], study_dir=tmp_path)
    assert [o.status for o in res.outcomes] == ["failed", "failed"]
    lfd_status = json.loads((tmp_path / "cases" / "lfd_a0" / "case.json").read_text())["status"]
    assert lfd_status.startswith("failed: ") and "diverged" in lfd_status
    for o in res.outcomes:  # both modes tried: the first failure does not drop the second
        assert "auto: steady start failed" in o.message and "diverged in the steady phase" in o.message


@pytest.mark.slow
def test_lfd_flap_composed_as_pitch_minus_plunge_equals_its_own_solve(tmp_path, mesh_cache):
    """The flap's frame motion is the pitch's minus the plunge's, so by default the LFD solves two
    modes and composes the flap (no GMRES of its own); plate tiny: its Cmq and Cm_theta equal those
    of a flap solved on its own (lfd_compose = false) to lfd_tol of Cmq (the linear-solve tolerance)."""
    from conftest import spec_with_settings
    from fosc.history import read_history
    from fosc.separate import separate
    from fosc.spec import apply_overrides
    from fosc.sweep import run_sweep

    fits = {}
    for compose in (True, False):
        spec = apply_overrides(spec_with_settings("plate"), method="lfd", level="tiny")
        spec = spec.model_copy(update={"motion": spec.motion.model_copy(update={"lfd_compose": compose})})
        st = tmp_path / f"compose-{compose}"
        res = run_sweep(spec, [0.0], ["pitch", "plunge", "flap"], study_dir=st)
        assert [o.status for o in res.outcomes] == ["done"] * 3
        solved = pd.read_csv(st / "cases" / "lfd_a0" / "lfd_modes.csv")["mode"].tolist()
        flap = read_history(st / "results" / "flap_a0.h5")
        if compose:
            assert solved == ["pitch", "plunge"]
            assert flap.attrs["lfd_composed_from"] == "pitch - plunge"
            assert int(flap.data["gmres_iters"].iloc[0]) == 0
        else:
            assert solved == ["pitch", "plunge", "flap"] and "lfd_composed_from" not in flap.attrs
            assert int(flap.data["gmres_iters"].iloc[0]) > 0
        fits[compose] = separate(st / "results").fits
    from fosc.solver_adapters.bundled import BundledSettings

    a, b = ({f.mode: f.coefficients for f in fits[c]} for c in (True, False))
    tol = BundledSettings().lfd_tol
    for name in ("Cmq", "Cm_theta"):
        assert a["flap"][name] == pytest.approx(b["flap"][name], abs=tol * abs(b["flap"]["Cmq"]))
    assert a["pitch"] == b["pitch"] and a["plunge"] == b["plunge"]  # the solved modes are untouched


@pytest.mark.parametrize("alpha0_deg", [0.0, 10.0, 45.0, 85.0])
def test_flap_motion_is_pitch_minus_plunge_and_nothing_else_composes(alpha0_deg):
    """fosc.lfd.composition: at every alpha0 the flap's frame amplitudes are the pitch's minus the
    plunge's (to round-off); pitch and plunge are independent; a different omega never composes."""
    from fosc.lfd import composition, composition_text
    from fosc.motion import Kinematics

    V, w, a0, A = 516.97, 2924.3, math.radians(alpha0_deg), math.radians(1.0)
    kins = {m: Kinematics.for_mode(m, a0, A, w, V) for m in ("pitch", "plunge", "flap")}
    comp = composition(kins)
    assert list(comp) == ["flap"] and composition_text(comp["flap"]) == "pitch - plunge"
    assert comp["flap"]["pitch"] == pytest.approx(1.0, abs=1e-12)
    assert comp["flap"]["plunge"] == pytest.approx(-1.0, abs=1e-12)
    assert composition({"flap": kins["flap"], "pitch": kins["pitch"]}) == {}
    other = {**kins, "flap": Kinematics.for_mode("flap", a0, A, 1.5 * w, V)}
    assert composition(other) == {}


def test_every_flow_model_says_what_its_lfd_linearises():
    from fosc.names import FLOW_MODELS

    assert set(lfd.LINEARISED) == set(FLOW_MODELS)
    assert set(lfd.LEFT_OUT) <= set(FLOW_MODELS)


@pytest.mark.slow
@pytest.mark.usefixtures("solver_available")
def test_lfd_with_the_rans_model_runs_from_the_command_line(tmp_path):
    """`fosc run --method lfd --model sa` end to end on the smoke case (ANF tiny, no-slip walls):
    one LFD record whose provenance says the turbulence was frozen, and a finite damping sum that
    `fosc separate` reads."""
    from typer.testing import CliRunner

    from fosc.cli.app import app
    from fosc.history import read_history

    st = tmp_path / "st"
    r = CliRunner().invoke(app, ["run", "--case", "smoke", "--mode", "pitch", "--method", "lfd", "--model", "sa",
                                 "--threads", "2", "--study", str(st)])
    assert r.exit_code == 0, r.output
    (path,) = (st / "results").glob("*.h5")
    h = read_history(path)
    assert h.attrs["method"] == "lfd" and "frozen" in h.attrs["lfd_linearises"]
    coeffs = fit_case(h).coefficients
    assert np.isfinite(coeffs["damping_sum"]) and coeffs["damping_sum"] < 0
    r = CliRunner().invoke(app, ["separate", str(st / "results")])
    assert r.exit_code == 0, r.output
    assert "frozen turbulence" in r.output  # the user is told what the SA derivatives leave out
