"""Render the column tables of docs/schema.md from :data:`~ductam_logs.model.schema.COLUMNS`.

``python -m ductam_logs.model.schema_doc`` rewrites the generated part of docs/schema.md (between
the ``<!-- generated:begin -->`` and ``<!-- generated:end -->`` markers); a test checks the file
is up to date, so the document stays true.
"""

from __future__ import annotations

import sys
from enum import StrEnum
from pathlib import Path

from ductam_logs.model.frames import FrameConvention
from ductam_logs.model.schema import COLUMNS
from ductam_logs.model.segments import AbortKind, SegmentKind
from ductam_logs.model.trial import IssueKind, Mode, Task

BEGIN = "<!-- generated:begin (python -m ductam_logs.model.schema_doc) -->"
END = "<!-- generated:end -->"


def _enum_line(enum: type[StrEnum]) -> str:
    return f"- `{enum.__name__}`: " + ", ".join(f"`{m.value}`" for m in enum)


def render() -> str:
    """The generated markdown: one table per stream kind, then the enums."""
    lines: list[str] = []
    for kind, cols in COLUMNS.items():
        lines += [f"### `{kind.value}`", "", "| column | unit | meaning |", "|---|---|---|"]
        lines += [f"| `{c.name}` | {c.unit or '-'} | {c.doc} |" for c in cols]
        lines.append("")
    lines += ["### Enumerations", ""]
    lines += [_enum_line(e) for e in (Task, Mode, IssueKind, FrameConvention, SegmentKind,
                                              AbortKind)]
    return "\n".join(lines)


def update(path: Path) -> bool:
    """Rewrite the generated block of ``path``; True when the file changed."""
    text = path.read_text(encoding="utf-8")
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    new = f"{head}{BEGIN}\n{render()}\n{END}{tail}"
    if new != text:
        path.write_text(new, encoding="utf-8")
        return True
    return False


if __name__ == "__main__":  # pragma: no cover
    target = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/schema.md")
    print(f"{target}: {'updated' if update(target) else 'up to date'}")
