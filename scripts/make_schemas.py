"""Write the JSON Schemas in ``docs/schemas/`` and the generated tables of ``docs/formats.md``.

    .venv/bin/python scripts/make_schemas.py            # write
    .venv/bin/python scripts/make_schemas.py --check    # exit 1 if anything is out of date

Everything comes from the models in :mod:`camtrack.documents`, themselves derived from the
library's dataclasses (:class:`camtrack.params.Params`, :class:`camtrack.params.Weights`,
:class:`camtrack.plan.PlanStats`) and :data:`camtrack.plan.CSV_COLUMNS`. The output is
deterministic: JSON with sorted keys and two-space indentation, tables in field order.
In ``docs/formats.md`` only the text between ``<!-- BEGIN GENERATED name -->`` and
``<!-- END GENERATED name -->`` is replaced. ``tests/test_schemas.py`` fails when a file
differs from what this script would write.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import fields
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from camtrack.documents import (PARAM_FIELDS, STATS_FIELDS, WEIGHT_FIELDS, CameraState,  # noqa: E402
                                ParamsOverrides, PlanStatsDocument, Sample, TargetState, WeightsOverrides,
                                json_schemas)
from camtrack.params import MAX_WEIGHT, Params, Weights  # noqa: E402
from camtrack.plan import CSV_COLUMNS, PlanStats  # noqa: E402

SCHEMA_DIR = ROOT / "docs" / "schemas"
FORMATS = ROOT / "docs" / "formats.md"


def render_json(doc: dict[str, Any]) -> str:
    """Deterministic JSON text: sorted keys, two-space indentation, a final newline."""
    return json.dumps(doc, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def _cell(text: Any) -> str:
    """Text fit for a Markdown table cell."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _code(value: Any) -> str:
    return f"`{json.dumps(value)}`"


def _type(prop: dict[str, Any]) -> str:
    """A short name of a JSON Schema property's type."""
    if "enum" in prop:
        return "string"
    if "anyOf" in prop:
        return " or ".join(_type(p) for p in prop["anyOf"])
    if prop.get("type") == "array":
        item = _type(prop.get("items", {}))
        n = prop.get("minItems")
        return f"[{item}, {item}]" if n == 2 and prop.get("maxItems") == 2 else f"array of {item}"
    return {"number": "number", "integer": "integer", "boolean": "boolean", "string": "string",
            "null": "null"}.get(prop.get("type", ""), "any")


#: Allowed values the per-field constraints do not express.
_ALLOWED = {"grid": "each side in [2, 4096]", "l0": "[l_min, l_max]"}


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else f"{v:g}"


def _range(bounds: dict[str, Any], prop: dict[str, Any]) -> str:
    """The allowed values: an enumeration or an interval."""
    if "enum" in prop:
        return ", ".join(_code(v) for v in prop["enum"])
    lo = bounds.get("gt", bounds.get("ge"))
    hi = bounds.get("lt", bounds.get("le"))
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f"{'>' if 'gt' in bounds else '>='} {_num(lo)}"
    if lo is None:
        return f"{'<' if 'lt' in bounds else '<='} {_num(hi)}"
    return f"{'(' if 'gt' in bounds else '['}{_num(lo)}, {_num(hi)}{')' if 'lt' in bounds else ']'}"


def params_table() -> str:
    """The request's ``params``, one row per :class:`Params` field, in field order."""
    props = ParamsOverrides.model_json_schema()["properties"]
    rows = ["| field | type | default | unit | allowed | meaning |", "| --- | --- | --- | --- | --- | --- |"]
    for f in fields(Params):
        unit, text, bounds = PARAM_FIELDS[f.name]
        default = list(f.default) if isinstance(f.default, tuple) else f.default
        allowed = _ALLOWED.get(f.name) or _range(bounds, props[f.name])
        rows.append(f"| `{f.name}` | {_type(props[f.name])} | {_code(default)} | {unit or ''} | {_cell(allowed)} "
                    f"| {_cell(text)} |")
    return "\n".join(rows)


def weights_table() -> str:
    """The request's ``weights``, one row per :class:`Weights` field (weights have no unit)."""
    props = WeightsOverrides.model_json_schema()["properties"]
    rows = ["| field | type | default | allowed | meaning |", "| --- | --- | --- | --- | --- |"]
    for f in fields(Weights):
        rows.append(f"| `{f.name}` | {_type(props[f.name])} | {_code(f.default)} | [0, {_num(MAX_WEIGHT)}] "
                    f"| {_cell(WEIGHT_FIELDS[f.name])} |")
    return "\n".join(rows)


def stats_table() -> str:
    """The plan's ``stats``, one row per :class:`PlanStats` field."""
    props = PlanStatsDocument.model_json_schema()["properties"]
    rows = ["| field | type | unit | meaning |", "| --- | --- | --- | --- |"]
    for f in fields(PlanStats):
        unit, text = STATS_FIELDS[f.name]
        rows.append(f"| `{f.name}` | {_type(props[f.name])} | {unit or ''} | {_cell(text)} |")
    return "\n".join(rows)


def csv_table() -> str:
    """The CSV export's columns, each mapped to the sample member it holds, with its unit."""
    parts = {"target": TargetState, "camera": CameraState}
    rows = ["```", ",".join(CSV_COLUMNS), "```", "", "| column | sample member | unit |", "| --- | --- | --- |"]
    for col in CSV_COLUMNS:
        head, _, rest = col.partition("_")
        model, name, member = (parts[head], rest, f"{head}.{rest}") if head in parts else (Sample, col, col)
        unit = model.model_json_schema()["properties"][name].get("x-unit", "")
        rows.append(f"| `{col}` | `{member}` | {unit} |")
    return "\n".join(rows)


GENERATED = {"params": params_table, "weights": weights_table, "stats": stats_table, "csv": csv_table}


def fill_markdown(text: str) -> str:
    """``text`` with every generated section replaced by its current content.

    Raises
    ------
    ValueError
        When a section's markers are missing.
    """
    for name, make in GENERATED.items():
        pattern = re.compile(rf"(<!-- BEGIN GENERATED {name} -->\n).*?(<!-- END GENERATED {name} -->)", re.S)
        if not pattern.search(text):
            raise ValueError(f"docs/formats.md: no <!-- BEGIN/END GENERATED {name} --> markers")
        body = make() + "\n"
        text = pattern.sub(lambda m: m.group(1) + body + m.group(2), text)
    return text


def generated_files() -> dict[Path, str]:
    """Every file this script writes, with the text it would write."""
    out = {SCHEMA_DIR / name: render_json(schema) for name, schema in json_schemas().items()}
    out[FORMATS] = fill_markdown(FORMATS.read_text(encoding="utf-8"))
    return out


def main(argv: list[str] | None = None) -> int:
    """Write the files (or, with ``--check``, report those out of date); returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if a file is out of date")
    args = ap.parse_args(argv)
    stale = []
    for path, text in generated_files().items():
        current = path.read_text(encoding="utf-8") if path.exists() else None
        if current == text:
            continue
        stale.append(path.relative_to(ROOT))
        if not args.check:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
    for p in stale:
        print(f"{'out of date' if args.check else 'wrote'}: {p}", file=sys.stderr)
    return 1 if (args.check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
