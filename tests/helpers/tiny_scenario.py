"""A tiny simulated scenario the simulator and the MCAP tests share: a
6 x 4 m room, two laser robots that see each other, two landmarks."""

WORLD = {
    "bounds": [-0.5, -0.5, 6.5, 4.5],
    "walls": [
        {"points": [[0, 0], [6, 0], [6, 4], [0, 4], [0, 0]], "thickness": 0.1},
        {"points": [[3, 2.4], [3, 3.4]], "thickness": 0.1},
    ],
    "circles": [{"center": [1.5, 3.3], "radius": 0.05, "landmark": 7}],
    "landmarks": [{"id": 8, "xy": [4.5, 0.7]}],
}

SCENARIO = {
    "name": "tiny",
    "world": "world.yaml",
    "duration": 12.0,
    "defaults": {
        "radius": 0.2,
        "motion": {"v_max": 0.5, "w_max_deg": 90, "a_max": 0.5, "alpha_max_deg": 180},
        "sensors": {
            "odometry": {"rate": 20},
            "laser": {"rate": 5, "fov_deg": 180, "beams": 91, "range_max": 5.0, "dropout": 0.01},
            "landmarks": {"rate": 5, "range_max": 4.0},
            "detector": {"rate": 5, "fov_deg": 360, "range_max": 5.0},
            "ground_truth": {"rate": 50, "dropout": 0.02},
        },
    },
    "robots": {
        "robot1": {"start": [0.7, 1.0, 0], "route": [[2.2, 1.0], {"xy": [2.2, 3.0], "wait": 1}, [0.8, 3.0]]},
        "robot2": {"start": [5.3, 3.0, 180], "route": [[3.8, 3.0], [3.8, 1.0], [5.2, 1.0]]},
    },
}


def scenario_folder(folder, fmt: str, files, name: str = "tiny", protocol: dict | None = None):
    """`folder` made a simulated dataset of the tiny scenario in format
    `fmt`, its dataset.yaml listing `files` (and `protocol` if given)."""
    import yaml

    folder.mkdir(parents=True)
    (folder / "world.yaml").write_text(yaml.safe_dump(WORLD))
    (folder / "scenario.yaml").write_text(yaml.safe_dump(SCENARIO))
    desc = {
        "name": name,
        "format": fmt,
        "description": "tiny",
        "citation": "tiny test scenario",
        "robots": 2,
        "simulate": "scenario.yaml",
        "seed": 3,
        "files": [{"path": p} for p in files],
    }
    if protocol is not None:
        desc["protocol"] = protocol
    (folder / "dataset.yaml").write_text(yaml.safe_dump(desc))
    return folder


def tiny_mcap(tmp) -> object:
    """The tiny scenario simulated as ROS bags + Vicon CSV under `tmp` and
    converted: the path of its canonical MCAP."""
    from mrslam.datasets import registry
    from mrslam.datasets.convert import convert
    from mrslam.datasets.simulator import generate

    folder = scenario_folder(tmp / "tiny", "rosbag_vicon", ("robot1.bag", "robot2.bag", "vicon.csv"))
    generate(folder, tmp / "raw")
    return convert(registry.parse_entry(folder / "dataset.yaml"), None, tmp / "tiny.mcap", raw_dir=tmp / "raw")
