"""The JSON Schema of ``results.json`` shipped with the package, and a validator for it.

The schema (draft 2020-12) lives in ``fuzzypdc/report/results.schema.json`` and is read with
`importlib.resources`, so it works from a wheel, a zip or an editable install alike.  It types
the blocks DESIGN.md promises (``reference``, ``designs``, ``controllers``, ``config``,
``fuzzypdc_version``) and allows the other blocks study sections add.
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources

from fuzzypdc.errors import InvalidInputError

__all__ = ["SCHEMA_RESOURCE", "load_schema", "validate_results"]

#: Package-relative location of the schema file.
SCHEMA_RESOURCE = ("results.schema.json",)


@lru_cache(maxsize=1)
def _schema_text() -> str:
    return resources.files("fuzzypdc.report").joinpath(*SCHEMA_RESOURCE).read_text(encoding="utf-8")


def load_schema() -> dict:
    """The ``results.json`` schema as a dict (a fresh copy on every call).

    Returns
    -------
    dict
        A JSON Schema, draft 2020-12.
    """
    return json.loads(_schema_text())


def validate_results(results: dict) -> None:
    """Check a ``results.json`` document against the shipped schema.

    Parameters
    ----------
    results : dict
        The parsed document (for example ``json.loads(path.read_text())``).

    Raises
    ------
    InvalidInputError
        On the first violation (the most specific one jsonschema finds); the message starts with
        the JSON path of the offending value, for example
        ``"results.json $.reference: 'v_R_max' is a required property"``.
    """
    import jsonschema

    schema = load_schema()
    validator_cls = jsonschema.validators.validator_for(schema)
    validator = validator_cls(schema, format_checker=validator_cls.FORMAT_CHECKER)
    error = jsonschema.exceptions.best_match(validator.iter_errors(results))
    if error is None:
        return
    rule = "/".join(map(str, error.schema_path))
    raise InvalidInputError(
        f"results.json {error.json_path}: {error.message} (schema rule {rule}); the file does "
        "not follow the documented format (docs/results.md)"
    )
