"""JSON Schemas of radarloc's files, shipped with the package (for editors and validators).

=============  ==================================================================
``results``    ``results.json`` of ``radarloc run`` (schema 1)
``objects``    one line of ``objects.jsonl`` (``radarloc run --radar-config``)
``scenario``   a scenario TOML file, as the JSON it parses to (docs/scenario.md)
=============  ==================================================================

The files are ``radarloc/schemas/NAME.schema.json`` in the installed package
(:func:`schema_path`); editors that read JSON Schema for TOML (Taplo, "Even Better TOML")
take the scenario's. The parsers check more than the schemas can say (physical ranges,
antennas inside targets), and say it in words.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

from ..errors import ValidationError

__all__ = ["SCHEMAS", "json_schema", "schema_path"]

#: The schemas radarloc ships, by name.
SCHEMAS = ("results", "objects", "scenario")


def schema_path(name: str) -> Path:
    """Where the installed package keeps the schema ``name`` (one of :data:`SCHEMAS`)."""
    if name not in SCHEMAS:
        raise ValidationError(f"schema {name!r}; expected one of {list(SCHEMAS)}")
    return Path(str(resources.files("radarloc") / "schemas" / f"{name}.schema.json"))


def json_schema(name: str) -> dict:
    """The JSON Schema ``name`` (one of :data:`SCHEMAS`) as a dict."""
    return json.loads(schema_path(name).read_text(encoding="utf-8"))
