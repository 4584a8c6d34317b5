"""Data realisations: a run's seed k selects realisation k wherever the data
are synthetic (docs/evaluation.md, "Report and claims"); two realisations share the
world and the routes and differ in the noise; recorded data have one."""

from __future__ import annotations

import numpy as np
import pytest

from mrslam.datasets import registry
from mrslam.datasets.convert import build
from mrslam.datasets.simulator import generate
from mrslam.records.errors import ConfigError


def test_seed_k_selects_realisation_k_where_the_data_are_synthetic():
    for name in ("vicon_lab", "ap_hill", "landmark_field", "intel", "csail", "fr079"):
        entry = registry.load_entry(name)
        assert entry.has_realisations, name
        assert [entry.realisation_of(k) for k in (1, 2, 7)] == [1, 2, 7]
        assert entry.data_seed(1) == entry.seed and entry.data_seed(3) == entry.seed + 2


def test_recorded_data_have_one_realisation():
    for name in ("mrclam6", "loop5"):
        entry = registry.load_entry(name)
        assert not entry.has_realisations
        assert [entry.realisation_of(k) for k in (1, 2, 20)] == [1, 1, 1]
        with pytest.raises(ConfigError, match="one realisation"):
            entry.data_seed(2)


@pytest.fixture(scope="module")
def two_realisations(tmp_path_factory):
    entry = registry.load_entry("vicon_lab")
    tmp = tmp_path_factory.mktemp("real")
    out = {}
    for k in (1, 2):
        generate(entry.folder, tmp / f"r{k}", seed=entry.data_seed(k))
        out[k] = build(entry, tmp, tmp / f"r{k}", realisation=k)
    return out


def test_two_realisations_share_the_world_and_routes_and_differ_in_noise(two_realisations):
    a, b = two_realisations[1], two_realisations[2]
    assert a.metadata["realisation"] == "1" and b.metadata["realisation"] == "2"
    assert a.metadata["seed"] != b.metadata["seed"]
    assert np.array_equal(a.grid_map.occupancy, b.grid_map.occupancy)
    for r in a.robots:
        ga, gb = a.robots[r].ground_truth, b.robots[r].ground_truth
        # the same true route at the frames both kept (occlusions differ),
        # seen through motion capture noise of about a millimetre
        _, ia, ib = np.intersect1d(np.round(ga.t, 6), np.round(gb.t, 6), return_indices=True)
        assert len(ia) > 0.9 * len(ga.t)
        assert np.max(np.abs(ga.pose[ia, :2] - gb.pose[ib, :2])) < 0.02
        oa, ob = a.robots[r].odom, b.robots[r].odom
        assert len(oa.t) == len(ob.t) and not np.allclose(oa.pose, ob.pose)
        sa, sb = a.robots[r].scans, b.robots[r].scans
        assert sa.ranges.shape == sb.ranges.shape and not np.array_equal(sa.ranges, sb.ranges)


def test_the_same_realisation_is_identical_run_after_run(two_realisations, tmp_path):
    entry = registry.load_entry("vicon_lab")
    generate(entry.folder, tmp_path / "r2", seed=entry.data_seed(2))
    again = build(entry, tmp_path, tmp_path / "r2", realisation=2)
    for r, rs in again.robots.items():
        assert np.array_equal(rs.odom.pose, two_realisations[2].robots[r].odom.pose)


def test_radish_split_realisations_differ_in_simulated_odometry_only(data_root):
    entry = registry.load_entry("intel")
    a, b = build(entry, data_root, realisation=1), build(entry, data_root, realisation=2)
    for r in a.robots:
        assert np.array_equal(a.robots[r].ground_truth.pose, b.robots[r].ground_truth.pose)
        assert np.array_equal(a.robots[r].scans.ranges, b.robots[r].scans.ranges)
        assert not np.allclose(a.robots[r].odom.pose, b.robots[r].odom.pose)
    assert a.metadata["realisations"].startswith("synthetic")


def test_a_recorded_dataset_refuses_a_second_realisation(data_root):
    with pytest.raises(ConfigError, match="one realisation"):
        build(registry.load_entry("mrclam6"), data_root, realisation=2)


def test_a_conversion_that_draws_noise_needs_a_seed(data_root):
    from dataclasses import replace

    entry = replace(registry.load_entry("intel"), seed=None)
    with pytest.raises(ConfigError, match="missing key 'seed'"):
        build(entry, data_root)
