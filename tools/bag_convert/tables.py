"""Typed, shape-checked arrays for the four CMU-GPR files and for a whole sequence.

Stamps are int64 nanoseconds. Each table converts to and from the float matrix of its
file's value columns (`values`, `from_values`), which is what the CSV reader and writer see.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from bag_convert import schema
from bag_convert.errors import BadRow, DataError


def _stamps(t_ns: np.ndarray, what: str) -> np.ndarray:
    t = np.asarray(t_ns)
    if t.ndim != 1 or not np.issubdtype(t.dtype, np.integer):
        raise DataError(f"{what}: t_ns must be a 1-D integer array of nanoseconds, got {t.dtype} {t.shape}")
    return t.astype(np.int64, copy=False)


def _matrix(a: np.ndarray, n: int, cols: int | None, what: str, dtype: type = np.float64) -> np.ndarray:
    arr = np.asarray(a, dtype=dtype)
    shape = (n,) if cols is None else (n, cols)
    if arr.shape != shape:
        raise DataError(f"{what}: expected shape {shape}, got {arr.shape}")
    return arr


@dataclass(frozen=True, eq=False)
class GprTable:
    """GPR traces: ``t_ns`` (N,) int64, ``counts`` (N, 201) int16 raw amplitudes."""

    spec: ClassVar[schema.FileSpec] = schema.GPR
    t_ns: np.ndarray
    counts: np.ndarray
    dropped: tuple[BadRow, ...] = ()

    def __post_init__(self) -> None:
        t = _stamps(self.t_ns, "gpr")
        counts = np.asarray(self.counts)
        if counts.shape != (t.size, schema.SAMPLES_PER_TRACE):
            raise DataError(f"gpr: counts must be ({t.size}, {schema.SAMPLES_PER_TRACE}), got {counts.shape}")
        if counts.dtype != np.int16:
            if np.issubdtype(counts.dtype, np.floating) and not np.all(counts == np.rint(counts)):
                raise DataError("gpr: counts must be integers")
            if counts.size and (counts.min() < -32768 or counts.max() > 32767):
                raise DataError("gpr: counts outside the int16 range")
            counts = counts.astype(np.int16)
        object.__setattr__(self, "t_ns", t)
        object.__setattr__(self, "counts", counts)

    def __len__(self) -> int:
        return int(self.t_ns.size)

    def values(self) -> np.ndarray:
        """The value columns as in the file, (N, 201) int16."""
        return self.counts

    @classmethod
    def from_values(cls, t_ns: np.ndarray, values: np.ndarray, dropped: Sequence[BadRow] = ()) -> GprTable:
        """From stamps (N,) and the file's value columns (N, 201) (validated integers)."""
        return cls(t_ns, np.asarray(values).astype(np.int16), tuple(dropped))


@dataclass(frozen=True, eq=False)
class ImuTable:
    """IMU samples: ``accel_mps2`` (N, 3) specific force and ``gyro_radps`` (N, 3) in the body
    frame (FLU, REP-145: +g on z at rest), ``orient_wxyz`` (N, 4) the IMU's orientation output."""

    spec: ClassVar[schema.FileSpec] = schema.IMU
    t_ns: np.ndarray
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    orient_wxyz: np.ndarray
    dropped: tuple[BadRow, ...] = ()

    def __post_init__(self) -> None:
        t = _stamps(self.t_ns, "imu")
        object.__setattr__(self, "t_ns", t)
        object.__setattr__(self, "accel_mps2", _matrix(self.accel_mps2, t.size, 3, "imu accel_mps2"))
        object.__setattr__(self, "gyro_radps", _matrix(self.gyro_radps, t.size, 3, "imu gyro_radps"))
        object.__setattr__(self, "orient_wxyz", _matrix(self.orient_wxyz, t.size, 4, "imu orient_wxyz"))

    def __len__(self) -> int:
        return int(self.t_ns.size)

    def values(self) -> np.ndarray:
        """The value columns as in the file, (N, 10) float64."""
        return np.hstack([self.accel_mps2, self.gyro_radps, self.orient_wxyz])

    @classmethod
    def from_values(cls, t_ns: np.ndarray, values: np.ndarray, dropped: Sequence[BadRow] = ()) -> ImuTable:
        """From stamps (N,) and the file's value columns (N, 10)."""
        v = np.asarray(values, dtype=np.float64)
        return cls(
            t_ns,
            v[:, schema.IMU_ACCEL],
            v[:, schema.IMU_GYRO],
            v[:, schema.IMU_ORIENT_WXYZ],
            tuple(dropped),
        )


@dataclass(frozen=True, eq=False)
class WheelTable:
    """Wheel encoder: ``dist_m`` (N,) signed cumulative distance traversed."""

    spec: ClassVar[schema.FileSpec] = schema.WHEEL
    t_ns: np.ndarray
    dist_m: np.ndarray
    dropped: tuple[BadRow, ...] = ()

    def __post_init__(self) -> None:
        t = _stamps(self.t_ns, "wheel")
        object.__setattr__(self, "t_ns", t)
        object.__setattr__(self, "dist_m", _matrix(self.dist_m, t.size, None, "wheel dist_m"))

    def __len__(self) -> int:
        return int(self.t_ns.size)

    def values(self) -> np.ndarray:
        """The value columns as in the file, (N, 1) float64."""
        return self.dist_m[:, None]

    @classmethod
    def from_values(cls, t_ns: np.ndarray, values: np.ndarray, dropped: Sequence[BadRow] = ()) -> WheelTable:
        """From stamps (N,) and the file's value column (N, 1)."""
        return cls(t_ns, np.asarray(values, dtype=np.float64)[:, 0], tuple(dropped))


@dataclass(frozen=True, eq=False)
class TotalStationTable:
    """Total station: ``pos_m`` (N, 3) prism position in the world (site) frame; N may be 0."""

    spec: ClassVar[schema.FileSpec] = schema.TOTAL_STATION
    t_ns: np.ndarray
    pos_m: np.ndarray
    dropped: tuple[BadRow, ...] = ()

    def __post_init__(self) -> None:
        t = _stamps(self.t_ns, "total_station")
        object.__setattr__(self, "t_ns", t)
        object.__setattr__(self, "pos_m", _matrix(self.pos_m, t.size, 3, "total_station pos_m"))

    def __len__(self) -> int:
        return int(self.t_ns.size)

    def values(self) -> np.ndarray:
        """The value columns as in the file, (N, 3) float64."""
        return self.pos_m

    @classmethod
    def from_values(
        cls, t_ns: np.ndarray, values: np.ndarray, dropped: Sequence[BadRow] = ()
    ) -> TotalStationTable:
        """From stamps (N,) and the file's value columns (N, 3)."""
        return cls(t_ns, np.asarray(values, dtype=np.float64).reshape(-1, 3), tuple(dropped))


Table = GprTable | ImuTable | WheelTable | TotalStationTable
TABLE_TYPES: dict[str, type] = {
    "gpr": GprTable,
    "imu": ImuTable,
    "wheel": WheelTable,
    "total_station": TotalStationTable,
}
"""Table class per `schema.FileSpec.key`."""


@dataclass(frozen=True, eq=False)
class CmuGprSequence:
    """One CMU-GPR sequence: its folder ``name``, its ``site`` and the four tables.

    ``dropped`` lists the rows a ``skip_bad`` read left out, in file order (empty otherwise).
    """

    name: str
    site: str
    gpr: GprTable
    imu: ImuTable
    wheel: WheelTable
    total_station: TotalStationTable
    dropped: list[BadRow] = field(default_factory=list)

    @property
    def start_t_ns(self) -> int:
        """The recording start encoded in the folder name."""
        return schema.parse_folder_name(self.name).start_t_ns

    def tables(self) -> dict[str, Table]:
        """The four tables by `schema.FileSpec.key`."""
        return {"gpr": self.gpr, "imu": self.imu, "wheel": self.wheel, "total_station": self.total_station}
