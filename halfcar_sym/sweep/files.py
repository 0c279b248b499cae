"""Per-chunk result tables on disk: one Parquet or CSV file per chunk, written atomically.

A table is an ordered ``{column: numpy array}``; a ``Schema`` names each
column's kind: ``int`` (int64), ``float`` (float64), ``bool``, or ``intervals``
(per row a list of ``[lo, hi]`` pairs, e.g. stable delay intervals in s).

Parquet (pyarrow) stores intervals as ``list<fixed_size_list<double, 2>>``;
CSV stores floats with ``repr`` (exact round trip), booleans as ``true`` /
``false`` and intervals as JSON text such as ``[[0.0, 0.031]]``.  Both read
back bit-identical values.  A file is written to a temporary name and renamed,
so a file that exists is complete (which is what resume relies on).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from halfcar_sym.core.errors import InputError
from halfcar_sym.core.io import write_bytes, write_text

#: Output formats and their file extensions.
FORMATS = {"parquet": "parquet", "csv": "csv"}

Schema = tuple[tuple[str, str], ...]
Table = dict[str, np.ndarray]


def chunk_name(index: int, fmt: str) -> str:
    """File name of chunk ``index`` (zero-padded, so names sort in chunk order)."""
    return f"chunk-{index:06d}.{FORMATS[fmt]}"


def _intervals_list(column: np.ndarray) -> list[list[list[float]]]:
    return [[[float(a), float(b)] for a, b in np.asarray(cell, dtype=np.float64).reshape(-1, 2)] for cell in column]


def intervals_column(rows: Sequence[Sequence[tuple[float, float]]]) -> np.ndarray:
    """An object array whose cells are ``(k, 2)`` float arrays of ``[lo, hi]`` pairs."""
    out = np.empty(len(rows), dtype=object)
    for i, cell in enumerate(rows):
        out[i] = np.asarray(cell, dtype=np.float64).reshape(-1, 2)
    return out


def _check(schema: Schema, table: Mapping[str, np.ndarray]) -> int:
    names = [n for n, _ in schema]
    if list(table) != names:
        raise ValueError(f"table columns {list(table)} do not match the schema {names}")
    lengths = {len(table[n]) for n in names}
    if len(lengths) != 1:
        raise ValueError(f"columns of unequal length: {sorted(lengths)}")
    return lengths.pop()


def encode_parquet(schema: Schema, table: Mapping[str, np.ndarray]) -> bytes:
    """Parquet bytes of ``table``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    _check(schema, table)
    arrays, fields = [], []
    for name, kind in schema:
        column = table[name]
        if kind == "intervals":
            typ = pa.list_(pa.list_(pa.float64(), 2))
            arrays.append(pa.array(_intervals_list(column), type=typ))
        else:
            typ = {"int": pa.int64(), "float": pa.float64(), "bool": pa.bool_()}[kind]
            arrays.append(pa.array(np.asarray(column), type=typ))
        fields.append(pa.field(name, typ))
    buffer = io.BytesIO()
    pq.write_table(pa.Table.from_arrays(arrays, schema=pa.schema(fields)), buffer)
    return buffer.getvalue()


def _csv_cell(kind: str, value: object) -> str:
    if kind == "int":
        return str(int(value))
    if kind == "float":
        return repr(float(value))
    if kind == "bool":
        return "true" if bool(value) else "false"
    return json.dumps([[float(a), float(b)] for a, b in np.asarray(value, dtype=np.float64).reshape(-1, 2)])


def encode_csv(schema: Schema, table: Mapping[str, np.ndarray]) -> str:
    """CSV text of ``table`` (header row, exact floats)."""
    n = _check(schema, table)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([name for name, _ in schema])
    columns = [(kind, table[name]) for name, kind in schema]
    for i in range(n):
        writer.writerow([_csv_cell(kind, column[i]) for kind, column in columns])
    return buffer.getvalue()


def write_chunk(path: str | Path, schema: Schema, table: Mapping[str, np.ndarray], fmt: str) -> Path:
    """Write one chunk table atomically as ``fmt`` (``parquet`` or ``csv``)."""
    if fmt == "parquet":
        return write_bytes(path, encode_parquet(schema, table))
    if fmt == "csv":
        return write_text(path, encode_csv(schema, table))
    raise InputError(f"unknown format {fmt!r}")


def _empty(kind: str, n: int) -> np.ndarray:
    if kind == "intervals":
        return np.empty(n, dtype=object)
    return np.empty(n, dtype={"int": np.int64, "float": np.float64, "bool": np.bool_}[kind])


def read_chunk(path: str | Path, schema: Schema, columns: Iterable[str] | None = None) -> Table:
    """Read one chunk file (format from its extension); only ``columns`` if given."""
    path = Path(path)
    kinds = dict(schema)
    wanted = list(columns) if columns is not None else [n for n, _ in schema]
    unknown = [c for c in wanted if c not in kinds]
    if unknown:
        raise InputError(f"unknown column {unknown[0]!r}")
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        data = pq.read_table(path, columns=wanted)
        out: Table = {}
        for name in wanted:
            column = data.column(name)
            if kinds[name] == "intervals":
                out[name] = intervals_column(column.to_pylist())
            else:
                out[name] = column.to_numpy().astype(_empty(kinds[name], 0).dtype)
        return out
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.reader(handle)
        header = next(reader)
        rows = list(reader)
    position = {name: header.index(name) for name in wanted}
    out = {}
    for name in wanted:
        kind, j = kinds[name], position[name]
        cells = [r[j] for r in rows]
        if kind == "intervals":
            out[name] = intervals_column([json.loads(c) for c in cells])
        elif kind == "bool":
            out[name] = np.array([c == "true" for c in cells], dtype=np.bool_)
        else:
            out[name] = np.array(cells, dtype=_empty(kind, 0).dtype)
    return out


def read_chunks(paths: Sequence[str | Path], schema: Schema, columns: Iterable[str] | None = None) -> Table:
    """Read and concatenate chunk files in the order given."""
    wanted = list(columns) if columns is not None else [n for n, _ in schema]
    parts = [read_chunk(p, schema, wanted) for p in paths]
    kinds = dict(schema)
    if not parts:
        return {name: _empty(kinds[name], 0) for name in wanted}
    return {name: np.concatenate([part[name] for part in parts]) for name in wanted}


__all__ = [
    "FORMATS",
    "Schema",
    "Table",
    "chunk_name",
    "encode_csv",
    "encode_parquet",
    "intervals_column",
    "read_chunk",
    "read_chunks",
    "write_chunk",
]
