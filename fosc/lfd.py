"""Linearised frequency domain (LFD): the motion's first harmonics and the derivatives from the
complex force amplitudes the solver returns (docs/lfd.md).

Convention: a periodic signal s(t) has the first harmonic s_hat = (2/T) int_0^T s(t) e^{-i w t} dt,
so s(t) ~ s_mean + Re(s_hat e^{i w t}) (A sin wt -> -i A). Everything the solver is given (the frame
amplitudes) and everything the derivatives are measured against (the fit's regressors) is the first
harmonic of the *same* signals of fosc.motion: an LFD derivative means what the time-domain fit
of that mode means.

With C_hat the complex amplitude of a coefficient (Cm or CN) and r1_hat, r2_hat the first
harmonics of the mode's two regressors (fosc.fit.REGRESSORS: pitch dalpha, q_hat; plunge dalpha,
alphadot_hat; flap dtheta, q_hat), the linear model C_hat = a r1_hat + b r2_hat is two real
equations for the two real derivatives a, b.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np
import pandas as pd

from fosc.regressors import REGRESSORS, regressor
from fosc.motion import OSCILLATING_MODES, Kinematics

#: samples per period for the harmonic projections (exact for the trigonometric motions; the
#: plunge's tan(A sin wt) converges spectrally)
HARMONIC_SAMPLES = 256
#: the frame parameters of the motion table that enter the solver's residual (the pivot
#: displacement dx, dy, dz does not: rigid translation changes no face normal or grid speed)
FRAME_SIGNALS = ("theta", "theta_dot", "vx", "vy", "vz")
#: columns of the solver's lfd file (one row per mode)
LFD_FILE_COLUMNS = ("mode", "omega") + tuple(f"{s}_{p}" for s in FRAME_SIGNALS for p in ("re", "im"))


def _period_samples(omega: float, samples: int) -> np.ndarray:
    return np.arange(samples) * (2.0 * math.pi / omega / samples)


def first_harmonic(values, omega: float, times) -> complex:
    """(2/N) sum s(t_j) e^{-i w t_j} over N equally spaced samples of one period."""
    v = np.asarray(values, dtype=float)
    return complex(2.0 / v.size * np.sum(v * np.exp(-1j * omega * np.asarray(times, float))))


def frame_harmonics(kin: Kinematics, samples: int = HARMONIC_SAMPLES) -> dict[str, complex]:
    """First harmonics of the motion table's frame signals (what the solver reads per time level)."""
    t = _period_samples(kin.omega, samples)
    table = kin.table(t)
    return {s: first_harmonic(table[s], kin.omega, t) for s in FRAME_SIGNALS}


def regressor_harmonics(kin: Kinematics, reference_length: float,
                        samples: int = HARMONIC_SAMPLES) -> dict[str, complex]:
    """First harmonics of the mode's fit regressors (fosc.fit.regressor), by name."""
    t = _period_samples(kin.omega, samples)
    sig = kin.signals(t)
    scale = reference_length / (2.0 * kin.velocity)
    names = REGRESSORS[kin.mode][0][1:]
    return {r: first_harmonic(regressor(r, sig.__getitem__, kin.alpha0, scale), kin.omega, t) for r in names}


def bdf2_symbol(omega: float, dt: float) -> complex:
    """What BDF2 makes of d/dt on e^{i w t} sampled at t_n = n dt: (3 - 4 z^-1 + z^-2) / (2 dt),
    z = e^{i w dt}. Given to the solver instead of i w, the LFD solution is the periodic response of
    the time-accurate scheme itself (same dt), so the two can be compared without time error."""
    z1 = np.exp(-1j * omega * dt)
    return complex((3.0 - 4.0 * z1 + z1 * z1) / (2.0 * dt))


def lfd_modes_table(kinematics: Mapping[str, Kinematics], dt: float | None = None) -> pd.DataFrame:
    """The solver's lfd file: one row per mode with the complex frame amplitudes and the symbol
    of d/dt (i w; with dt, that of BDF2 at that time step)."""
    rows = []
    for mode, kin in kinematics.items():
        if mode not in OSCILLATING_MODES:
            raise ValueError(f"LFD needs an oscillating mode, not {mode!r}")
        h = frame_harmonics(kin)
        row: dict[str, object] = {"mode": mode, "omega": kin.omega}
        for s in FRAME_SIGNALS:
            row[f"{s}_re"], row[f"{s}_im"] = h[s].real, h[s].imag
        sym = 1j * kin.omega if dt is None else bdf2_symbol(kin.omega, dt)
        row["s_re"], row["s_im"] = sym.real, sym.imag
        rows.append(row)
    return pd.DataFrame(rows, columns=list(LFD_FILE_COLUMNS) + ["s_re", "s_im"])


#: a mode whose frame amplitudes lie within this relative distance of the span of other modes'
#: is composed from their responses (round-off of the harmonic projections: ~3e-16)
COMPOSE_TOL = 1e-9


def composition(kinematics: Mapping[str, Kinematics]) -> dict[str, dict[str, complex]]:
    """The modes whose first-harmonic frame motion is a combination of earlier modes' at the same
    omega: {mode: {parent: coefficient}}. The LFD system is linear in the frame amplitudes, so such
    a mode's response is the same combination of its parents' responses and needs no linear solve
    of its own: the flap is the pitch plus the plunge that cancels its change of alpha, and
    flap = pitch - plunge exactly (to round-off, at every alpha0). Its cross-check is vacuous in
    the LFD (the closure of a linear system is zero), so nothing is lost."""
    vec = {m: np.array([frame_harmonics(k)[s] for s in FRAME_SIGNALS]) for m, k in kinematics.items()}
    basis: list[str] = []
    out: dict[str, dict[str, complex]] = {}
    for m, kin in kinematics.items():
        same = [b for b in basis if math.isclose(kinematics[b].omega, kin.omega, rel_tol=1e-12)]
        if same:
            A = np.stack([vec[b] for b in same], axis=1)
            c = np.linalg.lstsq(A, vec[m], rcond=None)[0]
            if np.linalg.norm(A @ c - vec[m]) <= COMPOSE_TOL * np.linalg.norm(vec[m]):
                out[m] = {b: complex(x) for b, x in zip(same, c) if abs(x) > COMPOSE_TOL}
                continue
        basis.append(m)
    return out


def composition_text(coeffs: Mapping[str, complex]) -> str:
    """'pitch - plunge' for {pitch: 1, plunge: -1} (record attribute lfd_composed_from)."""
    terms: list[str] = []
    for parent, c in coeffs.items():
        c = complex(c)
        real = abs(c.imag) <= COMPOSE_TOL * abs(c)
        neg = real and c.real < 0
        num = f"{abs(c.real):g}" if real else f"({c.real:g}{c.imag:+g}i)"
        term = parent if num == "1" else f"{num} {parent}"
        terms.append(("-" if neg else "") + term if not terms else ("- " if neg else "+ ") + term)
    return " ".join(terms)


def composed_result(parents: Mapping[str, Mapping], coeffs: Mapping[str, complex], mode: str) -> dict:
    """A row of lfd_result.csv for a composed mode from its parents' rows: the amplitudes combined,
    the steady state theirs; no GMRES iterations of its own; its linear residual estimated as the
    largest of its parents' (the combination's true residual is not evaluated)."""
    rows = [parents[p] for p in coeffs]
    first = rows[0]
    statuses = {str(r["status"]) for r in rows}
    row = {"mode": mode, "omega": first["omega"], "steady_status": first["steady_status"],
           "steady_iters": first["steady_iters"], "CA0": first["CA0"], "CN0": first["CN0"], "Cm0": first["Cm0"],
           "status": "skipped" if "skipped" in statuses else "solved" if statuses == {"solved"} else "not_solved",
           "gmres_iters": 0, "residual_evals": 0, "seconds": 0.0,
           "linear_residual": max(float(r["linear_residual"]) for r in rows)}
    for c in ("Cm", "CN", "CA"):
        z = sum(complex(coeffs[p]) * complex(parents[p][f"{c}_re"], parents[p][f"{c}_im"]) for p in coeffs)
        row[f"{c}_re"], row[f"{c}_im"] = z.real, z.imag
    return row


def derivatives(kin: Kinematics, reference_length: float, amplitudes: Mapping[str, complex],
                mean: Mapping[str, float]) -> dict[str, float]:
    """The fit's coefficients of the mode (fosc.fit.REGRESSORS names) from complex amplitudes.

    amplitudes: {"Cm": Cm_hat, "CN": CN_hat}; mean: {"Cm": Cm0, "CN": CN0, "CA": CA0} of the
    steady state about which the solver linearised."""
    _, cm_names, cn_names = REGRESSORS[kin.mode]
    hats = list(regressor_harmonics(kin, reference_length).values())
    X = np.array([[h.real for h in hats], [h.imag for h in hats]])
    out: dict[str, float] = {}
    for coeff, names in (("Cm", cm_names), ("CN", cn_names)):
        if coeff not in amplitudes:
            continue
        c = complex(amplitudes[coeff])
        a, b = np.linalg.solve(X, [c.real, c.imag])
        out[names[0]] = float(mean.get(coeff, math.nan))
        out[names[1]], out[names[2]] = float(a), float(b)
    if "CA" in mean:
        out["CA0"] = float(mean["CA"])
    return out


def read_result(path) -> pd.DataFrame:
    """The solver's lfd_result.csv (one row per mode), with complex columns Cm_hat, CN_hat, CA_hat."""
    df = pd.read_csv(path)
    for c in ("Cm", "CN", "CA"):
        df[f"{c}_hat"] = df[f"{c}_re"].to_numpy(float) + 1j * df[f"{c}_im"].to_numpy(float)
    return df


#: history-record datasets of an LFD case (one row; docs/lfd.md "Record")
RECORD_COLUMNS = ("time", "Cm", "CN", "CA", "Cm_hat_re", "Cm_hat_im", "CN_hat_re", "CN_hat_im",
                  "CA_hat_re", "CA_hat_im", "linear_residual", "gmres_iters", "residual_evals")
#: the fit type an LFD record's coefficients carry (fits.csv column fit_type)
FIT_TYPE = "lfd"


#: what the solver's LFD linearises, per flow model (record attribute lfd_linearises). With SA the
#: turbulence is frozen: nu_tilde stays at its steady value (the eddy viscosity still follows the
#: density and the molecular viscosity of the perturbed state); the SA equation itself is not
#: linearised (docs/lfd.md "Viscous flow").
LINEARISED = {
    "euler": "the Euler residual",
    "laminar": "the Navier-Stokes residual (no-slip walls moving with the body)",
    "sa": "the RANS mean-flow residual with nu_tilde frozen at the steady state (frozen turbulence)",
}
#: what the linearisation of a flow model leaves out, where it leaves something out (fosc separate
#: warns on every such record)
LEFT_OUT = {
    "sa": "the oscillating eddy viscosity (frozen turbulence: nu_tilde held at the steady state)",
}


def record(result_row: Mapping) -> tuple[pd.DataFrame, dict]:
    """The history-like record of one mode from a row of lfd_result.csv: (data, extra attrs).
    data has one row at time 0: the steady coefficients (Cm, CN, CA) and the complex amplitudes;
    the caller adds the case attributes (fosc.study.history_attrs) and writes it as a history."""
    r = result_row
    data = pd.DataFrame([{
        "time": 0.0, "Cm": r["Cm0"], "CN": r["CN0"], "CA": r["CA0"],
        "Cm_hat_re": r["Cm_re"], "Cm_hat_im": r["Cm_im"], "CN_hat_re": r["CN_re"], "CN_hat_im": r["CN_im"],
        "CA_hat_re": r["CA_re"], "CA_hat_im": r["CA_im"], "linear_residual": r["linear_residual"],
        "gmres_iters": r["gmres_iters"], "residual_evals": r["residual_evals"],
    }], columns=list(RECORD_COLUMNS))
    attrs = {"method": "lfd", "lfd_status": str(r["status"]), "steady_status": str(r["steady_status"]),
             "steady_iters": int(r["steady_iters"]), "lfd_seconds": float(r["seconds"])}
    return data, attrs


def record_derivatives(data: pd.DataFrame, attrs: Mapping) -> tuple[dict[str, float], list[str]]:
    """Coefficients (fosc.fit.REGRESSORS names) and warnings of an LFD record."""
    row = data.iloc[-1]
    kin = Kinematics.for_mode(str(attrs["mode"]), float(attrs["alpha0"]), float(attrs.get("amplitude", 0.0)),
                              float(attrs["omega"]), float(attrs["velocity"]))
    amps = {c: complex(row[f"{c}_hat_re"], row[f"{c}_hat_im"]) for c in ("Cm", "CN")}
    coeffs = derivatives(kin, float(attrs["reference_length"]), amps,
                         {"Cm": float(row["Cm"]), "CN": float(row["CN"]), "CA": float(row["CA"])})
    warnings = []
    case = attrs.get("case", "case")
    if attrs.get("lfd_status") != "solved":
        warnings.append(f"{case}: LFD linear solve {attrs.get('lfd_status')} (relative residual "
                        f"{float(row['linear_residual']):.2e}); raise lfd_max_iter")
    left_out = LEFT_OUT.get(str(attrs.get("flow_model", "euler")))
    if left_out:
        warnings.append(f"{case}: LFD leaves out {left_out}; compare with the time domain where it matters")
    if attrs.get("steady_status") not in ("converged", "settled"):
        warnings.append(f"{case}: LFD about a steady start that is {attrs.get('steady_status')} (not a steady state)")
    return coeffs, warnings
