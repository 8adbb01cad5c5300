"""Writers for run outputs: ``summary.json``, ``trajectory.csv``, ``scans.npz`` (no plotting here)."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pgr.library.errors import PgrError
from pgr.library.simulation.result import SimulationResult

__all__ = [
    "write_summary",
    "write_trajectory_csv",
    "write_scans",
    "write_csv",
    "csv_cell",
    "ensure_out_dir",
    "json_ready",
]

#: a text cell starting with one of these is a formula to a spreadsheet (CSV injection)
_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def csv_cell(value: Any) -> str:
    """``value`` as a CSV cell: numbers as given (``str``), text that a spreadsheet would take for a
    formula (``=...``, ``+...``, ``-...``, ``@...``) prefixed with ``'`` so that it stays text."""
    s = value if isinstance(value, str) else str(value)
    if isinstance(value, str) and s.startswith(_FORMULA_START):
        try:
            float(s)
        except ValueError:
            return "'" + s
    return s


def write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    """A CSV file written with the :mod:`csv` module (quoting where a cell needs it), every cell
    through :func:`csv_cell`: the one writer of pgr's tables with text in them."""
    with open(path, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow([csv_cell(h) for h in header])
        for r in rows:
            w.writerow([csv_cell(v) for v in r])


def json_ready(obj: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats into JSON-safe values (None for NaN)."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, np.generic):
        return json_ready(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def ensure_out_dir(path: str | Path) -> Path:
    """Create the output folder (and parents); a clear error if that is impossible."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise PgrError(f"{p}: exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PgrError(f"{p}: cannot create the output folder ({exc.strerror or exc})") from None
    return p


def write_summary(path: str | Path, summary: dict) -> None:
    Path(path).write_text(json.dumps(json_ready(summary), indent=2) + "\n", encoding="utf-8")


def write_trajectory_csv(path: str | Path, result: SimulationResult) -> None:
    """``t,x,y,theta,u1,u2,u2_command,lyapunov``: one row per control sample, 17 significant digits."""
    import numpy as np

    cols = result.columns()
    data = np.column_stack([np.asarray(c, dtype=float) for c in cols.values()])
    with open(path, "w", encoding="utf-8", newline="") as fh:
        np.savetxt(fh, data, fmt="%.17g", delimiter=",", header=",".join(cols), comments="")


def write_scans(path: str | Path, estimate, laser) -> None:
    """The recorded laser scans of a closed-loop or mission run (``scans.npz``), with the laser's
    geometry in LaserScan terms (angle_min, angle_max, angle_increment, scan_time, range limits), and
    the filter's map as it changed (``map_t``, ``map_count``, ``map_xy``: the landmarks of every kept
    map stacked; :class:`pgr.library.simulation.estimators.ClosedLoopEstimate`)."""
    from pgr.library.estimation.laser import beam_angles

    ang = beam_angles(laser)
    np.savez_compressed(
        path,
        t=np.asarray(estimate.scan_t),
        ranges=np.asarray(estimate.scans, dtype=np.float32),
        angle_min=ang[0],
        angle_max=ang[-1],
        angle_increment=laser.step,
        scan_time=laser.scan_period,
        range_min=laser.range_min,
        range_max=laser.range_max,
        mount=np.asarray(laser.mount),
        map_t=np.asarray(getattr(estimate, "map_t", np.empty(0)), dtype=float),
        map_count=np.asarray(getattr(estimate, "map_count", np.empty(0)), dtype=np.int64),
        map_xy=np.asarray(getattr(estimate, "map_xy", np.empty((0, 2))), dtype=float).reshape(-1, 2),
    )
