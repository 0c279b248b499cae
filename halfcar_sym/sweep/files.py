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

from halfcar_sym.core.errors import InputError, OutputError
from halfcar_sym.core.io import write_bytes

#: Output formats and their file extensions.
FORMATS = {"parquet": "parquet", "csv": "csv"}

Schema = tuple[tuple[str, str], ...]
Table = dict[str, np.ndarray]


def chunk_name(index: int, fmt: str) -> str:
    """File name of chunk ``index`` (zero-padded, so names sort in chunk order)."""
    return f"chunk-{index:06d}.{FORMATS[fmt]}"


def intervals_column(rows: Sequence[Sequence[tuple[float, float]]]) -> np.ndarray:
    """An object array whose cells are ``(k, 2)`` float arrays of ``[lo, hi]`` pairs."""
    out = np.empty(len(rows), dtype=object)
    for i, cell in enumerate(rows):
        out[i] = np.asarray(cell, dtype=np.float64).reshape(-1, 2)
    return out


def split_intervals(values: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The intervals column whose cell ``i`` is ``values[offsets[i]:offsets[i + 1]]`` (``values``: ``(m, 2)``)."""
    values = np.asarray(values, dtype=np.float64).reshape(-1, 2)
    offsets = np.asarray(offsets, dtype=np.int64)
    out = np.empty(offsets.size - 1, dtype=object)
    for i in range(out.size):
        out[i] = values[offsets[i] : offsets[i + 1]]
    return out


def flat_intervals(column: Sequence) -> tuple[np.ndarray, np.ndarray]:
    """``(values, offsets)`` of an intervals column: every pair as one ``(m, 2)`` array, cell ``i`` at
    ``values[offsets[i]:offsets[i + 1]]`` (the inverse of ``split_intervals``)."""
    cells = [c if isinstance(c, np.ndarray) and c.ndim == 2 and c.dtype == np.float64
             else np.asarray(c, dtype=np.float64).reshape(-1, 2) for c in column]
    offsets = np.zeros(len(cells) + 1, dtype=np.int64)
    np.cumsum([c.shape[0] for c in cells], out=offsets[1:])
    values = np.concatenate(cells) if cells else np.empty((0, 2))
    return values.reshape(-1, 2), offsets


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
            values, offsets = flat_intervals(column)
            pairs = pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1), type=pa.float64()), 2)
            arrays.append(pa.ListArray.from_arrays(pa.array(offsets, type=pa.int32()), pairs))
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


def encode_chunk(schema: Schema, table: Mapping[str, np.ndarray], fmt: str) -> bytes:
    """The bytes of one chunk file in ``fmt`` (``parquet`` or ``csv``, UTF-8)."""
    if fmt == "parquet":
        return encode_parquet(schema, table)
    if fmt == "csv":
        return encode_csv(schema, table).encode("utf-8")
    raise InputError(f"unknown format {fmt!r}")


def write_chunk(path: str | Path, schema: Schema, table: Mapping[str, np.ndarray], fmt: str) -> Path:
    """Write one chunk table atomically as ``fmt`` (``parquet`` or ``csv``)."""
    return write_bytes(path, encode_chunk(schema, table, fmt))


def write_into(path: str | Path, data: bytes) -> Path:
    """Write ``data`` atomically to ``path`` in a folder that must already exist.

    What a worker uses: a folder removed meanwhile (a sweep stopped early, its
    temporary folder gone) is not created again but refused with ``OutputError``.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(f"{path.parent} is not a folder (any more)")
    return write_bytes(path, data)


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
                lists = column.combine_chunks()
                offsets = np.asarray(lists.offsets, dtype=np.int64)
                values = lists.flatten().flatten().to_numpy(zero_copy_only=False)
                out[name] = split_intervals(values, offsets - offsets[0])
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
    "encode_chunk",
    "encode_csv",
    "encode_parquet",
    "flat_intervals",
    "intervals_column",
    "read_chunk",
    "read_chunks",
    "split_intervals",
    "write_chunk",
    "write_into",
]
