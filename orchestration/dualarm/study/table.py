"""The study's table: the rows (:mod:`.rows`) in ``DIR/runs.parquet`` and ``DIR/runs.csv``.

The study itself (what it varies, the FMI type of each factor, its FMUs' SHA-256) is kept in the
Parquet file's metadata: :func:`read_table` gives it back for ``--resume``, and refuses a file of
other columns, other types or no such metadata (a corrupt or foreign table) before anything
runs. Both files are
written atomically (a temporary file, then a rename): an interrupted write leaves the previous
table, never a truncated one.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Mapping, Sequence

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from orchestration.master.results import write_atomically

from .rows import HEAD, TAIL

__all__ = ["PARQUET", "CSV", "write_table", "read_table", "read_csv_table", "StudyTable"]

PARQUET, CSV = "runs.parquet", "runs.csv"
_TYPES = {"string": pa.string(), "int64": pa.int64(), "float64": pa.float64()}
_FACTOR_TYPES = {"Real": pa.float64(), "Integer": pa.int64()}
_META_KEY = b"dualarm.study"


def _schema(factor_types: Mapping[str, str], meta: Mapping) -> pa.Schema:
    fields = [pa.field(k, _TYPES[t]) for k, t in HEAD.items()]
    fields += [pa.field(k, _FACTOR_TYPES[t]) for k, t in factor_types.items()]
    fields += [pa.field(k, _TYPES[t]) for k, t in TAIL.items()]
    return pa.schema(fields, metadata={_META_KEY: json.dumps({**meta, "factor_types": dict(factor_types)})})


def write_table(out_dir: str | Path, rows: Sequence[Mapping], factor_types: Mapping[str, str],
                meta: Mapping) -> tuple[Path, Path]:
    """Write ``rows`` as ``runs.parquet`` (with ``meta`` and the factor types in its metadata)
    and ``runs.csv`` into ``out_dir`` (created if missing); returns both paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    schema = _schema(factor_types, meta)
    table = pa.Table.from_pylist([dict(r) for r in rows], schema=schema)
    parquet = write_atomically(out_dir / PARQUET, lambda p: pq.write_table(table, p))
    csv = write_atomically(out_dir / CSV, lambda p: pa_csv.write_csv(table, p))
    return parquet, csv


def _foreign(table: pa.Table) -> str | None:
    """What makes ``table`` other than a table :func:`write_table` writes (None if nothing): its
    metadata, its columns and their types, a missing or repeated ``run_id``."""
    try:
        meta = json.loads((table.schema.metadata or {})[_META_KEY])
    except KeyError:
        return f"its metadata has no {_META_KEY.decode()}"
    except ValueError as exc:
        return f"its {_META_KEY.decode()} metadata is not JSON ({exc})"
    types = meta.get("factor_types") if isinstance(meta, dict) else None
    if not (isinstance(types, dict) and all(t in _FACTOR_TYPES for t in types.values())):
        return f"its {_META_KEY.decode()} metadata has no factor types"
    expected = _schema(types, {})
    if table.schema.names != expected.names:
        return f"its columns are {', '.join(table.schema.names)}, not {', '.join(expected.names)}"
    for field in expected:
        found = table.schema.field(field.name).type
        if found != field.type:
            return f"column {field.name} is {found}, not {field.type}"
    run_ids = table.column("run_id")
    if run_ids.null_count or len(pc.unique(run_ids)) != len(run_ids):
        return "a run_id is missing or given twice"
    return None


def read_table(out_dir: str | Path) -> tuple[list[dict], dict] | None:
    """The rows and the study metadata of ``out_dir/runs.parquet``, or None if there is none;
    ValueError for a file that is not a table :func:`write_table` wrote (unreadable, other
    columns or types, no study metadata)."""
    path = Path(out_dir) / PARQUET
    if not path.exists():
        return None
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        why = str(exc)
    else:
        why = _foreign(table)
    if why is not None:
        raise ValueError(f"{path} is not a study table written by dualarm study: {why}")
    return table.to_pylist(), json.loads(table.schema.metadata[_META_KEY])


def read_csv_table(out_dir: str | Path, factor_types: Mapping[str, str]) -> pa.Table:
    """``out_dir/runs.csv`` read back with the table's column types (to compare with the Parquet file)."""
    schema = _schema(factor_types, {})
    options = pa_csv.ConvertOptions(column_types={f.name: f.type for f in schema})
    return pa_csv.read_csv(Path(out_dir) / CSV, parse_options=pa_csv.ParseOptions(newlines_in_values=True),
                           convert_options=options)


class StudyTable:
    """A study's rows in ``out_dir``: those of an earlier run of it (``resume``) and the new ones.

    Without ``resume``, a folder that holds a table already is refused (nothing is overwritten).
    With it, :meth:`expect` checks that the earlier table is of a study of the same factors, run
    with the same FMUs (``meta["fmus_sha256"]``): else its rows would not compare with new ones.
    """

    def __init__(self, out_dir: str | Path, resume: bool):
        self.out_dir = Path(out_dir)
        self.factor_types: dict[str, str] = {}
        self.meta: dict = {}
        self.new: list[dict] = []
        existing = read_table(self.out_dir)
        if existing is not None and not resume:
            raise ValueError(f"{self.out_dir} holds a study already ({PARQUET}): give --resume to continue it, "
                             f"or another --out")
        self.old, self._earlier = existing if existing is not None else ([], None)

    def expect(self, factor_types: Mapping[str, str], meta: Mapping) -> None:
        """The factors (key -> FMI type) and metadata of the table written from now on."""
        self.factor_types, self.meta = dict(factor_types), dict(meta)
        earlier = self._earlier
        if earlier is None:
            return
        before = list(earlier.get("factor_types", {}))
        if earlier.get("factor_types") != self.factor_types:
            raise ValueError(f"--resume: the study in {self.out_dir} varies {', '.join(before) or 'nothing'}, "
                             f"this one {', '.join(self.factor_types) or 'nothing'}: give another --out")
        if earlier.get("fmus_sha256") != self.meta.get("fmus_sha256"):
            before, now = str(earlier.get("fmus_sha256"))[:16], str(self.meta.get("fmus_sha256"))[:16]
            raise ValueError(f"--resume: the study in {self.out_dir} ran other FMUs (SHA-256 {before}, these are "
                             f"{now}): its rows would not compare with new ones; give another --out")

    @property
    def done(self) -> set[str]:
        """The run ids that have a row."""
        return {r["run_id"] for r in (*self.old, *self.new)}

    def add(self, row: Mapping) -> None:
        self.new.append(dict(row))

    def rows(self, order: Sequence[str] = ()) -> list[dict]:
        """Every row: those of the run ids in ``order`` first, in that order, then the others as they came."""
        rank = {run_id: i for i, run_id in enumerate(order)}
        return sorted([*self.old, *self.new], key=lambda r: rank.get(r["run_id"], len(rank)))

    def write(self, order: Sequence[str] = ()) -> tuple[Path, Path]:
        return write_table(self.out_dir, self.rows(order), self.factor_types, self.meta)
