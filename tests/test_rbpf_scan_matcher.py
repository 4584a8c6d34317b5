"""Scan matching against a particle's own map."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.algorithms.rbpf import ParticleFilter, RBPFParams
from mrslam.algorithms.rbpf.scan_likelihood import scan_likelihood
from mrslam.algorithms.rbpf.scan_matcher import match_scan

from helpers.rbpf_world import cast, room_run

POSE = np.array([1.0, 0.5, 0.2])


def exact_map_filter(n=3, maps="endpoints"):
    """A filter whose maps hold exact scans from a few poses near POSE."""
    run = room_run()
    pf = ParticleFilter(RBPFParams(particles=n, particle_maps=maps), run.laser)
    for dx in (-0.6, -0.3, 0.0, 0.3, 0.6):
        p = POSE + [dx, 0.0, 0.0]
        pf.insert_scan(cast(p[None])[0], poses=np.tile(p, (n, 1)))
    return pf, run


# Without free space, a wall cell hit from another pose is never cleared,
# and the heading comes out a little less exact.
@pytest.mark.parametrize("maps, heading_tol", [("full", 0.005), ("endpoints", 0.006)])
def test_matching_recovers_a_perturbed_pose(maps, heading_tol):
    pf, run = exact_map_filter(maps=maps)
    truth = POSE + [0.15, 0.0, 0.05]
    scan = cast(truth[None])[0]
    start = np.array([truth + [0.06, -0.05, 0.04], truth + [-0.05, 0.04, -0.03], truth])
    beams = run.laser.matching_beams(scan, pf.params.usable_range)
    m = match_scan(pf.maps, start, scan[beams], run.laser.cos[beams], run.laser.sin[beams], pf.params)
    assert m.matched.all()
    assert np.abs(m.poses[:, :2] - truth[:2]).max() < 0.01
    assert np.abs(m.poses[:, 2] - truth[2]).max() < heading_tol
    assert np.all(m.rounds >= pf.params.refinements)
    # the likelihood is higher at the truth than at the perturbed starts
    _, at_start = scan_likelihood(pf.maps, start, scan[beams], run.laser.cos[beams], run.laser.sin[beams], pf.params)
    assert np.all(m.log_likelihood >= at_start)
    assert m.log_likelihood[2] > at_start[0]


def test_matching_fails_over_an_unknown_map_and_keeps_the_motion_sample():
    pf, run = exact_map_filter()
    far = np.array([[50.0, 50.0, 0.0]] * 3)
    scan = cast(POSE[None])[0]
    beams = run.laser.matching_beams(scan, pf.params.usable_range)
    m = match_scan(pf.maps, far, scan[beams], run.laser.cos[beams], run.laser.sin[beams], pf.params)
    assert not m.matched.any()
    assert np.array_equal(m.poses, far)
    no_hit = pf.params.null_likelihood / pf.params.likelihood_sigma
    assert m.log_likelihood == pytest.approx(np.full(3, len(beams) * no_hit))


def test_a_particle_whose_pose_does_not_fit_its_map_gains_the_least_weight():
    run = room_run(seed=2)
    params = RBPFParams(particles=6, linear_update=0.3, resample_threshold=0.0)  # never resample
    pf = ParticleFilter(params, run.laser, seed=4)
    for k in range(60):
        pf.step(run.odom[k], run.ranges[k], t=float(k))
    pf.robots[0].poses[3] += [0.0, 0.8, 0.6]
    before = pf.log_weights.copy()
    pf.update(run.ranges[60], t=60.0)
    gain = pf.log_weights - before
    assert np.argmin(gain) == 3
    assert pf.weights()[3] == pf.weights().min()


def _plain_match(maps, particle, pose, r, cos_a, sin_a, params):
    """GMapping's hill climb as the module docstring states it, each pose
    scored on its own against the particle's map (`scan_likelihood`: no
    memo of neighbourhoods, no candidate given up early): what `match_scan`
    must return bit for bit."""

    def score(x, y, th):
        s, lik = scan_likelihood(maps, np.tile([x, y, th], (particle + 1, 1)), r, cos_a, sin_a, params)
        return float(s[particle]), float(lik[particle])

    x, y, th = (float(v) for v in pose)
    current = score(x, y, th)[0]
    best, ld, ad, halvings, rounds, undo = -1.0, params.linear_step, params.angular_step, 0, 0, -1
    while True:
        if best >= current:
            halvings, ld, ad, undo = halvings + 1, ld * 0.5, ad * 0.5, -1
        best = current
        bx, by, bth, taken = x, y, th, -1
        for move in range(6):
            if move == undo:
                continue
            step = [(ld, 0, 0), (-ld, 0, 0), (0, -ld, 0), (0, ld, 0), (0, 0, ad), (0, 0, -ad)][move]
            cx, cy, cth = (
                (x + step[0], y, th) if move < 2 else (x, y + step[1], th) if move < 4 else (x, y, th + step[2])
            )
            sc = score(cx, cy, cth)[0]
            if sc > current:
                current, bx, by, bth, taken = sc, cx, cy, cth, move
        x, y, th = bx, by, bth
        undo = taken ^ 1 if taken >= 0 else -1
        rounds += 1
        if not (current > best or halvings < params.refinements) or rounds >= params.max_rounds:
            break
    th = (th + np.pi) % (2 * np.pi) - np.pi
    matched = best > params.min_score
    if not matched:
        x, y, th = (float(v) for v in pose)
    return x, y, th, best, score(x, y, th)[1], matched, rounds


def test_matching_equals_the_plain_hill_climb_bit_for_bit():
    """The matcher remembers each beam's neighbourhood and gives up a
    candidate once it cannot win; neither may change a single bit."""
    run = room_run(seed=3)
    pf = ParticleFilter(RBPFParams(particles=4, linear_update=0.2), run.laser, seed=5)
    for k in range(40):
        pf.step(run.odom[k], run.ranges[k], t=float(k))
    scan = run.ranges[40]
    beams = run.laser.matching_beams(scan, pf.params.usable_range, pf.params.beam_skip)
    args = (scan[beams], run.laser.cos[beams], run.laser.sin[beams])
    rng = np.random.default_rng(0)
    start = pf.robots[0].poses + rng.normal(0, [0.08, 0.08, 0.05], (4, 3))
    m = match_scan(pf.maps, start, *args, pf.params)
    for p in range(4):
        x, y, th, sc, lik, matched, rounds = _plain_match(pf.maps, p, start[p], *args, pf.params)
        assert (m.poses[p, 0], m.poses[p, 1], m.poses[p, 2]) == (x, y, th)
        assert (m.score[p], m.log_likelihood[p], m.matched[p], m.rounds[p]) == (sc, lik, matched, rounds)
    assert m.matched.any() and m.rounds.max() > 5


def test_the_free_cell_test_is_on_for_full_maps_and_off_for_endpoint_maps_unless_set():
    """On endpoint maps the test refuses every cell behind a wall's first
    layer (tests/benchmarks/RESULTS.md, "The scan matchers question for
    question"): by default it only runs where beams clear the cells."""
    assert RBPFParams().particle_maps == "endpoints" and RBPFParams().free_check is False
    assert RBPFParams(particle_maps="full").free_check is True
    assert RBPFParams(particle_maps="endpoints", free_check=True).free_check is True
    assert RBPFParams(free_check=False).free_check is False
