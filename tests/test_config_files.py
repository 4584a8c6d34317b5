"""A configuration file that asks Snakemake for YTE templating is refused."""

from __future__ import annotations

import pytest

from mrslam.datasets.errors import ConfigError
from mrslam.pipelines.config_files import refuse_templates


def test_a_template_is_refused_naming_the_file_and_key(tmp_path):
    plain, template = tmp_path / "plain.yaml", tmp_path / "template.yaml"
    plain.write_text("seeds: [1, 2]\n")
    template.write_text("__use_yte__: true\nseeds:\n  ?for s in range(3):\n    - ?s\n")
    refuse_templates([plain])
    with pytest.raises(ConfigError, match="template.yaml.*'__use_yte__': YTE templating") as err:
        refuse_templates([plain, template])
    assert "Python run while the file is loaded" in str(err.value)


def test_a_false_flag_or_an_unreadable_file_is_left_to_snakemake(tmp_path):
    off = tmp_path / "off.yaml"
    off.write_text("__use_yte__: false\nseeds: [1]\n")
    refuse_templates([off, tmp_path / "missing.yaml"])
