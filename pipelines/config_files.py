"""What the workflow refuses in a configuration file itself, before its
values are checked (docs/bad-input.md, "Bad input").

Snakemake reads a configuration file with `__use_yte__: true` as a YTE
template and evaluates the Python expressions in it while it loads the
file, before the workflow's own checks run; such a file is refused, so that
a run never goes on from a configuration that was computed rather than
written.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import yaml

from mrslam.records.errors import ConfigError

TEMPLATE_KEY = "__use_yte__"


def refuse_templates(paths: Iterable[str | Path]) -> None:
    """ConfigError naming the first file that asks for YTE templating."""
    for path in paths:
        try:
            data = yaml.safe_load(Path(path).read_text())
        except (OSError, yaml.YAMLError):
            continue  # Snakemake has read it already: its own error stands
        if isinstance(data, dict) and data.get(TEMPLATE_KEY):
            raise ConfigError(
                Path(path),
                f"key '{TEMPLATE_KEY}': YTE templating (Python run while the file is loaded) is not accepted; "
                "write the values out",
            )
