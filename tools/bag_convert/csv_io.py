"""Validated reading and deterministic writing of CMU-GPR CSV files and sequence folders.

Reading checks every data row: the column count (for traces: 201 samples), that every field
is a number, that values are finite (and int16 for traces), that stamps strictly increase,
and that the file is not empty or cut off. By default the first bad row raises
`BadRowError` with ``path:line: column C (name): reason``; with ``skip_bad=True`` exactly
the bad rows are left out and listed in the table's ``dropped``. Blank lines are ignored
(as ``numpy.genfromtxt`` does). The header line is skipped without being interpreted, so
files written by other tools (``numpy.savetxt``, the CMU-GPR utilities) load as well.

Writing uses the fixed formats of `schema`, so read → write reproduces a written file.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from itertools import islice
from pathlib import Path

import numpy as np

from bag_convert import schema
from bag_convert.errors import (
    BadRow,
    BadRowError,
    DataError,
    EmptyFileError,
    MissingFileError,
    OutputExistsError,
)
from bag_convert.tables import (
    TABLE_TYPES,
    CmuGprSequence,
    GprTable,
    ImuTable,
    Table,
    TotalStationTable,
    WheelTable,
)

CHUNK_ROWS = 20_000


class _Chunker:
    """Parses one file chunk by chunk, carrying the line number and the last kept stamp."""

    def __init__(self, path: Path, spec: schema.FileSpec, skip_bad: bool) -> None:
        self.path = path
        self.label = str(path)
        self.spec = spec
        self.skip_bad = skip_bad
        self.line = 1
        self.last_t_ns: int | None = None
        self.n_rows = 0
        self.n_kept = 0
        self.dropped: list[BadRow] = []

    def bad(self, line: int, column: int, reason: str, kind: str) -> BadRow:
        return BadRow(self.label, line, column, self.spec.column_name(column), reason, kind)

    def parse(self, raw_lines: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """Stamps (n,) int64 and values (n, n_values) float64 of the good rows of a chunk."""
        spec = self.spec
        bad: dict[int, BadRow] = {}
        lines: list[int] = []
        bodies: list[str] = []
        for raw in raw_lines:
            self.line += 1
            body = raw.rstrip("\r\n")
            if not body.strip():
                continue
            self.n_rows += 1
            cut = not raw.endswith("\n")
            n_cols = body.count(",") + 1
            if n_cols != spec.n_columns:
                column = n_cols + 1 if n_cols < spec.n_columns else spec.n_columns + 1
                if spec is schema.GPR:
                    reason = f"trace has {n_cols - 1} samples, expected {schema.SAMPLES_PER_TRACE}"
                else:
                    reason = f"row has {n_cols} columns, expected {spec.n_columns}"
                if cut:
                    reason = f"truncated last line (no newline at the end): {reason}"
                bad[self.line] = self.bad(self.line, column, reason, "truncated" if cut else "columns")
                continue
            lines.append(self.line)
            bodies.append(body)

        stamps = np.zeros(len(bodies), dtype=np.int64)
        ok = np.ones(len(bodies), dtype=bool)
        for i, body in enumerate(bodies):
            text = body[: body.index(",")]
            try:
                stamps[i] = schema.parse_stamp_ns(text)
            except (ValueError, OverflowError):
                bad[lines[i]] = self.bad(lines[i], 1, f"stamp {text.strip()!r} is not a number", "number")
                ok[i] = False

        values = self._values(bodies, lines, ok, bad)
        self._check_values(bodies, lines, values, ok, bad)
        self._check_order(bodies, lines, stamps, ok, bad)

        if bad:
            rows = [bad[k] for k in sorted(bad)]
            if not self.skip_bad:
                raise BadRowError(rows[0])
            self.dropped.extend(rows)
        self.n_kept += int(ok.sum())
        return stamps[ok], values[ok]

    def _values(
        self, bodies: list[str], lines: list[int], ok: np.ndarray, bad: dict[int, BadRow]
    ) -> np.ndarray:
        n_values = self.spec.n_columns - 1
        rests = [b[b.index(",") + 1 :] for b in bodies]
        if not rests:
            return np.zeros((0, n_values))
        try:
            return np.loadtxt(rests, delimiter=",", dtype=np.float64, comments=None, ndmin=2)
        except ValueError:
            pass
        values = np.zeros((len(rests), n_values))
        for i, rest in enumerate(rests):
            for j, text in enumerate(rest.split(",")):
                try:
                    values[i, j] = float(text)
                except ValueError:
                    if ok[i]:
                        reason = f"{text.strip()!r} is not a number" if text.strip() else "empty field"
                        bad[lines[i]] = self.bad(lines[i], j + 2, reason, "number")
                        ok[i] = False
                    break
        return values

    def _check_values(
        self, bodies: list[str], lines: list[int], values: np.ndarray, ok: np.ndarray, bad: dict[int, BadRow]
    ) -> None:
        finite = np.isfinite(values)
        invalid = ~finite
        kind = "not_finite"
        if self.spec.integer:
            with np.errstate(invalid="ignore"):
                out = finite & ((values != np.rint(values)) | (values < -32768) | (values > 32767))
            invalid = invalid | out
        for i in np.flatnonzero(invalid.any(axis=1) & ok):
            j = int(np.flatnonzero(invalid[i])[0])
            text = bodies[i].split(",")[j + 1].strip()
            if finite[i, j]:
                reason, kind = f"{text!r} is not an int16 count", "count_range"
            else:
                reason, kind = f"{text!r} is not finite", "not_finite"
            bad[lines[i]] = self.bad(lines[i], j + 2, reason, kind)
            ok[i] = False

    def _check_order(
        self, bodies: list[str], lines: list[int], stamps: np.ndarray, ok: np.ndarray, bad: dict[int, BadRow]
    ) -> None:
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return
        t = stamps[idx]
        first_ok = self.last_t_ns is None or t[0] > self.last_t_ns
        if first_ok and np.all(np.diff(t) > 0):
            self.last_t_ns = int(t[-1])
            return
        last = self.last_t_ns
        for i in idx.tolist():
            t_i = int(stamps[i])
            if last is not None and t_i <= last:
                text = bodies[i][: bodies[i].index(",")].strip()
                reason = f"stamp {text} is not after the previous row's {schema.format_stamp(last)}"
                bad[lines[i]] = self.bad(lines[i], 1, reason, "stamp_order")
                ok[i] = False
                continue
            last = t_i
        self.last_t_ns = last


def iter_file_chunks(
    path: str | Path, spec: schema.FileSpec, *, skip_bad: bool = False, chunk_rows: int = CHUNK_ROWS
) -> Iterator[Table]:
    """Stream one file as tables of at most ``chunk_rows`` rows each (bounded memory).

    Each chunk's ``dropped`` holds the bad rows found in it (only with ``skip_bad``). Raises
    `MissingFileError`, `EmptyFileError` (no header; fewer than ``spec.min_rows`` good rows,
    detected at the end) or `BadRowError`.
    """
    path = Path(path)
    table_type = TABLE_TYPES[spec.key]
    if not path.is_file():
        raise MissingFileError(f"{path}: missing file (the {spec.filename} of a CMU-GPR sequence)")
    chunker = _Chunker(path, spec, skip_bad)
    with open(path, encoding="utf-8", errors="replace", newline="") as f:
        if not f.readline():
            raise EmptyFileError(f"{path}:1: empty file: no header line")
        while True:
            raw = list(islice(f, chunk_rows))
            if not raw:
                break
            n_dropped = len(chunker.dropped)
            t_ns, values = chunker.parse(raw)
            yield table_type.from_values(t_ns, values, chunker.dropped[n_dropped:])
    if chunker.n_kept < spec.min_rows:
        if chunker.n_rows == 0:
            raise EmptyFileError(f"{path}:2: no data rows (only a header)")
        raise EmptyFileError(
            f"{path}: all {chunker.n_rows} data rows are bad; first: {chunker.dropped[0]}"
        )


def read_file(path: str | Path, spec: schema.FileSpec, *, skip_bad: bool = False) -> Table:
    """Read one whole file into its table (see `iter_file_chunks` for the validation)."""
    chunks = list(iter_file_chunks(path, spec, skip_bad=skip_bad))
    table_type = TABLE_TYPES[spec.key]
    dropped = tuple(row for c in chunks for row in c.dropped)
    if not chunks:
        return table_type.from_values(np.zeros(0, np.int64), np.zeros((0, spec.n_columns - 1)), dropped)
    t_ns = np.concatenate([c.t_ns for c in chunks])
    values = np.concatenate([c.values() for c in chunks])
    return table_type.from_values(t_ns, values, dropped)


def read_gpr(path: str | Path, *, skip_bad: bool = False) -> GprTable:
    """Read a ``gpr_meas.csv``: stamps and (N, 201) int16 traces."""
    return read_file(path, schema.GPR, skip_bad=skip_bad)


def read_imu(path: str | Path, *, skip_bad: bool = False) -> ImuTable:
    """Read an ``imu_meas.csv``: stamps, specific force, angular rate, orientation w x y z."""
    return read_file(path, schema.IMU, skip_bad=skip_bad)


def read_wheel(path: str | Path, *, skip_bad: bool = False) -> WheelTable:
    """Read a ``we_odom.csv``: stamps and the signed cumulative distance."""
    return read_file(path, schema.WHEEL, skip_bad=skip_bad)


def read_total_station(path: str | Path, *, skip_bad: bool = False) -> TotalStationTable:
    """Read a ``ts_meas.csv``: stamps and prism positions (a header-only file gives N = 0)."""
    return read_file(path, schema.TOTAL_STATION, skip_bad=skip_bad)


def read_sequence(folder: str | Path, *, skip_bad: bool = False) -> CmuGprSequence:
    """Read a sequence folder ``<time_s>-<time_ns>-<site>-cmu-gpr/`` with its four files."""
    folder = Path(folder)
    if not folder.is_dir():
        raise MissingFileError(f"{folder}: no such sequence folder")
    name = schema.parse_folder_name(folder.resolve().name)
    tables = {spec.key: read_file(folder / spec.filename, spec, skip_bad=skip_bad) for spec in schema.FILES}
    dropped = [row for t in tables.values() for row in t.dropped]
    return CmuGprSequence(name=str(name), site=name.site, dropped=dropped, **tables)


def drop_summary(dropped: Sequence[BadRow]) -> str:
    """One line: how many rows were dropped, per file and per kind (``''`` if none)."""
    if not dropped:
        return ""
    per_file = Counter(Path(r.file).name for r in dropped)
    kinds = Counter(r.kind for r in dropped)
    files = ", ".join(f"{n} in {f}" for f, n in sorted(per_file.items()))
    why = ", ".join(f"{k}: {n}" for k, n in sorted(kinds.items()))
    return f"dropped {len(dropped)} bad row(s): {files} ({why})"


# -- writing -----------------------------------------------------------------------------------


def format_table(table: Table) -> str:
    """The whole file text of a table: header, one row per sample, ``\\n`` line ends."""
    spec = table.spec
    stamps = [schema.format_stamp(t) for t in table.t_ns.tolist()]
    values = table.values()
    if spec.integer:
        rows = [f"{s},{','.join(map(str, v))}\n" for s, v in zip(stamps, values.tolist(), strict=True)]
    else:
        if values.size and not np.all(np.isfinite(values)):
            raise DataError(f"{spec.filename}: cannot write non-finite values")
        fmt = "%s," + ",".join(spec.value_formats) + "\n"
        rows = [fmt % (s, *v) for s, v in zip(stamps, values.tolist(), strict=True)]
    if table.t_ns.size > 1 and not np.all(np.diff(table.t_ns) > 0):
        raise DataError(f"{spec.filename}: stamps must strictly increase")
    return spec.header + "\n" + "".join(rows)


def write_table(path: str | Path, table: Table) -> Path:
    """Write one table to ``path`` (its file format is the table's `schema.FileSpec`)."""
    path = Path(path)
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write(format_table(table))
    return path


def write_sequence(
    seq_or_tables: CmuGprSequence | Mapping[str, Table],
    out_dir: str | Path,
    *,
    name: str | None = None,
    overwrite: bool = False,
) -> Path:
    """Write a sequence as ``out_dir/<name>/`` with its four CSV files; returns that folder.

    ``seq_or_tables`` is a `CmuGprSequence` (its ``name`` is used unless ``name`` is given)
    or a mapping with the keys ``gpr``, ``imu``, ``wheel``, ``total_station`` (then ``name``
    is required). ``name`` must be a valid folder name. An existing folder is an error
    unless ``overwrite``.
    """
    if isinstance(seq_or_tables, CmuGprSequence):
        tables: Mapping[str, Table] = seq_or_tables.tables()
        name = name or seq_or_tables.name
    else:
        tables = seq_or_tables
        missing = sorted({s.key for s in schema.FILES} - set(tables))
        if missing:
            raise DataError(f"write_sequence: missing table(s) {', '.join(missing)}")
        if name is None:
            raise DataError("write_sequence: a name is required when writing plain tables")
    schema.parse_folder_name(name)
    folder = Path(out_dir) / name
    if folder.exists() and not overwrite:
        raise OutputExistsError(f"{folder}: already exists (pass overwrite to replace it)")
    folder.mkdir(parents=True, exist_ok=True)
    for spec in schema.FILES:
        table = tables[spec.key]
        if table.spec is not spec:
            raise DataError(f"write_sequence: table {spec.key!r} is a {type(table).__name__}")
        write_table(folder / spec.filename, table)
    return folder
