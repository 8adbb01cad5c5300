"""Laser ray casting and circle features: exact geometry, walls and corners rejected, bad readings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pgr.library.errors import ParameterError
from pgr.library.estimation.features import CircleExtractor, extract_circles
from pgr.library.estimation.laser import LaserParams, Site, beam_angles, scan, sensor_pose

P = LaserParams()


def test_urg_04lx_defaults():
    assert P.n_beams == 683  # 240 deg in 360/1024 deg steps
    assert math.degrees(beam_angles(P)[-1] - beam_angles(P)[0]) == pytest.approx(240.0, abs=0.36)
    assert P.range_max == 4.0 and P.scan_period == 0.1


def test_ray_cast_exact_on_pipe_and_wall():
    site = Site(pipes=[[2.0, 0.0, 0.0575]], walls=[[-1.0, 1.5, 1.0, 1.5]])
    r = scan((0, 0, 0), site, P)
    mid = P.n_beams // 2
    assert r[mid] == pytest.approx(2.0 - 0.0575, abs=1e-12)
    i90 = int(np.argmin(np.abs(beam_angles(P) - math.pi / 2)))
    assert r[i90] == pytest.approx(1.5 / math.sin(beam_angles(P)[i90]), abs=1e-12)
    assert np.isinf(r[0]) and not np.any(np.isnan(r))


def test_mount_offset_moves_the_sensor():
    p = LaserParams(mount=(0.2, 0.0, 0.0))
    assert sensor_pose((1.0, 1.0, math.pi / 2), p) == pytest.approx([1.0, 1.2, math.pi / 2])
    site = Site(pipes=[[2.0, 0.0, 0.0575]])
    assert scan((0, 0, 0), site, p)[p.n_beams // 2] == pytest.approx(2.0 - 0.0575 - 0.2)


def test_noise_and_dropouts_are_seeded_and_never_nan():
    site = Site(pipes=[[1.0, 0.3, 0.0575]], walls=[[-2, 2, 3, 2]])
    p = LaserParams(dropout=0.2)
    a = scan((0, 0, 0), site, p, np.random.default_rng(5))
    b = scan((0, 0, 0), site, p, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    assert not np.any(np.isnan(a)) and np.isinf(a).sum() > 0.1 * p.n_beams


def test_noise_free_pipe_detected_exactly():
    site = Site(pipes=[[1.2, 0.4, 0.0575]], walls=[[-2, 2.5, 3, 2.5], [3, 2.5, 3, -3]])
    f = extract_circles(scan((0, 0, 0), site, P), P)
    assert len(f.features) == 1
    ft = f.features[0]
    assert ft.centre == pytest.approx((1.2, 0.4), abs=1e-6)
    assert ft.diameter == pytest.approx(0.115, abs=1e-6)
    assert ft.range == pytest.approx(math.hypot(1.2, 0.4), abs=1e-6)
    assert np.all(np.linalg.eigvalsh(ft.cov) > 0)


def test_walls_and_corners_give_no_features():
    site = Site(walls=[[-2, 1.0, 3, 1.0], [1.5, 1.0, 1.5, -3], [-1, -0.8, 0.5, -0.8], [0.5, -0.8, 0.5, -2]])
    rng = np.random.default_rng(2)
    fps = sum(len(extract_circles(scan((0, 0, 0), site, P, rng), P).features) for _ in range(50))
    assert fps <= 1


def test_detection_and_centre_error_with_noise():
    rng = np.random.default_rng(7)
    ex = CircleExtractor(known_radius=0.0575)
    hits, errs = 0, []
    for _ in range(100):
        b = rng.uniform(-1.5, 1.5)
        c = (1.0 * math.cos(b), 1.0 * math.sin(b))
        f = extract_circles(scan((0, 0, 0), Site(pipes=[[*c, 0.0575]]), P, rng), P, ex)
        near = [ft for ft in f.features if math.dist(ft.centre, c) < 0.1]
        hits += bool(near)
        errs += [math.dist(near[0].centre, c)] if near else []
    assert hits >= 95
    assert np.mean(errs) < 0.01  # 1 cm at 1 m with the URG's 1 cm noise


def test_bad_readings_skipped_and_counted():
    site = Site(pipes=[[1.2, 0.4, 0.0575]])
    r = scan((0, 0, 0), site, P)
    r[10:20] = np.nan
    r[30] = -1.0
    f = extract_circles(r, P)
    assert f.bad_readings == 11 and len(f.features) == 1
    empty = extract_circles(np.full(P.n_beams, np.inf), P)
    assert empty.features == [] and empty.segments == 0
    with pytest.raises(ParameterError, match="one reading per beam"):
        extract_circles(np.ones(10), P)


def test_bad_laser_parameters():
    with pytest.raises(ParameterError, match="fov"):
        LaserParams(fov=7.0)
    with pytest.raises(ParameterError, match="range_max"):
        LaserParams(range_min=5.0, range_max=4.0)
    with pytest.raises(ParameterError, match="dropout"):
        LaserParams(dropout=1.0)
    with pytest.raises(ParameterError, match="radius"):
        Site(pipes=[[0, 0, -1]])


def test_bearings_from_the_laser_axis_become_bearings_from_the_heading_wrapped():
    from pgr.library.estimation.laser import heading_bearings

    b = np.array([-2.0, 0.0, 2.0])
    np.testing.assert_array_equal(heading_bearings(b, 0.0), b)
    got = heading_bearings(b, 1.5)  # a laser turned 1.5 rad left: 2 + 1.5 leaves (-pi, pi]
    np.testing.assert_allclose(got, [-0.5, 1.5, 3.5 - 2 * np.pi], rtol=0, atol=1e-15)
    assert heading_bearings(np.empty(0), 1.0).shape == (0,)
