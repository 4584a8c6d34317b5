"""A configuration file that asks Snakemake for YTE templating is refused;
every key of the workflow configuration's schema is described."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from mrslam.pipelines.config_files import refuse_templates
from mrslam.records.errors import ConfigError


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


SCHEMA = Path(__file__).resolve().parents[1] / "pipelines" / "config.schema.yaml"


def undescribed(node: object, path: str = "") -> list[str]:
    """The keys of a JSON schema (`properties`, at any depth, and the
    schemas of mappings' values) without a description."""
    if not isinstance(node, dict):
        return []
    found = []
    for key, sub in (node.get("properties") or {}).items():
        where = f"{path}.{key}" if path else key
        if not (isinstance(sub, dict) and str(sub.get("description") or "").strip()):
            found.append(where)
        found += undescribed(sub, where)
    extra = node.get("additionalProperties")
    if isinstance(extra, dict) and (extra.get("type") == "object" or "properties" in extra):
        where = f"{path}.<name>"
        if not str(extra.get("description") or "").strip():
            found.append(where)
        found += undescribed(extra, where)
    return found


def test_the_check_finds_a_key_without_a_description():
    schema = {"properties": {"a": {"description": "x", "properties": {"b": {"type": "string"}}}}}
    assert undescribed(schema) == ["a.b"]
    assert undescribed({"properties": {"m": {"description": "x", "additionalProperties": {"type": "object"}}}}) == [
        "m.<name>"
    ]


def test_every_key_of_the_workflow_configuration_schema_has_a_description():
    schema = yaml.safe_load(SCHEMA.read_text())
    assert str(schema.get("description") or "").strip()
    assert undescribed(schema) == []
