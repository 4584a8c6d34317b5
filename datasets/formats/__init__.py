"""The raw formats a dataset.yaml can name, one declaration per format
(`FormatDeclaration`: its entry check, its reader, the JSON Schema of its
`protocol` keys and, where the simulator writes it, its writer). The
converter (`convert.build`), the dataset.yaml schema (`dataset_schema`)
and the simulator (`simulator.export.write_raw`) iterate `FORMATS`.

Adding a format is one module here that declares `FORMAT` and one line in
`FORMATS` (docs/datasets.md, "Adding a dataset"); the order of `FORMATS` is the
order the schema lists them in."""

from __future__ import annotations

import copy
from importlib import import_module

from .declaration import FormatDeclaration

FORMATS: tuple[FormatDeclaration, ...] = (
    import_module("mrslam.datasets.formats.carmen").FORMAT,
    import_module("mrslam.datasets.formats.mrclam").FORMAT,
    import_module("mrslam.datasets.formats.dpslam").FORMAT,
    import_module("mrslam.datasets.formats.rosbag_vicon").FORMAT,
)


def find(name: str) -> FormatDeclaration | None:
    """The declaration of format `name`, or None."""
    return next((f for f in FORMATS if f.name == name), None)


def dataset_schema(base: dict) -> dict:
    """The dataset.yaml schema `base` (`schema/dataset.schema.yaml`) with
    `format` one of the declared formats and each format's `protocol` keys
    added to those every format reads."""
    schema = copy.deepcopy(base)
    schema["properties"]["format"]["enum"] = [f.name for f in FORMATS]
    protocol = schema["properties"]["protocol"]["properties"]
    for f in FORMATS:
        clash = sorted(set(protocol) & set(f.protocol))
        if clash:
            raise ValueError(f"format {f.name}: protocol key {clash[0]!r} is declared twice")
        protocol.update(copy.deepcopy(dict(f.protocol)))
    return schema


def simulator_writers() -> dict:
    """Format name -> the simulator's writer of it, for the formats it writes."""
    return {f.name: f.write_simulation for f in FORMATS if f.write_simulation is not None}
