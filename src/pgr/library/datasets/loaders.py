"""Loaders of the two real datasets, read as shipped (their folder is an argument, never copied).

* **Victoria Park** (ACFR, Guivant and Nebot 2001): ``aa3_dr.mat`` (time ms, speed m/s, steering
  rad), ``aa3_gpsx.mat`` (timeGps ms, Lo_m, La_m) and the tree detections extracted from the laser
  scans, ``detections/VictoriaParkSinSincronizar.mat`` (TLsr s, zt: per scan 3 x n of range m,
  bearing rad in 0..pi with pi/2 ahead, diameter m). Bearings are converted to pgr's convention
  (from the heading, counter-clockwise): ``bearing - pi/2``.
* **MRCLAM Dataset 6** (UTIAS, Leung et al. 2011): per robot ``Robot{K}_Odometry.dat`` (t, v,
  omega), ``Robot{K}_Measurement.dat`` (t, barcode, range, bearing), ``Robot{K}_Groundtruth.dat``
  (t, x, y, theta), plus ``Barcodes.dat`` and ``Landmark_Groundtruth.dat``. Barcodes map to subjects;
  subjects 1-5 are robots, 6-20 landmarks.

Every failure a user can cause (a missing, truncated or foreign file, a robot that does not exist)
is a :class:`DatasetError` naming the file (and the line) and what is wrong. Single bad records are
skipped and counted in ``skipped`` (which goes into ``summary.json``): non-finite values, non-positive
ranges, unknown barcodes, malformed lines, records whose time goes back or repeats a stamp, and
odometry faster than the vehicle can go (:data:`MAX_SPEED`). Too many of them (more than
:func:`tolerated`) mean a wrong or scrambled file: an error naming the first bad line. So does a text
file that ends inside a line (truncated) and an odometry gap longer than :data:`MAX_ODOMETRY_GAP`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pgr.library.errors import PgrError
from pgr.library.estimation.motion import VICTORIA_PARK_VEHICLE  # info.txt's vehicle, with the model that uses it

__all__ = [
    "DatasetError",
    "VictoriaPark",
    "MRCLAMRobot",
    "load_victoria_park",
    "load_mrclam",
    "mrclam_robots",
    "find_data_dir",
    "VICTORIA_PARK_VEHICLE",
]

#: odometry faster than this is impossible for the vehicle (m/s; rad/s for the turn rate), skipped and
#: counted: the Victoria Park utility vehicle (at most 6.6 m/s in the run), the MRCLAM robots (iRobot
#: Create, at most 0.09 m/s and 0.6 rad/s in Dataset 6)
MAX_SPEED = {"victoria-park": 30.0, "mrclam": 2.0, "mrclam_turn_rate": 10.0}
#: the longest gap between two odometry records (s): the runs have at most about 1 s
MAX_ODOMETRY_GAP = 60.0


def tolerated(bad: int, rows: int) -> bool:
    """Whether ``bad`` records of ``rows`` are a few bad readings (skipped and counted) rather than a
    wrong or scrambled file (an error): at most 10, or 1 % of the rows."""
    return bad <= max(10, 0.01 * rows)


def _in_time_order(t: np.ndarray, strict: bool) -> tuple[np.ndarray, int, int]:
    """(keep, backwards, repeated): the records whose time is after every earlier one (``strict``) or
    not before it, and how many go back in time and how many repeat the latest stamp."""
    prev = np.concatenate([[-np.inf], np.maximum.accumulate(t)[:-1]]) if t.size else t
    back = t < prev
    same = t == prev
    keep = ~back & ~same if strict else ~back
    return keep, int(back.sum()), int(same.sum())


def _check_order(path: Path, t: np.ndarray, back: int, line_of, what: str) -> None:
    """An error naming the first line where time goes back, when too many records do."""
    if tolerated(back, t.size):
        return
    prev = np.maximum.accumulate(t)
    i = int(np.flatnonzero(t[1:] < prev[:-1])[0]) + 1
    raise DatasetError(
        f"{path}: {line_of(i)}time goes back from {prev[i - 1]:.6g} to {t[i]:.6g} s, and {back} {what} in all go "
        "back in time: a scrambled or mixed file?"
    )


def _check_gaps(path: Path, t: np.ndarray, line_of) -> None:
    d = np.diff(t)
    if d.size and d.max() > MAX_ODOMETRY_GAP:
        i = int(np.argmax(d)) + 1
        raise DatasetError(
            f"{path}: {line_of(i)}the odometry jumps {d[i - 1]:.6g} s forward (from {t[i - 1]:.6g} to {t[i]:.6g} s), "
            f"more than {MAX_ODOMETRY_GAP:g} s: a record from another time?"
        )


class DatasetError(PgrError):
    """A dataset file is missing, unreadable or not in the expected format."""


def _loadmat(path: Path, needed: tuple[str, ...]) -> dict:
    if not path.is_file():
        raise DatasetError(f"{path}: file not found")
    from scipy.io import loadmat

    try:
        data = loadmat(str(path))
    except Exception as exc:  # scipy raises ValueError, TypeError, OSError... for bad files
        raise DatasetError(f"{path}: not a readable MAT file ({type(exc).__name__}: {exc})") from None
    missing = [k for k in needed if k not in data]
    if missing:
        have = sorted(k for k in data if not k.startswith("__"))
        raise DatasetError(f"{path}: missing variable(s) {', '.join(missing)} (found: {', '.join(have) or 'none'})")
    return data


def _vector(path: Path, data: dict, key: str) -> np.ndarray:
    v = np.asarray(data[key])
    if v.dtype == object or v.ndim > 2 or (v.ndim == 2 and min(v.shape) != 1):
        raise DatasetError(f"{path}: variable {key} has shape {v.shape}, expected a vector")
    return v.astype(float).reshape(-1)


@dataclass
class VictoriaPark:
    """The Victoria Park run, in seconds, metres and radians (bearings from the heading)."""

    odometry_time: np.ndarray  # (K,) s
    speed: np.ndarray  # (K,) m/s, at the rear-left wheel encoder
    steering: np.ndarray  # (K,) rad
    scan_time: np.ndarray  # (S,) s
    scans: list[np.ndarray]  # S arrays (n_k, 3): range m, bearing rad (from the heading), diameter m
    gps_time: np.ndarray  # (G,) s
    gps: np.ndarray  # (G, 2) m, east and north
    skipped: dict[str, int] = field(default_factory=dict)
    source: str = ""


def load_victoria_park(data_dir) -> VictoriaPark:
    """Read the Victoria Park folder as shipped (see the module docstring)."""
    root = Path(data_dir)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a directory (expected the Victoria Park folder)")
    p_dr = root / "aa3_dr.mat"
    p_gps = root / "aa3_gpsx.mat"
    p_det = root / "detections" / "VictoriaParkSinSincronizar.mat"
    dr = _loadmat(p_dr, ("time", "speed", "steering"))
    t = _vector(p_dr, dr, "time") / 1000.0
    speed = _vector(p_dr, dr, "speed")
    steer = _vector(p_dr, dr, "steering")
    if not (t.size == speed.size == steer.size) or t.size < 2:
        raise DatasetError(f"{p_dr}: time, speed and steering differ in length ({t.size}, {speed.size}, {steer.size})")
    skipped = {
        "odometry_nonfinite": 0,
        "odometry_impossible_speed": 0,
        "odometry_time_backwards": 0,
        "odometry_duplicate_stamps": 0,
        "gps_nonfinite": 0,
        "gps_time_backwards": 0,
        "detections_bad": 0,
        "scans_bad_time": 0,
        "scans_time_backwards": 0,
    }
    rec = np.arange(t.size)  # record numbers in the file, for the messages

    def record(what: str, idx: np.ndarray):
        return lambda i: f"{what} {int(idx[i]) + 1}: "

    ok = np.isfinite(t) & np.isfinite(speed) & np.isfinite(steer) & (np.abs(steer) < math.pi / 2)
    skipped["odometry_nonfinite"] = int((~ok).sum())
    fast = ok & (np.abs(speed) > MAX_SPEED["victoria-park"])
    skipped["odometry_impossible_speed"] = int(fast.sum())
    ok &= ~fast
    if not tolerated(int((~ok).sum()), t.size):
        raise DatasetError(f"{p_dr}: {int((~ok).sum())} of {t.size} odometry records are not finite or impossible")
    t, speed, steer, rec = t[ok], speed[ok], steer[ok], rec[ok]
    inc, back, same = _in_time_order(t, strict=True)
    _check_order(p_dr, t, back, record("record", rec), "records")
    skipped["odometry_time_backwards"], skipped["odometry_duplicate_stamps"] = back, same
    t, speed, steer, rec = t[inc], speed[inc], steer[inc], rec[inc]
    _check_gaps(p_dr, t, record("record", rec))

    gp = _loadmat(p_gps, ("timeGps", "Lo_m", "La_m"))
    gt = _vector(p_gps, gp, "timeGps") / 1000.0
    lo = _vector(p_gps, gp, "Lo_m")
    la = _vector(p_gps, gp, "La_m")
    if not (gt.size == lo.size == la.size):
        raise DatasetError(f"{p_gps}: timeGps, Lo_m and La_m differ in length")
    okg = np.isfinite(gt) & np.isfinite(lo) & np.isfinite(la)
    skipped["gps_nonfinite"] = int((~okg).sum())
    gps_t, gps, grec = gt[okg], np.column_stack([lo[okg], la[okg]]), np.flatnonzero(okg)
    fwd, back, _ = _in_time_order(gps_t, strict=True)
    _check_order(p_gps, gps_t, back, record("fix", grec), "fixes")
    skipped["gps_time_backwards"] = back
    gps_t, gps = gps_t[fwd], gps[fwd]

    det = _loadmat(p_det, ("TLsr", "zt"))
    ts = _vector(p_det, det, "TLsr")
    zt = np.asarray(det["zt"])
    if zt.dtype != object or zt.size != ts.size:
        raise DatasetError(f"{p_det}: zt must be a cell array with one entry per TLsr time ({ts.size}), got {zt.shape}")
    scans: list[np.ndarray] = []
    keep_t: list[float] = []
    fin = np.isfinite(ts)
    keep_f, back, _ = _in_time_order(ts[fin], strict=False)
    _check_order(p_det, ts[fin], back, record("scan", np.flatnonzero(fin)), "scans")
    fwd = np.zeros(ts.size, dtype=bool)
    fwd[np.flatnonzero(fin)[keep_f]] = True
    skipped["scans_time_backwards"] = back
    for k, cell in enumerate(zt.reshape(-1)):
        if not fin[k]:
            skipped["scans_bad_time"] += 1
            continue
        if not fwd[k]:
            continue
        a = np.asarray(cell, dtype=float)
        if a.size == 0:
            z = np.empty((0, 3))
        else:
            if a.ndim != 2 or a.shape[0] != 3:
                raise DatasetError(
                    f"{p_det}: scan {k + 1} has shape {a.shape}, expected 3 x n (range, bearing, diameter)"
                )
            z = a.T.copy()
            z[:, 1] -= math.pi / 2
            good = np.all(np.isfinite(z), axis=1) & (z[:, 0] > 0) & (z[:, 2] > 0) & (np.abs(z[:, 1]) <= math.pi)
            skipped["detections_bad"] += int((~good).sum())
            z = z[good]
        scans.append(z)
        keep_t.append(float(ts[k]))
    return VictoriaPark(t, speed, steer, np.asarray(keep_t), scans, gps_t, gps, skipped, str(root))


# ---------------------------------------------------------------------------------------- MRCLAM
@dataclass
class _Table:
    """The rows of numbers of a text file, with the line each came from and what was skipped."""

    path: Path
    rows: np.ndarray  # (n, ncols)
    lines: np.ndarray  # (n,) line numbers, from 1
    malformed: int
    nonfinite: int

    def line_of(self, i: int) -> str:
        return f"line {int(self.lines[i])}: "

    def take(self, keep: np.ndarray) -> None:
        self.rows, self.lines = self.rows[keep], self.lines[keep]


def _load_table(path: Path, ncols: int, what: str) -> _Table:
    if not path.is_file():
        raise DatasetError(f"{path}: file not found")
    rows: list[list[float]] = []
    lines: list[int] = []
    bad = 0
    last_ok, last_line, ends_inside = True, 0, False
    try:
        with open(path, encoding="ascii", errors="strict") as f:
            for no, line in enumerate(f, 1):
                ends_inside = not line.endswith("\n")
                s = line.strip()
                if not s or s.startswith("#"):
                    continue
                parts = s.split()
                try:
                    if len(parts) != ncols:
                        raise ValueError
                    rows.append([float(p) for p in parts])
                    lines.append(no)
                    last_ok = True
                except ValueError:
                    bad += 1
                    last_ok = False
                last_line = no
    except UnicodeDecodeError:
        raise DatasetError(f"{path}: not a text file (expected {what})") from None
    except OSError as exc:
        raise DatasetError(f"{path}: cannot be read ({exc.strerror})") from None
    if not rows:
        raise DatasetError(f"{path}: no rows of {ncols} numbers ({what})")
    if ends_inside and not last_ok:
        raise DatasetError(f"{path}: line {last_line}: the file ends inside a line: truncated? ({what})")
    if not tolerated(bad, len(rows)):
        raise DatasetError(f"{path}: {bad} lines are not {ncols} numbers ({what}): wrong file or format?")
    arr = np.asarray(rows)
    fin = np.all(np.isfinite(arr), axis=1)
    return _Table(path, arr[fin], np.asarray(lines)[fin], bad, int((~fin).sum()))


@dataclass
class MRCLAMRobot:
    """One robot of an MRCLAM run; times in seconds from the first odometry record."""

    robot: int
    t0: float  # absolute Unix time of the first odometry record
    odometry: np.ndarray  # (K, 3): t, v, omega
    measurements: np.ndarray  # (M, 4): t, subject, range, bearing (landmark subjects only)
    groundtruth: np.ndarray  # (G, 4): t, x, y, theta
    landmarks: dict[int, np.ndarray]  # subject -> (x, y)
    skipped: dict[str, int] = field(default_factory=dict)
    source: str = ""


def mrclam_robots(data_dir) -> list[int]:
    root = Path(data_dir)
    return sorted(int(p.name[5:-13]) for p in root.glob("Robot*_Odometry.dat") if p.name[5:-13].isdigit())


def load_mrclam(data_dir, robot: int) -> MRCLAMRobot:
    """Read robot ``robot`` of an MRCLAM dataset folder (see the module docstring)."""
    root = Path(data_dir)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a directory (expected an MRCLAM_Dataset folder)")
    have = mrclam_robots(root)
    if isinstance(robot, bool) or not isinstance(robot, int) or robot not in have:
        avail = ", ".join(map(str, have)) if have else "none (no Robot*_Odometry.dat here)"
        raise DatasetError(f"{root}: robot {robot!r} does not exist (robots: {avail})")
    bc = _load_table(root / "Barcodes.dat", 2, "subject, barcode").rows
    barcode_to_subject = {int(b): int(s) for s, b in bc}
    lg = _load_table(root / "Landmark_Groundtruth.dat", 5, "subject, x, y, x std, y std").rows
    landmarks = {int(r[0]): r[1:3].copy() for r in lg}
    tables = {
        "odometry": _load_table(root / f"Robot{robot}_Odometry.dat", 3, "time, forward velocity, angular velocity"),
        "measurements": _load_table(root / f"Robot{robot}_Measurement.dat", 4, "time, barcode, range, bearing"),
        "groundtruth": _load_table(root / f"Robot{robot}_Groundtruth.dat", 4, "time, x, y, orientation"),
    }
    skipped: dict[str, int] = {}
    for name, tab in tables.items():
        skipped[f"{name}_malformed_lines"] = tab.malformed
        skipped[f"{name}_nonfinite"] = tab.nonfinite
    o = tables["odometry"]
    fast = (np.abs(o.rows[:, 1]) > MAX_SPEED["mrclam"]) | (np.abs(o.rows[:, 2]) > MAX_SPEED["mrclam_turn_rate"])
    skipped["odometry_impossible_speed"] = int(fast.sum())
    if not tolerated(int(fast.sum()), len(fast)):
        i = int(np.flatnonzero(fast)[0])
        raise DatasetError(
            f"{o.path}: {o.line_of(i)}{int(fast.sum())} odometry records are faster than "
            f"{MAX_SPEED['mrclam']:g} m/s or {MAX_SPEED['mrclam_turn_rate']:g} rad/s: wrong units or file?"
        )
    o.take(~fast)
    for name, tab in tables.items():  # odometry: strictly increasing; several readings may share a stamp
        keep, back, same = _in_time_order(tab.rows[:, 0], strict=name == "odometry")
        _check_order(tab.path, tab.rows[:, 0], back, tab.line_of, "rows")
        skipped[f"{name}_time_backwards"] = back
        if name == "odometry":
            skipped["odometry_duplicate_stamps"] = same
        tab.take(keep)
    _check_gaps(o.path, o.rows[:, 0], o.line_of)
    odo, meas, gt = (tables[k].rows for k in ("odometry", "measurements", "groundtruth"))
    skipped.update({"measurements_of_robots": 0, "measurements_unknown_barcode": 0, "measurements_bad": 0})
    t0 = float(odo[0, 0])
    subj = np.array([barcode_to_subject.get(int(b), -1) for b in meas[:, 1]])
    skipped["measurements_unknown_barcode"] = int((subj < 0).sum())
    is_robot = (subj >= 1) & (subj <= 5)
    skipped["measurements_of_robots"] = int(is_robot.sum())
    good = (meas[:, 2] > 0) & (np.abs(meas[:, 3]) <= math.pi)
    keep = (subj > 5) & np.isin(subj, list(landmarks)) & good
    skipped["measurements_bad"] = int(((subj > 5) & ~good).sum())
    m = np.column_stack([meas[keep, 0] - t0, subj[keep], meas[keep, 2], meas[keep, 3]])
    odo = odo.copy()
    odo[:, 0] -= t0
    gt = gt.copy()
    gt[:, 0] -= t0
    return MRCLAMRobot(robot, t0, odo, m, gt, landmarks, skipped, str(root))


def find_data_dir(explicit=None) -> Path | None:
    """Where the real datasets are: ``explicit``, ``$PGR_DATA_DIR``, or ``../shared/data`` next to the
    working directory or to the source tree. ``None`` when none holds them."""
    import os

    cands = []
    if explicit:
        cands.append(Path(explicit))
    if os.environ.get("PGR_DATA_DIR"):
        cands.append(Path(os.environ["PGR_DATA_DIR"]))
    here = Path(__file__).resolve()
    cands += [Path.cwd() / "data", Path.cwd().parent / "shared" / "data", here.parents[4].parent / "shared" / "data"]
    for c in cands:
        if (c / "victoria_park").is_dir() or (c / "mrclam").is_dir():
            return c
    return None
