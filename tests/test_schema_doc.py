"""docs/schema.md stays true: its generated tables equal what the code defines."""

from __future__ import annotations

from pathlib import Path

from ductam_logs.model.schema import COLUMNS
from ductam_logs.model.schema_doc import BEGIN, END, render

DOC = Path(__file__).resolve().parents[1] / "docs" / "schema.md"


def test_generated_block_is_current() -> None:
    text = DOC.read_text(encoding="utf-8")
    block = text.split(BEGIN, 1)[1].split(END, 1)[0].strip()
    assert block == render().strip(), "run: python -m ductam_logs.model.schema_doc"


def test_every_column_is_documented() -> None:
    text = DOC.read_text(encoding="utf-8")
    for kind, cols in COLUMNS.items():
        assert f"### `{kind.value}`" in text
        for c in cols:
            assert f"| `{c.name}` |" in text
