"""New-landmark candidates (pgr.library.estimation.candidates): the one rule the EKF and the smoother confirm
a new landmark by."""

from __future__ import annotations

import numpy as np

from pgr.library.estimation.association import AssociationConfig
from pgr.library.estimation.candidates import NewLandmarks
from pgr.library.estimation.ekf_slam import EKFSlam

R = np.tile(np.diag([0.05**2, 0.01**2]), (3, 1, 1))
P = np.diag([1e-4, 1e-4, 1e-5])
POSE = np.array([0.0, 0.0, 0.0])


def test_a_candidate_seen_confirm_count_times_within_the_window_is_confirmed():
    nl = NewLandmarks(AssociationConfig(confirm_count=3, confirm_window=5.0))
    z = np.array([[5.0, 0.5], [3.0, -1.0]])
    for t, (want_new, want_tentative) in ((0.0, (0, 2)), (1.0, (0, 2)), (2.0, (2, 0))):
        confirmed, tentative = nl.step(POSE, P, z, R, [0, 1], t, keep=lambda i: i)
        assert (len(confirmed), len(tentative)) == (want_new, want_tentative)
    assert [i for i, _ in confirmed] == [0, 1] and len(nl) == 0
    assert [c.sightings for _, c in confirmed] == [[0, 0, 0], [1, 1, 1]] and confirmed[0][1].seen == 3
    # confirmed at the latest sighting's position (6-22)
    assert np.allclose(confirmed[0][1].position, [5.0 * np.cos(0.5), 5.0 * np.sin(0.5)])


def test_a_candidate_not_seen_within_the_window_is_dropped_and_one_feature_matches_one_candidate():
    nl = NewLandmarks(AssociationConfig(confirm_count=2, confirm_window=1.0))
    z = np.array([[5.0, 0.5]])
    nl.step(POSE, P, z, R, [0], 0.0)
    confirmed, tentative = nl.step(POSE, P, z, R, [0], 2.5)  # too late: a new candidate
    assert not confirmed and tentative == [0] and len(nl) == 1 and nl.candidates[0].last_t == 2.5
    # two features at the same place in one scan: the first matches the candidate, the second starts another
    confirmed, tentative = nl.step(POSE, P, np.vstack([z, z]), R, [0, 1], 3.0)
    assert [i for i, _ in confirmed] == [0] and tentative == [1] and len(nl) == 1
    # far from every candidate: a new one
    assert nl.step(POSE, P, np.array([[2.0, -2.0]]), R, [0], 3.5) == ([], [0]) and len(nl) == 2


def test_with_confirm_count_one_every_feature_is_confirmed_at_once():
    nl = NewLandmarks(AssociationConfig(confirm_count=1))
    confirmed, tentative = nl.step(POSE, P, np.array([[5.0, 0.5], [5.0, 0.5]]), R, [0, 1], 0.0)
    assert [i for i, _ in confirmed] == [0, 1] and not tentative and len(nl) == 0


def test_the_ekf_maps_what_the_rule_confirms():
    """The EKF's new landmarks are the rule's confirmations, placed from the confirming sighting."""
    cfg = AssociationConfig(confirm_count=2, confirm_window=5.0)
    ekf = EKFSlam(POSE, P, association=cfg)
    rule = NewLandmarks(cfg)
    z = np.array([[5.0, 0.5], [8.0, -1.2]])
    for t in (0.0, 0.5):
        rep = ekf.update(z, R[:2], t=t)
        confirmed, tentative = rule.step(POSE, P, z, R[:2], [0, 1], t)
        assert rep.new == [i for i, _ in confirmed] and rep.tentative == tentative
    assert ekf.n_landmarks == 2
    np.testing.assert_allclose(ekf.landmarks(), np.array([c.position for _, c in confirmed]), atol=1e-12)
