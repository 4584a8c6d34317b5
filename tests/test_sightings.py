"""Robot sightings as evidence about a placement (algorithms/hybrid/sightings.py)
and the default merge rule's use of them."""

import json

import numpy as np
import pytest

from mrslam.algorithms.hybrid import method as hybrid_method
from mrslam.algorithms.hybrid.sightings import Detector, SightingRule, Sightings, Track, check
from mrslam.algorithms.interface import without_ground_truth
from mrslam.algorithms.map_merging import Hypothesis, MergeResult
from mrslam.algorithms.map_merging.alignment import Agreement
from mrslam.algorithms.rbpf import LaserGeometry
from mrslam.core.streams import RobotDetections

from helpers.rbpf_world import room_dataset

LASER = LaserGeometry(angles=np.radians(np.linspace(-90.0, 90.0, 181)), range_max=10.0)
DETECTOR = Detector(max_range=6.0, clearance=0.3)
RULE = SightingRule()
T = np.arange(20) * 0.5


def hyp(x, confirmed, contradicted):
    score = Agreement(0.95, 900, 100, confirmed, walls_confirmed=confirmed, walls_contradicted=contradicted)
    return Hypothesis(transform=np.array([x, 0.0, 0.0]), score=score)


def observer(ranges: float = np.inf) -> Track:
    """A robot standing at the origin facing +x, its scans all `ranges`."""
    return Track(T, np.zeros((len(T), 3)), LASER, np.full((len(T), LASER.n_beams), ranges, np.float32))


def target() -> Track:
    """A robot standing at its own origin (its frame's), scans free."""
    return observer()


def test_a_placement_in_clear_view_that_nobody_saw_is_refuted():
    s = check(np.array([3.0, 0.0, 0.0]), {"robot1": observer()}, {"robot2": target()}, {}, DETECTOR, RULE)
    # robot1 should have seen robot2 3 m ahead at each of its 20 scans; robot2 faces away
    assert s == Sightings(expected=20, missed=20, detected=0)
    assert s.refutes(RULE)


def test_detections_at_the_expected_scans_confirm_it():
    # within the slack of each scan: 0.3 s late
    seen = {("robot1", "robot2"): T + 0.3}
    s = check(np.array([3.0, 0.0, 0.0]), {"robot1": observer()}, {"robot2": target()}, seen, DETECTOR, RULE)
    assert s == Sightings(expected=20, missed=0, detected=19)  # the last one is after both tracks end
    assert not s.refutes(RULE)
    # seen every 2 s (scans every 0.5 s, slack 0.5 s): the scans 1 s from any detection are missed
    seen = {("robot1", "robot2"): T[::4]}
    s = check(np.array([3.0, 0.0, 0.0]), {"robot1": observer()}, {"robot2": target()}, seen, DETECTOR, RULE)
    assert s == Sightings(expected=20, missed=6, detected=5) and not s.refutes(RULE)  # 1, 3, 5, 7, 9, 9.5 s


@pytest.mark.parametrize(
    ("placement", "ranges", "why"),
    [
        ((3.0, 0.0, 0.0), 2.0, "a wall between them: the scan is not free past the robot"),
        ((3.0, 0.0, 0.0), 3.2, "free to the robot but not a margin past it"),
        ((5.8, 0.0, 0.0), np.inf, "within the detector's range, but not by the margin"),
        ((0.5, 0.0, 0.0), np.inf, "closer than a robot's width: the detector sees none there"),
        ((-3.0, 0.0, np.pi), np.inf, "behind the observer (and facing away): outside the field of view"),
        ((0.0, 3.0, 0.0), np.inf, "at the edge of the field of view, inside the detector's window"),
    ],
)
def test_no_sighting_is_expected_where_the_detector_might_not_have_seen(placement, ranges, why):
    s = check(np.array(placement), {"robot1": observer(ranges)}, {"robot2": target()}, {}, DETECTOR, RULE)
    assert s.expected == 0, why
    assert not s.refutes(RULE)


def test_both_sides_observe_and_times_outside_a_track_are_not_checked():
    facing = Track(T, np.tile([0.0, 0.0, np.pi], (len(T), 1)), LASER, np.full((len(T), 181), np.inf, np.float32))
    late = Track(T[10:], np.zeros((10, 3)), LASER, np.full((10, 181), np.inf, np.float32))
    # robot2 placed 3 m ahead, turned to face robot1: each sees the other, while both run
    s = check(np.array([3.0, 0.0, 0.0]), {"robot1": late}, {"robot2": facing}, {}, DETECTOR, RULE)
    assert s.expected == 20 and s.missed == 20


def test_a_placement_that_stacks_two_robots_is_refuted_and_a_crossing_is_not():
    # robot2 placed 0.1 m from robot1 for the whole run: too close to expect a sighting
    s = check(np.array([0.1, 0.0, 0.0]), {"robot1": observer()}, {"robot2": target()}, {}, DETECTOR, RULE)
    assert (s.expected, s.stacked) == (0, 40)  # each robot's 20 scans
    assert s.refutes(RULE)
    # robot2 drives through robot1's place once, 0.5 m a scan: one scan of each within 0.25 m,
    # and 7 of those (as for robots passing each other on drifting tracks) do not refute either
    # (robot1 walled in, so that no sighting is expected either)
    passing = Track(T, np.column_stack([-5.0 + 0.5 * np.arange(len(T)), np.zeros((len(T), 2))]), LASER, None)
    s = check(np.zeros(3), {"robot1": observer(0.2)}, {"robot2": passing}, {}, DETECTOR, RULE)
    assert s.stacked == 2 and not s.refutes(RULE)
    assert not Sightings(expected=0, missed=0, detected=0, stacked=7).refutes(RULE)
    assert Sightings(expected=0, missed=0, detected=0, stacked=8).refutes(RULE)


def test_few_misses_or_a_minority_of_them_do_not_refute():
    assert not Sightings(expected=2, missed=2, detected=0).refutes(RULE)
    assert Sightings(expected=3, missed=3, detected=0).refutes(RULE)
    assert not Sightings(expected=4, missed=3, detected=40).refutes(RULE)
    assert Sightings(expected=40, missed=30, detected=10).refutes(RULE)


def _with_detector(ds, detector=(6.0, 0.3)):
    ds.metadata["protocol.detector"] = json.dumps({"max_range": detector[0], "clearance": detector[1]})
    return ds


def test_the_detector_and_detections_are_read_from_the_dataset():
    ds = room_dataset(robots=2, step=0.3)
    assert hybrid_method.sighting_log(ds) is None  # no stated detector: no check
    ds.robots["robot1"].detections = RobotDetections(
        t=np.array([1.0, 2.0]),
        robot=np.array([2, 1]),
        range=np.array([2.0, 1.0]),
        bearing=np.array([np.pi / 2, 0.0]),
        heading=np.array([np.nan, np.nan]),
    )
    log = hybrid_method.sighting_log(_with_detector(ds, (5.0, 0.6)))
    assert log is not None and log.detector == Detector(5.0, 0.6, 2)
    # robot1's sighting of robot2; its "sighting" of itself is dropped
    assert list(log.detections) == [("robot1", "robot2")]
    np.testing.assert_array_equal(log.detections["robot1", "robot2"], [1.0])
    ds.metadata["protocol.detector"] = "{not json"
    with pytest.raises(ValueError, match="protocol.detector"):
        hybrid_method.sighting_log(ds)


def test_the_hybrid_refuses_a_placement_its_sightings_refute(monkeypatch):
    """relativePose scripted: refusals until the robots have driven a few
    metres, then a success that puts robot2 1.5 m ahead of robot1 on their
    shared path (robot1 would have seen it; there are no detections), then
    one that puts it 200 m away. Wall evidence passes both; the sightings
    refuse the first, and without them the first merges."""
    from mrslam.algorithms.hybrid import joint_filter

    cov = np.diag([0.02**2, 0.02**2, np.radians(0.5) ** 2])
    near = [hyp(1.5, 450, 10), hyp(9.5, 100, 80)]
    far = [hyp(200.0, 450, 10), hyp(208.0, 100, 80)]

    def scripted(_a, _b, _p, _carried=()):
        scripted.calls += 1
        if scripted.calls <= 2:
            return MergeResult(np.zeros(3), cov, False, 0.0, "scripted refusal", [])
        hyps = near if scripted.calls == 3 else far
        return MergeResult(hyps[0].transform, cov, True, 0.95, "scripted", hyps)

    ds = _with_detector(room_dataset(robots=2, step=0.2))
    committed = {}
    for sightings in (True, False):
        scripted.calls = 0
        monkeypatch.setattr(joint_filter, "relative_pose", scripted)
        params = {"particles": 4, "merge_interval_s": 1.0, "merge_sightings": sightings}
        res = hybrid_method.run(without_ground_truth(ds), params, seed=0)
        committed[sightings] = (res.merges[0].start_in_common, res.notes, res.labels)
    np.testing.assert_allclose(committed[True][0], far[0].transform)
    assert any("robot sightings: 1 success(es) refused" in n for n in committed[True][1])
    assert any("wall evidence and robot sightings" in label for label in committed[True][2])
    np.testing.assert_allclose(committed[False][0], near[0].transform)
    assert not any("sightings" in label for label in committed[False][2])


def test_sightings_belong_to_the_evidence_rule():
    with pytest.raises(ValueError, match="merge_sightings"):
        hybrid_method.parse_params({"merge_rule": "literal", "merge_sightings": True})
