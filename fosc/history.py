"""History files: one HDF5 file per case, `study/results/<case>.h5` (schema in docs/design.md).

Every write goes through fosc.io.replace_atomically: a reader sees either the old file or the new
one, never a half-written file; an exception while writing removes the temporary file and leaves
the old history untouched.
"""
from __future__ import annotations

import datetime as _dt
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pandas as pd

from fosc import __version__
from fosc.errors import BAD_INPUT, IO_FAILED, FoscError
from fosc.io import replace_atomically, temporary_names

#: units attribute of each known dataset; coefficients are non-dimensional ("1").
UNITS = {
    "time": "s",
    "step": "1",
    "theta": "rad",
    "alpha": "rad",
    "theta_dot": "rad/s",
    "alpha_dot": "rad/s",
    "q": "rad/s",
    "h": "m",
    "h_dot": "m/s",
    "Cm": "1",
    "CN": "1",
    "CA": "1",
    "CY": "1",
    "Cl": "1",
    "Cn": "1",
    "res_final": "1",
    "res_initial": "1",
    "inner_iters": "1",
    # LFD records (fosc.lfd.RECORD_COLUMNS); the C*_hat_* amplitudes are coefficients ("1")
    "linear_residual": "1",
    "gmres_iters": "1",
    "residual_evals": "1",
}

REQUIRED_COLUMNS = ("time", "Cm")
_CHUNK = 1024


@dataclass
class History:
    """A history as read from disk: one row per physical step (steady: per iteration)."""

    data: pd.DataFrame
    attrs: dict[str, Any]
    complete: bool
    path: Path | None = None

    @property
    def name(self) -> str:
        case = self.attrs.get("case")
        if case:
            return str(case)
        return self.path.stem if self.path is not None else "case"

    @property
    def mode(self) -> str:
        return str(self.attrs.get("mode", ""))

    @property
    def status(self) -> str:
        return str(self.attrs.get("status", "complete" if self.complete else "incomplete"))

    @property
    def spec(self) -> dict | None:
        """The case spec stored as JSON in the `case_spec` attribute (None if absent)."""
        raw = self.attrs.get("case_spec")
        if raw is None or raw == "":
            return None
        if isinstance(raw, dict):
            return raw
        try:
            return json.loads(raw)
        except (TypeError, ValueError):
            return None


def now_iso() -> str:
    """ISO 8601 UTC time stamp, seconds resolution (for `started` / `finished`)."""
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def seconds_between(started: str, finished: str) -> float:
    """Seconds from one now_iso() stamp to another (a case's `started` to its `finished`)."""
    t0, t1 = (_dt.datetime.fromisoformat(str(t).replace("Z", "+00:00")) for t in (started, finished))
    return (t1 - t0).total_seconds()


# --------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------
def _column_array(name: str, values) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise FoscError(
            f"history column {name!r} is not numeric ({exc})",
            "every history column must be a number per row (float64 datasets)",
            BAD_INPUT,
        ) from None
    return arr


def _attr_value(key: str, value: Any):
    """Convert an attribute to something h5py stores natively (None -> skipped)."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)):
        return np.bool_(value)
    if isinstance(value, (int, np.integer)):
        return np.int64(value)
    if isinstance(value, (float, np.floating)):
        return np.float64(value)
    if isinstance(value, str):
        return value
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (_dt.datetime, _dt.date)):
        return value.isoformat()
    if isinstance(value, dict):
        return json.dumps(value, sort_keys=True, default=str)
    if isinstance(value, (list, tuple, np.ndarray)):
        arr = np.asarray(value)
        if arr.dtype.kind in "biuf":
            return arr.astype(np.float64) if arr.dtype.kind == "f" else arr
        return json.dumps(list(value), default=str)
    # pydantic models and other objects: JSON if they know how, else their str()
    for meth in ("model_dump", "dict"):
        if hasattr(value, meth):
            try:
                return json.dumps(getattr(value, meth)(), sort_keys=True, default=str)
            except Exception:  # pragma: no cover - defensive
                pass
    return str(value)


def _write_dataset(h5: h5py.File, name: str, arr: np.ndarray) -> None:
    chunk = (max(1, min(_CHUNK, arr.size)),)
    ds = h5.create_dataset(name, data=arr, dtype="f8", chunks=chunk, maxshape=(None,))
    ds.attrs["units"] = UNITS.get(name, "1" if name.startswith("C") else "unknown")


def _write_file(tmp: Path, columns: dict[str, np.ndarray], attrs: dict[str, Any]) -> None:
    with h5py.File(tmp, "w", track_order=True) as h5:
        for key, value in attrs.items():
            v = _attr_value(key, value)
            if v is not None:
                h5.attrs[key] = v
        for name, arr in columns.items():
            _write_dataset(h5, name, arr)
        h5.flush()


def write_history(path, data: pd.DataFrame, attrs: dict, complete: bool, status: str) -> Path:
    """Write a whole history atomically (fosc.io.replace_atomically); returns the path.

    `data`: one column per dataset (numeric, converted to float64); `attrs`: root attributes
    (scalars, strings, dicts -> JSON strings, arrays); `complete` and `status` are stored as the
    `complete` (bool) and `status` attributes and override any given in `attrs`.
    """
    path = Path(path)
    if not isinstance(data, pd.DataFrame):
        data = pd.DataFrame(data)
    missing = [c for c in REQUIRED_COLUMNS if c not in data.columns]
    if missing:
        raise FoscError(
            f"history for {path.name} lacks column(s) {', '.join(missing)}",
            "a history needs at least time and Cm (see docs/design.md, 'History file')",
            BAD_INPUT,
        )
    columns = {str(c): _column_array(str(c), data[c].to_numpy()) for c in data.columns}
    full = dict(attrs or {})
    full.setdefault("case", path.name[:-3] if path.name.endswith(".h5") else path.stem)
    full.setdefault("fosc_version", __version__)
    full["complete"] = bool(complete)
    full["status"] = str(status)
    return replace_atomically(path, lambda tmp: _write_file(tmp, columns, full))


def append_rows(path, rows: pd.DataFrame, complete: bool | None = None, status: str | None = None) -> Path:
    """Append rows to an existing history (atomic: copy, extend the copy, replace).

    Columns must match the file's datasets (missing ones are filled with NaN, unknown ones are
    an error).  Optionally update the `complete` / `status` attributes in the same step.
    """
    path = Path(path)
    if not path.exists():
        raise FoscError(f"cannot append to {path}: the history file does not exist",
                        "write the history first with write_history", IO_FAILED)
    if not isinstance(rows, pd.DataFrame):
        rows = pd.DataFrame(rows)

    def writer(tmp: Path) -> None:
        shutil.copy2(path, tmp)
        with h5py.File(tmp, "r+") as h5:
            names = [k for k in h5.keys() if isinstance(h5[k], h5py.Dataset)]
            unknown = [str(c) for c in rows.columns if str(c) not in names]
            if unknown:
                raise FoscError(f"cannot append to {path.name}: unknown column(s) {', '.join(unknown)}",
                                f"the file has: {', '.join(names)}", BAD_INPUT)
            n_new = len(rows)
            for name in names:
                ds = h5[name]
                old = ds.shape[0]
                vals = (_column_array(name, rows[name].to_numpy()) if name in rows.columns
                        else np.full(n_new, np.nan))
                ds.resize((old + n_new,))
                ds[old:] = vals
            if complete is not None:
                h5.attrs["complete"] = np.bool_(complete)
            if status is not None:
                h5.attrs["status"] = str(status)
            h5.flush()

    return replace_atomically(path, writer)


# --------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------
def _py(value):
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "SO":
            return [v.decode() if isinstance(v, bytes) else v for v in value.tolist()]
        return value
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_history(path) -> History:
    """Read a history file; a missing, truncated or corrupt file raises FoscError."""
    path = Path(path)
    if not path.exists():
        hint = "run the case first (fosc run) or check the --study directory"
        tmp = temporary_names(path)
        if tmp:
            hint = (f"only {tmp[-1].name} exists: the write was interrupted; re-run the case "
                    "(it resumes from its checkpoint)")
        raise FoscError(f"history file {path} not found", hint, IO_FAILED)
    try:
        with h5py.File(path, "r") as h5:
            attrs = {k: _py(v) for k, v in h5.attrs.items()}
            columns = {}
            for name, obj in h5.items():
                if isinstance(obj, h5py.Dataset) and obj.ndim == 1:
                    columns[name] = np.asarray(obj[...], dtype=np.float64)
    except FoscError:
        raise
    except Exception as exc:  # h5py raises OSError / KeyError / RuntimeError on damaged files
        raise FoscError(
            f"history file {path} is truncated or corrupt (not a readable HDF5 file: {exc})",
            "delete it and re-run the case (fosc run), or re-import it (fosc import)",
            IO_FAILED,
        ) from None
    missing = [c for c in REQUIRED_COLUMNS if c not in columns]
    if missing:
        raise FoscError(
            f"history file {path} has no {', '.join(missing)} dataset(s): not a fosc history or damaged",
            "re-run the case (fosc run) or re-import it (fosc import)",
            IO_FAILED,
        )
    lengths = {k: v.size for k, v in columns.items()}
    if len(set(lengths.values())) > 1:
        raise FoscError(
            f"history file {path} is inconsistent: datasets have different lengths {lengths}",
            "the file was damaged; re-run the case (fosc run)",
            IO_FAILED,
        )
    complete = bool(attrs.get("complete", False))
    return History(data=pd.DataFrame(columns), attrs=attrs, complete=complete, path=path)


def force_parts(hist: History, columns=("CA", "CN", "Cm")) -> dict[str, float] | None:
    """The converged force and moment coefficients split into pressure and viscous parts:
    {"CA": total, "CA_visc": viscous, "CA_pressure": total - viscous, ...} from the last row of
    a steady history, or the mean over the last cycle of an oscillating one. None if the history
    has no viscous columns (an Euler result)."""
    data = hist.data
    if not all(f"{c}_visc" in data for c in columns):
        return None
    steps = int(hist.attrs.get("steps_per_cycle", 0) or 0)
    window = data.iloc[-steps:] if hist.mode != "steady" and 0 < steps <= len(data) else data.iloc[-1:]
    out: dict[str, float] = {}
    for c in columns:
        total, visc = float(window[c].mean()), float(window[f"{c}_visc"].mean())
        out.update({c: total, f"{c}_visc": visc, f"{c}_pressure": total - visc})
    return out
