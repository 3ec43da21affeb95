"""The incremental replay's CSV files (incremental.csv, false_positives.csv): written atomically
with empty cells for None / NaN and ";"-joined class lists, read back with their header checked."""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from fastsegm.atomic import atomic_open


def _cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, (list, tuple)):
        return ";".join(map(str, value))
    return value


def write_rows(path: str | os.PathLike, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
    """`rows` under the header `columns`, atomically (a key outside `columns` is an error)."""
    with atomic_open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(columns), extrasaction="raise")
        writer.writeheader()
        for row in rows:
            writer.writerow({key: _cell(row.get(key)) for key in columns})


def read_rows(path: str | os.PathLike, columns: Sequence[str], what: str) -> list[dict[str, str]]:
    """The raw rows of a CSV whose header must be `columns`. Raises ValueError naming the file
    (`what`: the kind of file, for the message) for another header."""
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != tuple(columns):
            raise ValueError(f"{path}: {what} header {reader.fieldnames} != {list(columns)}")
        return list(reader)


def class_list(text: str) -> list[int]:
    """A ";"-joined class list back ("" -> [])."""
    return [int(c) for c in text.split(";") if c]
