"""The exception family of bag_convert: everything wrong with a CMU-GPR folder or file.

Every error names the file; a bad row also names its line, column and the reason, in the
form ``path:line: column C (name): reason`` so a person can jump to it in an editor.
"""

from __future__ import annotations

from dataclasses import dataclass

from gpr_common.errors import GprLocError


class DataError(GprLocError):
    """Root of bag_convert's errors: a sequence folder or one of its files is unusable."""


class MissingFileError(DataError, FileNotFoundError):
    """A file or folder the CMU-GPR layout requires does not exist."""


class EmptyFileError(DataError):
    """A file has no header line, or no data rows where rows are required."""


class FolderNameError(DataError):
    """A folder name is not ``<time_s>-<time_ns>-<site>-cmu-gpr``."""


class OutputExistsError(DataError, FileExistsError):
    """A writer was asked to write over an existing sequence without ``overwrite``."""


@dataclass(frozen=True)
class BadRow:
    """One rejected data row: where it is (1-based line and column) and why it was rejected."""

    file: str
    line: int
    column: int
    column_name: str
    reason: str
    kind: str = "invalid"
    """A short category for summaries: columns, number, not_finite, count_range, stamp_order."""

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: column {self.column} ({self.column_name}): {self.reason}"


class BadRowError(DataError):
    """A data row failed validation; ``bad_row`` says where and why."""

    def __init__(self, bad_row: BadRow) -> None:
        super().__init__(str(bad_row))
        self.bad_row = bad_row
