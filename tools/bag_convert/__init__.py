"""bag_convert: the CMU-GPR folder format (schema, validated reader, writer) and, later, CSV → rosbag2.

The public names for reading and writing sequences::

    from bag_convert import read_sequence, write_sequence
    seq = read_sequence("data/1611959921-603359937-nsh_b-cmu-gpr", skip_bad=True)
    seq.gpr.counts        # (N, 201) int16
"""

from bag_convert.csv_io import (
    drop_summary,
    format_table,
    iter_file_chunks,
    read_file,
    read_gpr,
    read_imu,
    read_sequence,
    read_total_station,
    read_wheel,
    write_sequence,
    write_table,
)
from bag_convert.errors import (
    BadRow,
    BadRowError,
    DataError,
    EmptyFileError,
    FolderNameError,
    MissingFileError,
    OutputExistsError,
)
from bag_convert.tables import CmuGprSequence, GprTable, ImuTable, TotalStationTable, WheelTable

__all__ = [
    "BadRow",
    "BadRowError",
    "CmuGprSequence",
    "DataError",
    "EmptyFileError",
    "FolderNameError",
    "GprTable",
    "ImuTable",
    "MissingFileError",
    "OutputExistsError",
    "TotalStationTable",
    "WheelTable",
    "drop_summary",
    "format_table",
    "iter_file_chunks",
    "read_file",
    "read_gpr",
    "read_imu",
    "read_sequence",
    "read_total_station",
    "read_wheel",
    "write_sequence",
    "write_table",
]
