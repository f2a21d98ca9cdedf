"""Reading and writing CMU-GPR folders: round trips, foreign writers, and every kind of bad row."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from bag_convert import schema
from bag_convert.csv_io import (
    drop_summary,
    iter_file_chunks,
    read_gpr,
    read_sequence,
    read_total_station,
    read_wheel,
    write_sequence,
)
from bag_convert.errors import BadRowError, DataError, EmptyFileError, MissingFileError, OutputExistsError
from bag_convert.tables import CmuGprSequence, GprTable, ImuTable, TotalStationTable, WheelTable

T0_NS = 1_613_063_708_123_456_789
NAME = f"{T0_NS // 10**9}-{T0_NS % 10**9}-nsh_h-cmu-gpr"


def make_sequence(n: int = 12, seed: int = 3) -> CmuGprSequence:
    """A small sequence with stamps a float could not hold and values at the written precision."""
    rng = np.random.default_rng(seed)
    t = T0_NS + np.arange(n) * 50_000_001
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return CmuGprSequence(
        name=NAME,
        site="nsh_h",
        gpr=GprTable(t, rng.integers(-32768, 32768, (n, 201))),
        imu=ImuTable(t + 7, rng.normal(0, 1, (n, 3)) + [0, 0, 9.81], rng.normal(0, 0.1, (n, 3)), q),
        wheel=WheelTable(t + 11, np.cumsum(rng.uniform(-0.01, 0.03, n))),
        total_station=TotalStationTable(t[::2] + 13, rng.normal(0, 5, (len(t[::2]), 3))),
    )


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    return write_sequence(make_sequence(), tmp_path)


def edit_line(path: Path, line: int, edit) -> None:
    lines = path.read_text().split("\n")
    lines[line - 1] = edit(lines[line - 1])
    path.write_text("\n".join(lines))


def set_field(path: Path, line: int, column: int, text: str) -> None:
    def edit(row: str) -> str:
        fields = row.split(",")
        fields[column - 1] = text
        return ",".join(fields)

    edit_line(path, line, edit)


def files_of(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


# -- round trips --------------------------------------------------------------------------------


def test_read_returns_typed_arrays_with_exact_stamps(folder: Path) -> None:
    seq = read_sequence(folder)
    ref = make_sequence()
    assert seq.name == NAME and seq.site == "nsh_h" and seq.dropped == []
    assert seq.gpr.t_ns.dtype == np.int64 and seq.gpr.counts.dtype == np.int16
    np.testing.assert_array_equal(seq.gpr.t_ns, ref.gpr.t_ns)
    np.testing.assert_array_equal(seq.gpr.counts, ref.gpr.counts)
    np.testing.assert_allclose(seq.imu.accel_mps2, ref.imu.accel_mps2, atol=5e-7)
    np.testing.assert_allclose(seq.imu.orient_wxyz, ref.imu.orient_wxyz, atol=5e-8)
    np.testing.assert_allclose(seq.wheel.dist_m, ref.wheel.dist_m, atol=5e-7)
    np.testing.assert_array_equal(seq.total_station.t_ns, ref.total_station.t_ns)
    assert seq.start_t_ns == T0_NS


def test_read_then_write_reproduces_every_file_byte_for_byte(folder: Path, tmp_path: Path) -> None:
    again = write_sequence(read_sequence(folder), tmp_path / "again")
    assert files_of(again) == files_of(folder)


def test_written_files_load_with_the_cmu_gpr_utilities_genfromtxt_call(folder: Path) -> None:
    ref = make_sequence()
    gpr = np.genfromtxt(folder / "gpr_meas.csv", delimiter=",", skip_header=1)
    imu = np.genfromtxt(folder / "imu_meas.csv", delimiter=",", skip_header=1)
    we = np.genfromtxt(folder / "we_odom.csv", delimiter=",", skip_header=1)
    ts = np.genfromtxt(folder / "ts_meas.csv", delimiter=",", skip_header=1)
    assert gpr.shape == (12, 202) and imu.shape == (12, 11) and we.shape == (12, 2) and ts.shape == (6, 4)
    np.testing.assert_array_equal(gpr[:, 1:], ref.gpr.counts)
    np.testing.assert_allclose(gpr[:, 0], ref.gpr.t_ns / 1e9, rtol=0, atol=1e-6)


def test_a_folder_written_with_plain_numpy_savetxt_loads(tmp_path: Path) -> None:
    ref = make_sequence()
    folder = tmp_path / NAME
    folder.mkdir()
    for spec, table in zip(schema.FILES, ref.tables().values(), strict=True):
        rows = np.column_stack([table.t_ns / 1e9, table.values()])
        np.savetxt(folder / spec.filename, rows, delimiter=",", header=spec.header, comments="")
    seq = read_sequence(folder)
    np.testing.assert_array_equal(seq.gpr.counts, ref.gpr.counts)
    np.testing.assert_allclose(seq.gpr.t_ns, ref.gpr.t_ns, rtol=0, atol=1000)  # float seconds: µs
    np.testing.assert_allclose(seq.imu.gyro_radps, ref.imu.gyro_radps, rtol=1e-15)
    np.testing.assert_allclose(seq.total_station.pos_m, ref.total_station.pos_m, rtol=1e-15)
    assert seq.dropped == []


def test_windows_line_ends_blank_lines_and_a_missing_final_newline_are_accepted(folder: Path) -> None:
    path = folder / "we_odom.csv"
    text = path.read_text()
    lines = text.rstrip("\n").split("\n")
    path.write_bytes(("\r\n".join(lines[:5]) + "\r\n\r\n" + "\n".join(lines[5:])).encode())
    np.testing.assert_array_equal(read_wheel(path).t_ns, make_sequence().wheel.t_ns)


def test_streaming_chunks_hold_the_same_rows_as_one_read(folder: Path) -> None:
    chunks = list(iter_file_chunks(folder / "gpr_meas.csv", schema.GPR, chunk_rows=5))
    assert [len(c) for c in chunks] == [5, 5, 2]
    whole = read_gpr(folder / "gpr_meas.csv")
    np.testing.assert_array_equal(np.concatenate([c.counts for c in chunks]), whole.counts)


def test_a_stamp_going_backwards_across_chunks_is_still_caught(folder: Path) -> None:
    path = folder / "gpr_meas.csv"
    set_field(path, 7, 1, schema.format_stamp(T0_NS))
    with pytest.raises(BadRowError, match=re.escape(f"{path}:7: column 1 (t_stamp)")):
        list(iter_file_chunks(path, schema.GPR, chunk_rows=5))


def test_a_header_only_total_station_file_is_an_empty_table(folder: Path) -> None:
    (folder / "ts_meas.csv").write_text(schema.TOTAL_STATION.header + "\n")
    ts = read_total_station(folder / "ts_meas.csv")
    assert len(ts) == 0 and ts.pos_m.shape == (0, 3)


def test_writing_over_an_existing_sequence_needs_overwrite(folder: Path) -> None:
    with pytest.raises(OutputExistsError):
        write_sequence(make_sequence(), folder.parent)
    assert write_sequence(make_sequence(), folder.parent, overwrite=True) == folder


def test_writing_plain_tables_needs_a_valid_name(tmp_path: Path) -> None:
    tables = make_sequence().tables()
    with pytest.raises(DataError, match="name is required"):
        write_sequence(tables, tmp_path)
    with pytest.raises(DataError, match="cmu-gpr"):
        write_sequence(tables, tmp_path, name="not-a-sequence")
    assert write_sequence(tables, tmp_path, name=NAME).name == NAME


def test_tables_reject_wrong_shapes_and_non_int16_counts() -> None:
    t = np.arange(3, dtype=np.int64)
    with pytest.raises(DataError, match="counts"):
        GprTable(t, np.zeros((3, 200)))
    with pytest.raises(DataError, match="int16"):
        GprTable(t, np.full((3, 201), 40000))
    with pytest.raises(DataError, match="accel_mps2"):
        ImuTable(t, np.zeros((3, 2)), np.zeros((3, 3)), np.zeros((3, 4)))
    with pytest.raises(DataError, match="t_ns"):
        WheelTable(t.astype(float), np.zeros(3))


# -- bad input ----------------------------------------------------------------------------------

# (file, line, how to break it, the documented message after "path:line: ")
BAD_ROWS = [
    ("imu_meas.csv", 4, lambda p, n: edit_line(p, n, lambda r: r.rsplit(",", 1)[0]),
     "column 11 (z): row has 10 columns, expected 11"),
    ("we_odom.csv", 3, lambda p, n: set_field(p, n, 2, "abc"), "column 2 (dist_x): 'abc' is not a number"),
    ("ts_meas.csv", 3, lambda p, n: set_field(p, n, 3, "nan"), "column 3 (p_y): 'nan' is not finite"),
    ("imu_meas.csv", 5, lambda p, n: set_field(p, n, 7, "-inf"), "column 7 (g_z): '-inf' is not finite"),
    ("gpr_meas.csv", 4, lambda p, n: set_field(p, n, 1, schema.format_stamp(T0_NS)),
     f"column 1 (t_stamp): stamp {schema.format_stamp(T0_NS)} is not after the previous row's"),
    ("gpr_meas.csv", 3, lambda p, n: edit_line(p, n, lambda r: r.rsplit(",", 1)[0]),
     "column 202 (amp_201): trace has 200 samples, expected 201"),
    ("gpr_meas.csv", 6, lambda p, n: set_field(p, n, 50, "40000"),
     "column 50 (amp_49): '40000' is not an int16 count"),
    ("gpr_meas.csv", 6, lambda p, n: set_field(p, n, 9, "1.5"),
     "column 9 (amp_8): '1.5' is not an int16 count"),
    ("we_odom.csv", 8, lambda p, n: set_field(p, n, 1, "12:30"),
     "column 1 (t_stamp): stamp '12:30' is not a number"),
    ("ts_meas.csv", 2, lambda p, n: set_field(p, n, 4, ""), "column 4 (p_z): empty field"),
]


def _truncate_last_line(path: Path, line: int) -> None:
    text = path.read_text().rstrip("\n")
    path.write_text(text[: text.rindex(",") - 3])


BAD_ROWS.append(("gpr_meas.csv", 13, lambda p, n: _truncate_last_line(p, n), "truncated last line"))


@pytest.mark.parametrize(("filename", "line", "breaker", "message"), BAD_ROWS)
def test_a_bad_row_fails_the_read_naming_file_line_column_and_reason(
    folder: Path, filename: str, line: int, breaker, message: str
) -> None:
    path = folder / filename
    breaker(path, line)
    with pytest.raises(BadRowError) as info:
        read_sequence(folder)
    assert str(info.value).startswith(f"{path}:{line}: ")
    assert message in str(info.value)
    assert info.value.bad_row.line == line


@pytest.mark.parametrize(("filename", "line", "breaker", "message"), BAD_ROWS)
def test_skip_bad_drops_exactly_the_bad_row_and_says_why(
    folder: Path, filename: str, line: int, breaker, message: str
) -> None:
    path = folder / filename
    spec = next(s for s in schema.FILES if s.filename == filename)
    before = getattr(read_sequence(folder), spec.key)
    breaker(path, line)
    seq = read_sequence(folder, skip_bad=True)
    assert [(r.file, r.line) for r in seq.dropped] == [(str(path), line)]
    assert message in str(seq.dropped[0])
    after = getattr(seq, spec.key)
    np.testing.assert_array_equal(after.t_ns, np.delete(before.t_ns, line - 2))
    np.testing.assert_array_equal(after.values(), np.delete(before.values(), line - 2, axis=0))
    assert drop_summary(seq.dropped).startswith(f"dropped 1 bad row(s): 1 in {filename}")


def test_skip_bad_drops_several_rows_and_counts_them_by_kind(folder: Path) -> None:
    path = folder / "imu_meas.csv"
    set_field(path, 3, 2, "x")
    set_field(path, 6, 5, "nan")
    set_field(path, 9, 1, schema.format_stamp(T0_NS))
    seq = read_sequence(folder, skip_bad=True)
    assert [r.line for r in seq.dropped] == [3, 6, 9]
    assert len(seq.imu) == 9
    assert drop_summary(seq.dropped) == (
        "dropped 3 bad row(s): 3 in imu_meas.csv (not_finite: 1, number: 1, stamp_order: 1)"
    )


def test_an_empty_file_is_an_error_naming_the_file(folder: Path) -> None:
    path = folder / "imu_meas.csv"
    path.write_text("")
    with pytest.raises(EmptyFileError, match=re.escape(f"{path}:1: empty file")):
        read_sequence(folder)


def test_a_header_only_trace_file_is_an_error(folder: Path) -> None:
    path = folder / "gpr_meas.csv"
    path.write_text(schema.GPR.header + "\n")
    with pytest.raises(EmptyFileError, match=re.escape(f"{path}:2: no data rows")):
        read_sequence(folder, skip_bad=True)


def test_a_file_whose_rows_are_all_bad_is_an_error_even_with_skip_bad(folder: Path) -> None:
    path = folder / "we_odom.csv"
    path.write_text(schema.WHEEL.header + "\n" + "1.0,abc\n2.0,def\n")
    with pytest.raises(EmptyFileError, match="all 2 data rows are bad"):
        read_sequence(folder, skip_bad=True)


def test_a_missing_file_is_an_error_naming_it(folder: Path) -> None:
    (folder / "ts_meas.csv").unlink()
    with pytest.raises(MissingFileError, match=re.escape(str(folder / "ts_meas.csv"))):
        read_sequence(folder)


def test_a_missing_folder_or_a_badly_named_one_is_an_error(tmp_path: Path, folder: Path) -> None:
    with pytest.raises(MissingFileError):
        read_sequence(tmp_path / "nowhere")
    renamed = folder.rename(tmp_path / "my-sequence")
    with pytest.raises(DataError, match="not a CMU-GPR folder name"):
        read_sequence(renamed)
