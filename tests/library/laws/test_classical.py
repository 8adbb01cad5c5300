"""The classical laws beside PGR-O and the Reeds-Shepp yardstick (pgr.library.laws.classical).

Reeds-Shepp: OMPL's length and our own solver agree on random starts (stated tolerance 1e-9 m;
measured 5e-15 m); both match closed forms (a straight line, arcs of up to a quarter turn), both have
the symmetries of the problem, both are no longer than any random feasible path to the goal (the
optimality side, independent of both), and our path ends at the goal (the achievability side).
The batch simulator: no car run is shorter than the Reeds-Shepp path from its start to where it ended.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from pgr.library.errors import ParameterError, PgrError
from pgr.library.geometry.reeds_shepp import (
    LEFT,
    RIGHT,
    STRAIGHT,
    reeds_shepp_length,
    reeds_shepp_path,
    reeds_shepp_words,
)
from pgr.library.laws.classical import (
    GracefulGains,
    PolarGains,
    PursuitParams,
    graceful_curvature,
    graceful_law,
    path_pose,
    plan_paths,
    polar_law,
)
from pgr.library.models import Unicycle, arc_step
from pgr.library.simulation.law_batch import OUTCOME_CODES, simulate_law_batch
from support import CAR, random_starts

CONTROLLERS = ("polar", "graceful", "pursuit")

R = CAR.min_turning_radius
TOL = 1e-9
needs_ompl = pytest.mark.skipif(
    __import__("importlib").util.find_spec("ompl") is None, reason="OMPL not installed (pip install pgr[compare])"
)
BACKENDS = [pytest.param("ompl", marks=needs_ompl), "pgr"]


def _starts(n, seed, span=5.0):
    return random_starts(n, seed, span)


def _in_frame(p, frame):
    """Pose(s) p (N, 3) expressed in the frame of the pose ``frame`` (N, 3)."""
    dx, dy = p[:, 0] - frame[:, 0], p[:, 1] - frame[:, 1]
    c, s = np.cos(frame[:, 2]), np.sin(frame[:, 2])
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, p[:, 2] - frame[:, 2]])


# -- Reeds-Shepp -----------------------------------------------------------------------------------


@needs_ompl
@pytest.mark.parametrize("span,seed", [(5.0, 0), (1.0, 1), (0.3, 2)])
def test_ompl_and_our_solver_agree(span, seed):
    """Far starts (CSC words) and near ones (CCC, CCCC, CCSC, CCSCC words) alike."""
    st = _starts(3000, seed, span)
    a = reeds_shepp_length(st, R)
    b = reeds_shepp_length(st, R, backend="pgr")
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    assert np.max(np.abs(a - b)) < TOL


@pytest.mark.parametrize("backend", BACKENDS)
def test_closed_forms(backend):
    # straight lines, forward and backward
    d = np.array([0.0, 0.3, 1.0, 4.0])
    st = np.vstack([np.column_stack([-d, 0 * d, 0 * d]), np.column_stack([d, 0 * d, 0 * d])])
    assert np.allclose(reeds_shepp_length(st, R, backend=backend), np.concatenate([d, d]), atol=TOL)
    # arcs of radius R ending at the goal, of angle a <= pi/2: left/right, forward/backward
    rows, want = [], []
    for a in (0.1, 0.7, math.pi / 2):
        for turn in (1.0, -1.0):  # left (centre (0, R)) or right (centre (0, -R))
            for gear in (1.0, -1.0):
                # reached by driving gear * a * R on the circle: start = goal moved back along it
                th = -turn * gear * a
                rows.append((turn * R * math.sin(th), turn * R * (1 - math.cos(th)), th))
                want.append(R * a)
    got = reeds_shepp_length(np.array(rows), R, backend=backend)
    assert np.allclose(got, want, atol=TOL)
    # the quarter circle in words: from (-R, R, -pi/2) one left arc forward, R pi/2
    letters, lengths = reeds_shepp_words(np.array([[-R, R, -math.pi / 2]]), R)
    used = lengths[0] != 0.0
    assert letters[0][used].tolist() == [LEFT] and lengths[0][used] == pytest.approx([R * math.pi / 2])


@pytest.mark.parametrize("backend", BACKENDS)
def test_symmetries(backend):
    """d(q, 0) is invariant under the reflection (x, -y, -theta), the time flip (-x, y, -theta) and the
    exchange of start and goal (d(q, 0) = d(0, q): a path driven in reverse)."""
    st = _starts(1500, 3, 2.0)
    x, y, th = st.T
    d = reeds_shepp_length(st, R, backend=backend)
    refl = np.column_stack([x, -y, -th])
    flip = np.column_stack([-x, y, -th])
    c, s = np.cos(th), np.sin(th)
    inverse = np.column_stack([-(c * x + s * y), s * x - c * y, -th])
    for q in (refl, flip, inverse):
        assert np.max(np.abs(reeds_shepp_length(q, R, backend=backend) - d)) < 1e-9


@pytest.mark.parametrize("backend", BACKENDS)
def test_no_random_path_is_shorter(backend):
    """Random words of 1-5 pieces (arcs of radius R, lines, either gear), driven from the goal and
    read in reverse, end at the goal from their far end: the Reeds-Shepp length from there is never
    longer. Independent of both solvers; short random words are often optimal, so equality is common."""
    rng = np.random.default_rng(4)
    n = 4000
    x, y, th = np.zeros(n), np.zeros(n), np.zeros(n)
    total = np.zeros(n)
    pieces = rng.integers(1, 6, n)
    for j in range(5):
        live = j < pieces
        letter = rng.integers(-1, 2, n)
        ln = rng.uniform(-1.5, 1.5, n) * R * live
        x, y, th = arc_step(x, y, th, ln, letter * ln / R, 1.0)
        total += np.abs(ln)
    d = reeds_shepp_length(np.column_stack([x, y, th]), R, backend=backend)
    assert np.all(d <= total + 1e-9)
    assert np.mean(d > total - 1e-9) > 0.2  # the test has teeth: many random words are shortest


def test_our_path_is_a_car_path_to_the_goal():
    for i, st in enumerate(_starts(40, 5, 3.0)):
        p = reeds_shepp_path(st, R, step=0.01)
        assert np.abs(p.poses[-1, :2]).max() < TOL and abs(math.remainder(p.poses[-1, 2], 2 * math.pi)) < TOL
        assert np.allclose(p.poses[0], st)
        assert p.length == pytest.approx(reeds_shepp_length(st[None, :], R, backend="pgr")[0], abs=TOL)
        assert set(p.letters) <= {LEFT, STRAIGHT, RIGHT} and len(p.lengths) <= 5 and p.cusps <= 2
        # samples: spacing <= step, the gear of each sample is the sign of the motion to the next,
        # and the heading changes by at most ds / R (curvature <= 1/R)
        d = np.diff(p.poses, axis=0)
        ds = np.hypot(d[:, 0], d[:, 1])
        assert ds.max() <= 0.01 + 1e-12
        along = d[:, 0] * np.cos(p.poses[:-1, 2]) + d[:, 1] * np.sin(p.poses[:-1, 2])
        moving = ds > 1e-9
        assert np.all(np.sign(along[moving]) == p.direction[:-1][moving])
        assert np.all(np.abs(d[:, 2]) <= np.diff(p.s) / R + 1e-9)
        assert np.allclose(np.diff(p.s), np.abs(np.diff(p.s)))  # s never decreases
        if i == 0:
            assert p.s[-1] == pytest.approx(p.length)


def test_padded_paths_match_the_sampled_path():
    st = _starts(5, 6, 3.0)
    paths = plan_paths(st, R)
    for i, s0 in enumerate(st):
        p = reeds_shepp_path(s0, R, step=0.05)
        rows = np.full(len(p.s), i)
        x, y, th, gear = path_pose(paths.take(rows), p.s)
        assert np.allclose(np.column_stack([x, y, th]), p.poses, atol=1e-9)


def test_reeds_shepp_bad_input(monkeypatch):
    with pytest.raises(PgrError, match="shape"):
        reeds_shepp_length(np.zeros((3, 2)), R)
    with pytest.raises(PgrError, match="finite"):
        reeds_shepp_length(np.array([[0.0, np.nan, 0.0]]), R)
    with pytest.raises(ParameterError):
        reeds_shepp_length(np.zeros((1, 3)), 0.0)
    with pytest.raises(PgrError, match="backend"):
        reeds_shepp_length(np.zeros((1, 3)), R, backend="scipy")
    monkeypatch.setitem(sys.modules, "ompl", None)  # import ompl now raises ImportError
    with pytest.raises(PgrError) as e:
        reeds_shepp_length(np.zeros((1, 3)), R)
    assert "pip install" in str(e.value) and "\n" not in str(e.value)
    assert reeds_shepp_length(np.array([[-1.0, 0.0, 0.0]]), R, backend="pgr")[0] == pytest.approx(1.0)


# -- the laws ------------------------------------------------------------------------------------

LAWS = [("polar", polar_law, PolarGains()), ("graceful", graceful_law, GracefulGains())]


@pytest.mark.parametrize("name,law,gains", LAWS)
def test_laws_are_finite_saturated_and_vectorised(name, law, gains):
    st = np.vstack([_starts(500, 7, 5.0), [[0.0, 0.0, 0.0], [0.0, 0.0, 2.0], [1e-12, 0.0, 0.0], [-3.0, 0.0, 0.0]]])
    x, y, th = st.T
    for model in (CAR, Unicycle()):
        u1, u2 = law(model, x, y, th, gains)
        assert np.all(np.isfinite(u1)) and np.all(np.isfinite(u2))
        assert np.all(np.abs(u1) <= gains.max_speed + 1e-12)
        if model is CAR:
            assert np.all(np.abs(u2) <= CAR.max_steer + 1e-12)
        # one robot as floats gives the same numbers as its row of the batch
        for i in (0, 17, 500, 503):
            a, b = law(model, float(x[i]), float(y[i]), float(th[i]), gains)
            assert a == pytest.approx(u1[i], abs=1e-15) and b == pytest.approx(u2[i], abs=1e-15)
    # at the goal: no motion; straight ahead of the goal: straight in
    u1, u2 = law(CAR, 0.0, 0.0, 0.0, gains)
    assert u1 == 0.0 and u2 == 0.0
    u1, u2 = law(CAR, -2.0, 0.0, 0.0, gains)
    assert u1 > 0.0 and u2 == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("name,law,gains", LAWS)
def test_gear_choice_and_hysteresis(name, law, gains):
    import dataclasses

    # the goal straight behind: straight back, unless backward motion is off
    u1, u2 = law(CAR, 2.0, 0.0, 0.0, gains)
    assert u1 < 0.0 and u2 == pytest.approx(0.0, abs=1e-12)
    u1, _ = law(CAR, 2.0, 0.0, 0.0, dataclasses.replace(gains, backward=False))
    assert u1 > 0.0
    # the goal a little behind the robot's side (bearing pi/2 + 0.1): a fresh decision reverses,
    # a robot driving forward keeps its gear within the hysteresis (0.3), one driving backward too
    b = math.pi / 2 + 0.1
    x, y = -math.cos(b), -math.sin(b)  # the goal is at bearing b from heading 0
    assert law(CAR, x, y, 0.0, gains, 0.0)[0] < 0.0
    assert law(CAR, x, y, 0.0, gains, 1.0)[0] > 0.0
    assert law(CAR, x, y, 0.0, gains, -1.0)[0] < 0.0
    assert law(CAR, x, y, 0.0, dataclasses.replace(gains, gear_hysteresis=0.0), 1.0)[0] < 0.0


def test_graceful_curvature():
    k1, k2 = 2.0, 1.5
    # on the slow manifold delta = atan(-k1 phi) only the feedback term is left
    r, phi = 2.0, 0.4
    d = math.atan(-k1 * phi)
    want = -(1.0 + k1 / (1.0 + (k1 * phi) ** 2)) * math.sin(d) / r
    assert graceful_curvature(r, phi, d, k1, k2) == pytest.approx(want, rel=1e-14)
    # heading left of the line of sight (delta > 0) with the goal aligned: turn right; and 0 at r = 0
    assert graceful_curvature(1.0, 0.0, 0.3, k1, k2) < 0.0 < graceful_curvature(1.0, 0.0, -0.3, k1, k2)
    assert graceful_curvature(0.0, 0.5, 0.5, k1, k2) == 0.0
    # the curvature is 1/r times a function of the angles
    assert graceful_curvature(0.5, phi, 0.2, k1, k2) == pytest.approx(4 * graceful_curvature(2.0, phi, 0.2, k1, k2))


def test_parameters_are_validated():
    with pytest.raises(ParameterError, match="k_rho"):
        PolarGains(k_rho=-1.0)
    with pytest.raises(ParameterError, match="lambda"):
        GracefulGains(lambda_=0.0)
    with pytest.raises(ParameterError, match="lookahead"):
        PursuitParams(lookahead=0.0)
    with pytest.raises(ParameterError, match="backward"):
        PolarGains(backward=1)
    with pytest.raises(ParameterError, match="max_replans"):
        PursuitParams(max_replans=1.5)


# -- the batch simulator --------------------------------------------------------------------------


def _run(name, model, starts, duration=60.0, **kw):
    """The law's batch: its arrays by name (the result's ``arrays()``)."""
    return simulate_law_batch(name, model, starts, duration=duration, control_period=0.05, seed=0, **kw).arrays()


@pytest.mark.parametrize("name", CONTROLLERS)
def test_no_car_run_is_shorter_than_reeds_shepp(name):
    """The car's trajectory has curvature <= 1/R, so it is never shorter than the Reeds-Shepp path
    from its start to where it ended, whatever the outcome (the yardstick bounds the simulator)."""
    st = _starts(24, 8, 4.0)
    r = _run(name, CAR, st)
    end = r["final_pose"]
    d = reeds_shepp_length(_in_frame(st, end), R, backend="pgr")
    assert np.all(r["path_length"] >= d - 1e-9)
    assert np.all(r["peak_steer"] <= CAR.max_steer + 1e-12)
    assert np.all(r["time"] <= 60.0 + 1e-9) and set(np.unique(r["outcome"])) <= set(OUTCOME_CODES)
    conv = r["outcome"] == 1
    assert np.all(r["final_position_error"][conv] <= 0.01) and np.all(r["final_heading_error"][conv] <= 0.05)
    assert np.all(r["path_length"][conv] > 0.0)


def test_plan_then_track_reaches_the_goal():
    st = _starts(24, 9, 5.0)
    r = _run("pursuit", CAR, st)
    assert np.all(r["outcome"] == 1)
    rs = reeds_shepp_length(st, R, backend="pgr")
    ratio = r["path_length"] / rs
    assert np.median(ratio) < 1.05 and ratio.min() > 0.95
    # a Reeds-Shepp path has at most two cusps; the replans of the final alignment add some
    assert np.all(r["reversals"] <= 2 + 3 * r["replans"])
    u = _run("pursuit", Unicycle(), st[:8])
    assert np.all(u["outcome"] == 1)


def test_a_robot_alone_runs_as_in_the_batch():
    """The compacting working set changes nothing: each start alone gives its row of the batch."""
    st = np.vstack([_starts(7, 10, 3.0), [[0.0, 0.0, 0.0]]])
    for name in CONTROLLERS:
        r = _run(name, CAR, st, duration=20.0)
        assert len(set(r["time"].tolist())) > 3  # the robots finish at different samples
        for i in (0, 7):
            one = _run(name, CAR, st[i : i + 1], duration=20.0)
            for k in ("outcome", "time", "path_length", "reversals", "peak_steer", "final_pose", "replans"):
                assert np.array_equal(one[k][0], r[k][i]), (name, i, k)
        # the start at the goal converges at once
        assert r["outcome"][7] == 1 and r["time"][7] == 0.0 and r["path_length"][7] == 0.0


def test_the_two_wheeled_robot_converges_with_the_polar_and_graceful_laws():
    st = _starts(20, 11, 2.0)
    for name in ("polar", "graceful"):
        r = _run(name, Unicycle(), st, duration=120.0)
        assert np.mean(r["outcome"] == 1) >= 0.9, name


def test_batch_bad_input():
    st = np.zeros((2, 3))
    with pytest.raises(PgrError, match="unknown"):
        _run("pid", CAR, st)
    with pytest.raises(PgrError, match="PolarGains"):
        _run("polar", CAR, st, params=GracefulGains())
    with pytest.raises(PgrError, match="shape"):
        _run("polar", CAR, np.zeros((2, 2)))
    with pytest.raises(PgrError, match="finite"):
        _run("graceful", CAR, np.array([[np.inf, 0.0, 0.0]]))
    with pytest.raises(ParameterError):
        simulate_law_batch("polar", CAR, st, duration=1.0, control_period=0.0)
