"""The CMU-GPR sequence layout: the only module in gpr-loc that knows it.

A sequence is a folder ``<time_s>-<time_ns>-<site>-cmu-gpr/`` holding four CSV files. Each
has one header line, is comma separated, and starts every row with a stamp in seconds:

==================  ==========================================  =====================================
file                columns after ``t_stamp``                   units
==================  ==========================================  =====================================
``gpr_meas.csv``    ``amp_1 .. amp_201``: one trace              raw int16 counts; mV = counts/32767*50
``imu_meas.csv``    ``a_x a_y a_z``, ``g_x g_y g_z``, ``w x y z``  m/s^2 (specific force, body FLU),
                                                                rad/s, orientation quaternion w x y z
``we_odom.csv``     ``dist_x``                                  m, signed and cumulative
``ts_meas.csv``     ``p_x p_y p_z``                             m, total-station prism position
==================  ==========================================  =====================================

Stamps are handled as text and integer nanoseconds only (`parse_stamp_ns`, `format_stamp`),
never as floats, so they never drift. Values are written with the fixed formats below, so
reading a written file and writing it again reproduces it byte for byte.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation

import numpy as np

from bag_convert.errors import FolderNameError

SAMPLES_PER_TRACE = 201
SAMPLE_INTERVAL_PS = 200
"""Noggin 500: 201 samples 0.2 ns apart (5 GHz sampling, a 40 ns window)."""
COUNTS_FULL_SCALE = 32767
MV_FULL_SCALE = 50.0

STAMP_COLUMN = "t_stamp"
NS_PER_S = 1_000_000_000


def counts_to_mv(counts: np.ndarray) -> np.ndarray:
    """Raw GPR counts (any shape) to millivolts, as the manufacturer specifies."""
    return np.asarray(counts, dtype=np.float64) / COUNTS_FULL_SCALE * MV_FULL_SCALE


@dataclass(frozen=True)
class FileSpec:
    """One CSV file of a sequence: its name, its value columns (after the stamp) and their formats.

    ``value_formats`` are printf formats, one per value column; ``integer`` files hold int16
    counts; ``min_rows`` is the number of data rows a valid file must keep (the total station
    may have none: real sequences exist without ground truth).
    """

    key: str
    filename: str
    columns: tuple[str, ...]
    units: tuple[str, ...]
    value_formats: tuple[str, ...]
    integer: bool = False
    min_rows: int = 1

    @property
    def n_columns(self) -> int:
        """Columns per row, the stamp included."""
        return 1 + len(self.columns)

    @property
    def header(self) -> str:
        """The header line, without its newline."""
        return ",".join((STAMP_COLUMN, *self.columns))

    def column_name(self, column: int) -> str:
        """The name of 1-based ``column`` (1 is the stamp); ``extra`` past the last column."""
        if column == 1:
            return STAMP_COLUMN
        if 2 <= column <= self.n_columns:
            return self.columns[column - 2]
        return "extra"


GPR = FileSpec(
    key="gpr",
    filename="gpr_meas.csv",
    columns=tuple(f"amp_{i}" for i in range(1, SAMPLES_PER_TRACE + 1)),
    units=("counts",) * SAMPLES_PER_TRACE,
    value_formats=("%d",) * SAMPLES_PER_TRACE,
    integer=True,
)
IMU = FileSpec(
    key="imu",
    filename="imu_meas.csv",
    columns=("a_x", "a_y", "a_z", "g_x", "g_y", "g_z", "w", "x", "y", "z"),
    units=("m/s^2",) * 3 + ("rad/s",) * 3 + ("1",) * 4,
    value_formats=("%.6f",) * 3 + ("%.7f",) * 3 + ("%.7f",) * 4,
)
WHEEL = FileSpec(
    key="wheel",
    filename="we_odom.csv",
    columns=("dist_x",),
    units=("m",),
    value_formats=("%.6f",),
)
TOTAL_STATION = FileSpec(
    key="total_station",
    filename="ts_meas.csv",
    columns=("p_x", "p_y", "p_z"),
    units=("m",) * 3,
    value_formats=("%.4f",) * 3,
    min_rows=0,
)
FILES: tuple[FileSpec, ...] = (GPR, IMU, WHEEL, TOTAL_STATION)
"""The four files of a sequence, in the order readers and writers visit them."""

IMU_ACCEL = slice(0, 3)
IMU_GYRO = slice(3, 6)
IMU_ORIENT_WXYZ = slice(6, 10)
"""Where the groups sit among the IMU value columns (stamp excluded)."""

# -- stamps ------------------------------------------------------------------------------------

_PLAIN_STAMP = re.compile(r"\s*([+-]?)(\d+)(?:\.(\d*))?\s*")


def parse_stamp_ns(text: str) -> int:
    """Seconds as text (``"1611959921.603359937"``, ``"12"``, ``"1.6e9"``) to int nanoseconds.

    The text is split at the decimal point and the fraction padded or truncated to 9 digits,
    so no float rounding is involved. Exponent forms (what ``numpy.savetxt`` writes by
    default) are converted exactly with `decimal` and truncated towards zero. Raises
    ValueError for anything that is not a finite number.
    """
    m = _PLAIN_STAMP.fullmatch(text)
    if m is not None:
        sign, whole, frac = m.groups()
        frac = (frac or "")[:9].ljust(9, "0")
        value = int(whole) * NS_PER_S + int(frac)
        return -value if sign == "-" else value
    try:
        dec = Decimal(text.strip())
    except InvalidOperation:
        raise ValueError(f"{text!r} is not a number") from None
    if not dec.is_finite():
        raise ValueError(f"{text!r} is not finite")
    return int(dec.scaleb(9))


def format_stamp(t_ns: int) -> str:
    """Int nanoseconds to seconds text with exactly 9 decimals (``"12.000000500"``)."""
    t_ns = int(t_ns)
    sign = "-" if t_ns < 0 else ""
    s, frac = divmod(abs(t_ns), NS_PER_S)
    return f"{sign}{s}.{frac:09d}"


# -- folder names ------------------------------------------------------------------------------

FOLDER_SUFFIX = "cmu-gpr"
_FOLDER = re.compile(r"(\d+)-(\d+)-([a-z0-9_]+)-cmu-gpr")
SITES = ("gates_g", "nsh_b", "nsh_h")
"""The three sites of the paper's experiments (other CMU-GPR sites parse as well)."""


@dataclass(frozen=True)
class FolderName:
    """The parts of ``<time_s>-<time_ns>-<site>-cmu-gpr``: the recording start and the site."""

    time_s: int
    time_ns: int
    site: str

    @property
    def start_t_ns(self) -> int:
        """The recording start as int nanoseconds."""
        return self.time_s * NS_PER_S + self.time_ns

    def __str__(self) -> str:
        return f"{self.time_s}-{self.time_ns}-{self.site}-{FOLDER_SUFFIX}"


def format_folder_name(start_t_ns: int, site: str) -> str:
    """The folder name of a sequence that started at ``start_t_ns`` at ``site``."""
    if not re.fullmatch(r"[a-z0-9_]+", site):
        raise FolderNameError(f"site {site!r}: only lower-case letters, digits and '_' are allowed")
    if start_t_ns < 0:
        raise FolderNameError(f"start stamp {start_t_ns} ns is negative")
    s, ns = divmod(int(start_t_ns), NS_PER_S)
    return str(FolderName(s, ns, site))


def parse_folder_name(name: str) -> FolderName:
    """Split a folder name (the last path component) into start stamp and site."""
    m = _FOLDER.fullmatch(name)
    if m is None:
        raise FolderNameError(f"{name!r} is not a CMU-GPR folder name (<time_s>-<time_ns>-<site>-cmu-gpr)")
    time_s, time_ns, site = int(m.group(1)), int(m.group(2)), m.group(3)
    if time_ns >= NS_PER_S:
        raise FolderNameError(f"{name!r}: the nanosecond part {time_ns} is not below 10^9")
    return FolderName(time_s, time_ns, site)
