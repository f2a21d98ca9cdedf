"""The CMU-GPR layout: stamps as exact integers, folder names, the documented columns."""

from __future__ import annotations

import numpy as np
import pytest

from bag_convert import schema
from bag_convert.errors import DataError, FolderNameError


@pytest.mark.parametrize(
    ("text", "t_ns"),
    [
        ("1611959921.603359937", 1_611_959_921_603_359_937),
        ("1611959921.6", 1_611_959_921_600_000_000),
        ("1611959921", 1_611_959_921_000_000_000),
        ("1611959921.", 1_611_959_921_000_000_000),
        ("1611959921.6033599379999", 1_611_959_921_603_359_937),
        (" 12.000000001 ", 12_000_000_001),
        ("-0.5", -500_000_000),
        ("1.611959921603359937e+09", 1_611_959_921_603_359_937),
        ("1.6e9", 1_600_000_000_000_000_000),
    ],
)
def test_stamp_text_becomes_exact_nanoseconds(text: str, t_ns: int) -> None:
    assert schema.parse_stamp_ns(text) == t_ns


def test_a_float_would_have_rounded_the_same_stamp() -> None:
    text = "1611959921.603359937"
    assert int(round(float(text) * 1e9)) != schema.parse_stamp_ns(text)


@pytest.mark.parametrize("text", ["abc", "", "1.2.3", "nan", "inf", "1e", "0x10"])
def test_stamps_that_are_not_finite_numbers_are_rejected(text: str) -> None:
    with pytest.raises(ValueError):
        schema.parse_stamp_ns(text)


@pytest.mark.parametrize("t_ns", [0, 5, 999_999_999, 1_611_959_921_603_359_937, -1, -1_500_000_000])
def test_formatted_stamps_parse_back_to_the_same_integer(t_ns: int) -> None:
    text = schema.format_stamp(t_ns)
    assert len(text.split(".")[1]) == 9
    assert schema.parse_stamp_ns(text) == t_ns


def test_stamps_are_written_with_nine_decimals() -> None:
    assert schema.format_stamp(12_000_000_500) == "12.000000500"


def test_folder_names_round_trip_through_parse_and_format() -> None:
    name = schema.format_folder_name(1_611_959_921_603_359_937, "nsh_b")
    assert name == "1611959921-603359937-nsh_b-cmu-gpr"
    parsed = schema.parse_folder_name(name)
    assert (parsed.time_s, parsed.time_ns, parsed.site) == (1611959921, 603359937, "nsh_b")
    assert parsed.start_t_ns == 1_611_959_921_603_359_937
    assert str(parsed) == name


def test_real_cmu_gpr_folder_names_parse() -> None:
    assert schema.parse_folder_name("1612204529-582686901-smith-cmu-gpr").site == "smith"
    assert schema.parse_folder_name("1613063708-82686901-gates_g-cmu-gpr").time_ns == 82686901


@pytest.mark.parametrize(
    "name",
    ["1611959921-603359937-nsh_b", "x-603359937-nsh_b-cmu-gpr", "1-2-NSH-cmu-gpr", "1-1000000000-a-cmu-gpr"],
)
def test_bad_folder_names_raise_folder_name_error(name: str) -> None:
    with pytest.raises(FolderNameError, match="cmu-gpr|10\\^9"):
        schema.parse_folder_name(name)
    assert issubclass(FolderNameError, DataError)


def test_the_four_files_have_the_documented_column_counts() -> None:
    names = [s.filename for s in schema.FILES]
    assert names == ["gpr_meas.csv", "imu_meas.csv", "we_odom.csv", "ts_meas.csv"]
    assert [s.n_columns for s in schema.FILES] == [202, 11, 2, 4]
    assert schema.IMU.header == "t_stamp,a_x,a_y,a_z,g_x,g_y,g_z,w,x,y,z"
    assert schema.GPR.column_name(2) == "amp_1" and schema.GPR.column_name(202) == "amp_201"
    assert schema.GPR.column_name(203) == "extra"


def test_counts_convert_to_millivolts_as_the_manufacturer_specifies() -> None:
    np.testing.assert_allclose(schema.counts_to_mv(np.array([32767, -32767, 0])), [50.0, -50.0, 0.0])
