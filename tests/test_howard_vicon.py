"""Method `howard` on the simulated VICON lab, shortened to its first 40 s
(robot 2 glimpses robot 1 at ~24 s), with 10 particles."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mrslam.algorithms.howard import method as howard_method
from mrslam.algorithms.interface import without_ground_truth
from mrslam.core.streams import Dataset, Odometry, Poses, RobotDetections, Scans
from mrslam.datasets import registry
from mrslam.datasets.convert import build
from mrslam.datasets.simulator import generate
from mrslam.evaluation.trajectory_metrics import ape_team, associate, merge_error
from mrslam.pipelines.run_stage import oracle_inputs

SECONDS = 40.0
PARAMS = {"particles": 10}
# Bounds on the team APE of the shortened run; the full 140 s run with 30
# particles scores about 0.03 m (tests/benchmarks/RESULTS.md).
KNOWN_BOUND = 0.08
ENCOUNTER_BOUND = 0.10


def _cut(ds: Dataset, t_end: float) -> Dataset:
    def keep(s, cls):
        if s is None:
            return None
        m = s.t <= t_end
        if cls is Scans:
            return replace(s, t=s.t[m], ranges=s.ranges[m])
        names = [f for f in s.__dataclass_fields__ if not isinstance(getattr(s, f), float)]
        return cls(**{f: getattr(s, f)[m] for f in names})

    robots = {}
    for name, rs in ds.robots.items():
        robots[name] = replace(
            rs,
            odom=keep(rs.odom, Odometry),
            scans=keep(rs.scans, Scans),
            ground_truth=keep(rs.ground_truth, Poses),
            detections=keep(rs.detections, RobotDetections),
        )
    return Dataset(name=ds.name, robots=robots, metadata=dict(ds.metadata))


@pytest.fixture(scope="module")
def vicon(tmp_path_factory) -> Dataset:
    entry = registry.load_entry("vicon_lab")
    raw = tmp_path_factory.mktemp("vicon_lab") / "raw"
    generate(entry.folder, raw)
    return _cut(build(entry, None, raw_dir=raw), SECONDS)


def _team_ape(ds: Dataset, res) -> float:
    gt = {r: ds.robots[r].ground_truth for r in res.trajectories}
    return ape_team({r: associate(gt[r], res.trajectories[r]) for r in res.trajectories})[0]


def test_known_initial_poses_track_the_team(vicon):
    params = {"init": "oracle"} | PARAMS
    params |= oracle_inputs(howard_method.METHOD, vicon, howard_method.parse_params(params))
    res = howard_method.run(without_ground_truth(vicon), params, seed=1)
    assert res.frame == "common" and res.labels == ["oracle-initialised"]
    assert _team_ape(vicon, res) < KNOWN_BOUND


def test_unknown_initial_poses_merge_at_the_glimpse(vicon):
    # Three seeds, bounds on their median: with 10 particles one seed in
    # eight replays robot2's past 0.3-0.45 m off (either kind of particle map),
    # up to 7 degrees.
    start = {r: rs.ground_truth.pose[0] for r, rs in vicon.robots.items()}
    trans, rots, apes = [], [], []
    for seed in (1, 2, 3):
        res = howard_method.run(without_ground_truth(vicon), {"init": "encounter"} | PARAMS, seed=seed)
        (m,) = res.merges
        assert m.robot == "robot2" and m.via == "encounter" and 23.0 < m.t < 25.0
        tr, rot = merge_error(start["robot1"], start["robot2"], m.start_in_common, np.zeros(3))
        assert tr < 0.6 and rot < 0.2
        assert res.trajectories["robot2"].t[0] < 3.0  # replayed back to near its start
        assert res.phases["integration"] > 0
        trans.append(tr)
        rots.append(rot)
        apes.append(_team_ape(vicon, res))
    assert np.median(trans) < 0.3 and np.median(rots) < 0.1
    assert np.median(apes) < ENCOUNTER_BOUND
