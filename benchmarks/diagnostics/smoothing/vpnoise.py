"""Victoria Park, iSAM2: the final graph's residuals per factor type and component, and the path's shape.

    python benchmarks/diagnostics/smoothing/vpnoise.py OUT.json [SPEC ...]

SPEC (one run each; ``default``: the smoother's noise = the model's, as before 2026-12-17; ``vp``:
``VICTORIA_PARK_SMOOTHER``, what ``run_victoria_park`` runs, without its final batch pass; then items on top): comma-separated ``key=value`` items among
``range`` (m), ``bearing`` (deg): the smoother's range-bearing noise; ``speed`` (m/s per step),
``steer`` (deg per step), ``rw`` (m per sqrt(s), both axes), ``rwh`` (deg per sqrt(s)): the odometry
noise (the vehicle model's, as ``VictoriaParkConfig``); ``ox``, ``oy``, ``oh``: factors on the standard
deviations of the pose-to-pose factors' components (dx, dy, dtheta in the factor's frame:
``SmootherConfig.odometry_scale_*``); ``rs``, ``bs``: the same
for the range-bearing factors (``SmootherConfig.range_scale``, ``bearing_scale``; the association keeps
the readings' noise); ``H``, ``a``, ``b`` (m): the vehicle (``VICTORIA_PARK_VEHICLE``);
``range_offset`` (m), ``bearing_offset`` (deg): added to every reading (the readings' model);
``steer_offset`` (deg), ``steer_scale``: the logged steering angle replaced by ``scale * angle + offset``;
``k`` (the Cauchy width). Everything is the robot's own data; GPS is read only after the run, as the
metric does (rigid and affine fits, ``vp_reference.shape``).

For each run: the graph's cost per factor type (iSAM2's final estimate, the factors' own ``error``), the
whitened residuals per component (bearing, range; odometry dx, dy, dtheta divided by the square root of
the factor covariance's diagonal): median, robust scale (1.4826 MAD about the median) and RMS; the
odometry residual's mean along track (as a relative scale: sum e_x / sum distance), across track and in
heading by direction of travel (30 deg bins), speed and steering; the range residual against range and
bearing; the variance-component estimate (the sigmas that make the robust scatter 1).
"""

from __future__ import annotations

import json
import math
import os
import sys
import time

import numpy as np

from pgr.estimation import runs as RUNS
from pgr.estimation import smoothing as S
from pgr.estimation.datasets import load_victoria_park
from pgr.estimation.measurement import MeasurementNoise

sys.path.insert(0, os.path.dirname(__file__))
from vp_reference import shape  # noqa: E402

DATA = os.environ.get("PGR_DATA", "../shared/data")
CAPTURED: list = []
N_RED = (int(os.environ.get("VP_RED_ODO", "1000")), int(os.environ.get("VP_RED_RB", "2000")))  # samples
_finish = S.ISAM2Slam.finish


def _capture(self, t, iterate=True):
    _finish(self, t, iterate)
    CAPTURED.append(self)


S.ISAM2Slam.finish = _capture


def robust(x: np.ndarray) -> dict:
    x = np.asarray(x, dtype=float)
    med = float(np.median(x))
    return {
        "n": int(x.size),
        "median": round(med, 4),
        "scale_mad": round(float(1.4826 * np.median(np.abs(x - med))), 4),
        "rms": round(float(np.sqrt(np.mean(x**2))), 4),
        "mean": round(float(np.mean(x)), 4),
    }


def analyse(sm, d) -> dict:
    g = sm.gtsam
    graph = sm.isam.getFactorsUnsafe()
    est = sm.isam.calculateEstimate()
    node_t = np.asarray(sm.node_t)
    nodes, _ = sm.estimate()
    cost = {"range_bearing": 0.0, "odometry": 0.0, "prior": 0.0}
    n_of = {"range_bearing": 0, "odometry": 0, "prior": 0}
    rb, odo = [], []
    # per odometry factor: the vehicle's mean speed and steering over the interval
    ot = d.odometry_time
    cs = np.concatenate([[0.0], np.cumsum(d.speed[:-1] * np.diff(ot))])
    cst = np.concatenate([[0.0], np.cumsum(np.abs(d.steering[:-1]) * np.diff(ot))])
    for i in range(graph.size()):
        f = graph.at(i)
        if f is None:
            continue
        e = float(f.error(est))
        if isinstance(f, g.BearingRangeFactor2D):
            cost["range_bearing"] += e
            n_of["range_bearing"] += 1
            ue = np.asarray(f.unwhitenedError(est), dtype=float)  # (bearing, range): measured - predicted? see below
            sig = np.asarray(f.noiseModel().noise().sigmas(), dtype=float)
            k0, k1 = f.keys()
            node = int(g.Symbol(k0).index())
            m = f.measured()
            rb.append((node, ue[0], ue[1], sig[0], sig[1], m.range(), m.bearing().theta()))
        elif isinstance(f, g.BetweenFactorPose2):
            cost["odometry"] += e
            n_of["odometry"] += 1
            ue = np.asarray(f.unwhitenedError(est), dtype=float)
            C = np.asarray(f.noiseModel().covariance(), dtype=float)
            k0, _ = f.keys()
            node = int(g.Symbol(k0).index())
            m = f.measured()
            odo.append((node, *ue, *np.sqrt(np.diag(C)), m.x(), m.y(), m.theta(), float(ue @ np.linalg.solve(C, ue))))
        else:
            cost["prior"] += e
            n_of["prior"] += 1
    rb = np.array(rb)
    odo = np.array(odo)
    out: dict = {"cost": {k: round(v, 1) for k, v in cost.items()}, "factors": n_of}
    out["cost_total"] = round(sum(cost.values()), 1)
    wb, wr = rb[:, 1] / rb[:, 3], rb[:, 2] / rb[:, 4]
    out["bearing_whitened"] = robust(wb)
    out["range_whitened"] = robust(wr)
    out["bearing_m_rad"] = robust(rb[:, 1])
    out["range_m"] = robust(rb[:, 2])
    wx, wy, wh = odo[:, 1] / odo[:, 4], odo[:, 2] / odo[:, 5], odo[:, 3] / odo[:, 6]
    out["odo_dx_whitened"] = robust(wx)
    out["odo_dy_whitened"] = robust(wy)
    out["odo_dh_whitened"] = robust(wh)
    out["odo_mahalanobis_median_over_dof3_median"] = round(float(np.median(odo[:, 10]) / 2.366), 4)
    # the variance-component estimate: sigma_new = sigma * robust scale of the whitened residual
    out["vce_factor"] = {
        "bearing": out["bearing_whitened"]["scale_mad"],
        "range": out["range_whitened"]["scale_mad"],
        "odo_dx": out["odo_dx_whitened"]["scale_mad"],
        "odo_dy": out["odo_dy_whitened"]["scale_mad"],
        "odo_dh": out["odo_dh_whitened"]["scale_mad"],
    }
    # the redundancy numbers (the share of each component's variance left in its residual), on a seeded
    # sample of the factors, and the variance-component step corrected by them (Helmert / Foerstner)
    c = time.process_time()
    res = S.factor_residuals(graph, est)
    rs = np.random.default_rng(0)
    red = {}
    for kind, n in (("odometry", N_RED[0]), ("range_bearing", N_RED[1])):
        idx = res[kind].index
        pick = np.sort(rs.choice(idx.size, size=min(n, idx.size), replace=False))
        red[kind] = S.redundancy(sm.isam, graph, est, idx[pick]).mean(axis=0)
    out["redundancy"] = {k: [round(float(x), 4) for x in v] for k, v in red.items()}
    out["redundancy_cpu_s"] = round(time.process_time() - c, 1)
    sc_o = S.robust_scale(res["odometry"].whitened, red["odometry"])
    sc_r = S.robust_scale(res["range_bearing"].whitened, red["range_bearing"])
    out["vce_factor_redundancy"] = {
        "range": round(float(sc_r[0]), 4),
        "bearing": round(float(sc_r[1]), 4),
        "odo_dx": round(float(sc_o[0]), 4),
        "odo_dy": round(float(sc_o[1]), 4),
        "odo_dh": round(float(sc_o[2]), 4),
    }
    # systematic odometry residuals. GTSAM's error is Local(measured, between(xi, xj)): e_x > 0 means the
    # estimate moved farther ahead than the odometry says
    ni = odo[:, 0].astype(int)
    t0, t1 = node_t[ni], node_t[ni + 1]
    dist = odo[:, 7]
    speed = (np.interp(t1, ot, cs) - np.interp(t0, ot, cs)) / np.maximum(t1 - t0, 1e-9)
    steer = (np.interp(t1, ot, cst) - np.interp(t0, ot, cst)) / np.maximum(t1 - t0, 1e-9)
    head = np.degrees(nodes[ni, 2]) % 360.0
    moving = np.abs(dist) > 0.05

    def split(mask_of: dict) -> dict:
        res = {}
        for name, mk in mask_of.items():
            mk = mk & moving
            if mk.sum() < 20:
                continue
            res[name] = {
                "n": int(mk.sum()),
                "along_scale_pct": round(float(100 * odo[mk, 1].sum() / odo[mk, 7].sum()), 3),
                "across_per_m_pct": round(float(100 * odo[mk, 2].sum() / np.abs(odo[mk, 7]).sum()), 3),
                "heading_mdeg_per_m": round(float(1000 * np.degrees(odo[mk, 3].sum()) / np.abs(odo[mk, 7]).sum()), 3),
                "dx_w_mean": round(float(wx[mk].mean()), 3),
                "dy_w_mean": round(float(wy[mk].mean()), 3),
                "dh_w_mean": round(float(wh[mk].mean()), 3),
            }
        return res

    out["odo_by_heading"] = split({f"{b}-{b + 30}": (head >= b) & (head < b + 30) for b in range(0, 360, 30)})
    out["odo_by_speed"] = split(
        {f"{a}-{b}": (np.abs(speed) >= a) & (np.abs(speed) < b) for a, b in [(0, 1), (1, 2), (2, 3), (3, 4), (4, 9)]}
    )
    sd = np.degrees(steer)
    out["odo_by_abs_steer_deg"] = split(
        {f"{a}-{b}": (sd >= a) & (sd < b) for a, b in [(0, 2), (2, 5), (5, 10), (10, 20), (20, 90)]}
    )
    out["odo_all_moving"] = split({"all": np.ones(len(odo), bool)})
    # the range residual against range and bearing (GTSAM's error: predicted - measured)
    rng, brg = rb[:, 5], np.degrees(rb[:, 6])
    inl = np.abs(wr) < 3 * max(out["range_whitened"]["scale_mad"], 1e-6)
    inb = np.abs(wb) < 3 * max(out["bearing_whitened"]["scale_mad"], 1e-6)

    def rbin(x, edges, v, mk):
        return {
            f"{a}-{b}": (round(float(np.median(v[mk & (x >= a) & (x < b)])), 4), int((mk & (x >= a) & (x < b)).sum()))
            for a, b in zip(edges[:-1], edges[1:])
            if (mk & (x >= a) & (x < b)).sum() > 20
        }

    out["range_resid_by_range_m"] = rbin(rng, [0, 5, 10, 15, 20, 25, 31], rb[:, 2], inl)
    out["range_resid_by_bearing_deg"] = rbin(brg, [-90, -60, -30, 0, 30, 60, 90, 180], rb[:, 2], inl)
    out["bearing_resid_deg_by_bearing_deg"] = rbin(brg, [-90, -60, -30, 0, 30, 60, 90, 180], np.degrees(rb[:, 1]), inb)
    out["bearing_resid_deg_by_range_m"] = rbin(rng, [0, 5, 10, 15, 20, 25, 31], np.degrees(rb[:, 1]), inb)
    # the map's metric against the laser's, by the reading's direction in the map (mod 180 deg): a map
    # stretched by s along a direction makes the readings along it predicted s * r too long there
    world = (np.degrees(nodes[rb[:, 0].astype(int), 2] + rb[:, 6])) % 180.0
    far = inl & (rng > 8.0)
    out["range_rel_resid_pct_by_map_direction_deg"] = {
        f"{b}-{b + 15}": (
            round(
                float(
                    100
                    * np.sum(rb[far & (world >= b) & (world < b + 15), 2] * rng[far & (world >= b) & (world < b + 15)])
                    / np.sum(rng[far & (world >= b) & (world < b + 15)] ** 2)
                ),
                3,
            ),
            int((far & (world >= b) & (world < b + 15)).sum()),
        )
        for b in range(0, 180, 15)
    }
    # the same fit as an anisotropic scale: residual / r = s_xx c^2 + 2 s_xy c s + s_yy s^2 (+ offset / r)
    cw, sw = np.cos(np.radians(world[far])), np.sin(np.radians(world[far]))
    A = np.column_stack([cw**2, 2 * cw * sw, sw**2, 1.0 / rng[far]])
    sol = np.linalg.lstsq(A * rng[far, None], rb[far, 2], rcond=None)[0]
    ev, evec = np.linalg.eigh(np.array([[sol[0], sol[1]], [sol[1], sol[2]]]))
    out["range_map_strain_pct"] = {
        "eigenvalues_pct": [round(100 * float(v), 3) for v in ev],
        "axis_of_largest_deg": round(float(np.degrees(np.arctan2(evec[1, 1], evec[0, 1])) % 180.0), 1),
        "offset_m": round(float(sol[3]), 4),
    }
    # range scale: least squares of the inlier range residual on the range
    A = np.column_stack([np.ones(inl.sum()), rng[inl]])
    out["range_resid_fit_offset_scale"] = [round(float(v), 5) for v in np.linalg.lstsq(A, rb[inl, 2], rcond=None)[0]]
    return out


def strained(sm, r, scale: float = 1.0) -> dict:
    """The graph's cost with the smoothed map and path given the GPS's shape: every node and landmark moved
    by the strain part (V S V^T, the rotation left out) of the best affine map of the path onto the GPS,
    ``scale`` of it, about the path's centroid; each heading turned as the strain turns its direction."""
    from pgr.estimation.runs import interp_xy

    g = sm.gtsam
    P = interp_xy(r.t, r.poses, r.reference_t)
    X = np.column_stack([P, np.ones(len(P))])
    coef, *_ = np.linalg.lstsq(X, r.reference, rcond=None)
    U, sv, Vt = np.linalg.svd(coef[:2].T)
    Sx = Vt.T @ np.diag(1.0 + scale * (sv - 1.0)) @ Vt  # the strain in the path's frame
    c0 = P.mean(axis=0)
    graph = sm.isam.getFactorsUnsafe()
    est = sm.isam.calculateEstimate()
    new = g.Values()
    for i in range(sm.n_nodes):
        q = est.atPose2(sm._X(i))
        xy = Sx @ (np.array([q.x(), q.y()]) - c0) + c0
        h = Sx @ np.array([math.cos(q.theta()), math.sin(q.theta())])
        new.insert(sm._X(i), g.Pose2(float(xy[0]), float(xy[1]), math.atan2(h[1], h[0])))
    for j in range(sm.n_landmarks):
        xy = Sx @ (np.asarray(est.atPoint2(sm._L(j)), dtype=float) - c0) + c0
        new.insert(sm._L(j), g.Point2(*xy))
    cost = {"range_bearing": 0.0, "odometry": 0.0}
    for i in range(graph.size()):
        f = graph.at(i)
        if isinstance(f, g.BearingRangeFactor2D):
            cost["range_bearing"] += float(f.error(new))
        elif isinstance(f, g.BetweenFactorPose2):
            cost["odometry"] += float(f.error(new))
    return {
        "scale": scale,
        "singular_values": [round(float(v), 4) for v in sv],
        **{k: round(v, 1) for k, v in cost.items()},
    }


def run(d, spec: str) -> dict:
    kw = {}
    for item in spec.split(","):
        if item and item not in ("default", "vp"):
            k_, v_ = item.split("=")
            kw[k_] = float(v_)
    base = RUNS.VictoriaParkConfig()
    noise = base.noise
    cfg_kw = {}
    if "range" in kw or "bearing" in kw:
        noise = MeasurementNoise(
            range_std=kw.get("range", noise.range_std),
            bearing_std=math.radians(kw.get("bearing", math.degrees(noise.bearing_std))),
            signature_std=noise.signature_std,
        )
        cfg_kw["noise"] = noise
    if "speed" in kw:
        cfg_kw["speed_std"] = kw["speed"]
    if "steer" in kw:
        cfg_kw["steer_std"] = math.radians(kw["steer"])
    if "rw" in kw or "rwh" in kw:
        rw = kw.get("rw", base.pose_rate_std[0])
        cfg_kw["pose_rate_std"] = (rw, rw, math.radians(kw.get("rwh", math.degrees(base.pose_rate_std[2]))))
    cfg = RUNS.VictoriaParkConfig(**cfg_kw)
    # "vp": run_victoria_park's own smoother settings (VICTORIA_PARK_SMOOTHER), the items on top
    sm_kw = dict(RUNS.VICTORIA_PARK_SMOOTHER) if "vp" in spec.split(",") else {"update_every": 20}
    # iSAM2's own estimate throughout (residuals, costs, headings, the path): without the final batch pass,
    # as the figures of BENCHMARKS.md were measured; vpbatch.py measures that pass
    sm_kw["final_batch"] = False
    for k_, name in (
        ("ox", "odometry_scale_x"),
        ("oy", "odometry_scale_y"),
        ("oh", "odometry_scale_heading"),
        ("rs", "range_scale"),
        ("bs", "bearing_scale"),
    ):
        if k_ in kw:
            sm_kw[name] = kw[k_]
    if "k" in kw:
        sm_kw["robust_k"] = kw["k"]
    veh0 = dict(RUNS.VICTORIA_PARK_VEHICLE)
    veh = dict(veh0)
    for k_, name in (("H", "encoder_offset"), ("a", "a"), ("b", "b")):
        if k_ in kw:
            veh[name] = kw[k_]
    RUNS.VICTORIA_PARK_VEHICLE = veh
    data = d
    from dataclasses import replace

    if "steer_offset" in kw or "steer_scale" in kw:
        data = replace(
            data, steering=d.steering * kw.get("steer_scale", 1.0) + math.radians(kw.get("steer_offset", 0.0))
        )
    if "range_offset" in kw or "bearing_offset" in kw:
        ro, bo = kw.get("range_offset", 0.0), math.radians(kw.get("bearing_offset", 0.0))
        scans = []
        for z in d.scans:
            z = np.array(z, dtype=float, copy=True)
            if len(z):
                z[:, 0] += ro
                z[:, 1] += bo
            scans.append(z)
        data = replace(data, scans=scans)
    CAPTURED.clear()
    w, c = time.perf_counter(), time.process_time()
    r = RUNS.run_victoria_park(data, cfg, backend="isam2", smoother=S.SmootherConfig(**sm_kw))
    wall, cpu = time.perf_counter() - w, time.process_time() - c
    RUNS.VICTORIA_PARK_VEHICLE = veh0
    out = {"spec": spec, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1)}
    out["position_rmse_m"] = round(r.metrics["position_rmse_m"], 4)
    out["position_rmse_online_m"] = round(r.metrics.get("position_rmse_online_m", float("nan")), 4)
    out["shape"] = shape(r.t, r.poses, r.reference_t, r.reference)
    # diagnosis only: the same estimate, another point of the vehicle (the rear-axle midpoint, the laser
    # being a, b ahead and to the left of it): where the GPS antenna is is not recorded
    ph = r.poses[:, 2]
    rear = r.poses.copy()
    rear[:, 0] -= veh["a"] * np.cos(ph) - veh["b"] * np.sin(ph)
    rear[:, 1] -= veh["a"] * np.sin(ph) + veh["b"] * np.cos(ph)
    out["shape_rear_axle"] = shape(r.t, rear, r.reference_t, r.reference)
    out["landmarks"] = int(len(r.landmarks))
    out.update(analyse(CAPTURED[-1], d))
    out["cost_strained_to_gps"] = [strained(CAPTURED[-1], r, k) for k in (0.0, 0.25, 0.5, 1.0)]
    return out


def main() -> None:
    path = sys.argv[1]
    specs = sys.argv[2:] or ["default"]
    d = load_victoria_park(os.path.join(DATA, "victoria_park"))
    allres = json.load(open(path)) if os.path.exists(path) else []
    for spec in specs:
        o = run(d, spec)
        allres.append(o)
        json.dump(allres, open(path, "w"), indent=1)
        s = o["shape"]
        print(
            f"{spec}: rigid {o['position_rmse_m']:.3f} affine {s['affine_m']:.3f} sv {s['singular_values']} "
            f"axis {s['stretch_axis_deg']} online {o['position_rmse_online_m']:.3f} cost {o['cost']} "
            f"vce {o['vce_factor']} vce/r {o['vce_factor_redundancy']} r {o['redundancy']} wall {o['wall_s']} cpu {o['cpu_s']} rear-axle rigid "
            f"{o['shape_rear_axle']['rigid_m']:.3f} sv {o['shape_rear_axle']['singular_values']}",
            flush=True,
        )


if __name__ == "__main__":
    main()
