"""One run as its metrics see it: the run record, the dataset, the estimate
and maps, and what several metrics share (the associated trajectories, the
alignment of the common frame to the world), each computed once. No file
is read here; the evaluate stage reads them (`datasets.run_record`,
`datasets.mcap_io`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from mrslam.core.streams import Dataset, GridMap, LandmarkMap, Poses, robot_number

from . import trajectory_metrics as tm


@dataclass
class RunView:
    info: dict  # run.json (`run_record.RUN_SCHEMA`), status "ok"
    dataset: Dataset
    estimate: dict[str, Poses]  # robot -> estimated trajectory
    grid: GridMap | None = None  # the method's maps (`run_record.read_maps`)
    landmarks: LandmarkMap | None = None
    landmark_history: list = field(default_factory=list)
    # what several metrics compute from the run, computed once (`metric_registry.once`)
    shared: dict = field(default_factory=dict, repr=False, compare=False)

    @cached_property
    def references(self) -> dict[str, Poses]:
        """Robot -> ground truth, for the robots that have one."""
        return {r: rs.ground_truth for r, rs in self.dataset.robots.items() if rs.ground_truth is not None}

    @cached_property
    def robots(self) -> list[str]:
        """The robots evaluated: in the result and with ground truth."""
        return sorted(set(self.estimate) & set(self.references), key=robot_number)

    @cached_property
    def _associated(self) -> tuple[dict, dict[str, str]]:
        pairs, unusable = {}, {}
        for r in self.robots:
            try:
                pair = tm.associate(self.references[r], self.estimate[r])
                tm.check_usable(pair)
            except tm.EvaluationError as exc:
                unusable[r] = str(exc)
            else:
                pairs[r] = pair
        return pairs, unusable

    @property
    def pairs(self) -> dict:
        """Robot -> its estimate associated in time with its ground truth,
        for the robots where that gives poses to align (`unusable`: the others)."""
        return self._associated[0]

    @property
    def unusable(self) -> dict[str, str]:
        """Robot -> why its estimate cannot be evaluated against its ground truth."""
        return self._associated[1]

    def all_usable(self) -> None:
        """EvaluationError naming the first robot whose estimate cannot be
        evaluated: a metric over all robots is then not what it says."""
        if self.unusable:
            robot, why = next(iter(self.unusable.items()))
            raise tm.EvaluationError(f"{robot}: {why}")

    @property
    def common_frame(self) -> bool:
        return self.info["frame"] == "common"

    @cached_property
    def team(self) -> tuple[float, dict[str, float], tm.Alignment]:
        """APE of the robots in one frame under one alignment (`ape_team`)."""
        self.all_usable()
        return tm.ape_team(self.pairs)

    @cached_property
    def alignment(self) -> tm.Alignment | None:
        """The common frame's alignment to the world, when the result is in
        one frame and has a robot with ground truth."""
        return self.team[2] if self.common_frame and self.robots else None

    @cached_property
    def estimated_merges(self) -> list[dict]:
        """The merges the method found itself (oracle-given ones aside)."""
        return [m for m in self.info["merges"] if m["via"] != "oracle"]
