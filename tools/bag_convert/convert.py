"""CMU-GPR sequence folder -> rosbag2 bag (mcap or sqlite3), every valid row one message."""

from __future__ import annotations

import heapq
import shutil
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from tqdm import tqdm

from bag_convert import messages as m
from bag_convert.csv_io import read_sequence
from bag_convert.errors import DataError, OutputExistsError
from bag_convert.typestore import gpr_typestore

STORAGE = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}


@dataclass
class ConversionSummary:
    """What a conversion wrote, per topic, and which CSV rows it dropped and why."""

    bag: Path
    counts: Counter[str] = field(default_factory=Counter)
    dropped: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        out = [f"wrote {self.bag}"]
        out += [f"  {topic:<24} {m.MSGTYPES[topic]:<34} {n:>8} messages" for topic, n in self.counts.items()]
        if self.dropped:
            out.append(f"  dropped {len(self.dropped)} bad CSV rows:")
            out += [f"    {row}" for row in self.dropped[:20]]
            if len(self.dropped) > 20:
                out.append(f"    ... and {len(self.dropped) - 20} more")
        return out


def default_bag_path(seq_dir: Path) -> Path:
    """`<parent>/<sequence folder>_bag` beside the sequence (rosbags takes a `.bag` suffix for ROS 1)."""
    seq_dir = Path(seq_dir)
    return seq_dir.parent / f"{seq_dir.name}_bag"


def convert_sequence(
    seq_dir: Path,
    out: Path | None = None,
    *,
    storage: str = "mcap",
    overwrite: bool = False,
    skip_bad: bool = False,
    use_imu_orientation: bool = False,
    progress: bool = True,
) -> ConversionSummary:
    """Write one bag with /gpr/trace, /imu/data, /wheel/odometry and /ground_truth/position."""
    if storage not in STORAGE:
        raise DataError(f"storage {storage!r}: use one of {', '.join(STORAGE)}")
    out = Path(out) if out is not None else default_bag_path(Path(seq_dir))
    if out.exists():
        if not overwrite:
            raise OutputExistsError(f"{out}: already exists (use --overwrite to replace it)")
        if not (out / "metadata.yaml").is_file():
            raise OutputExistsError(f"{out}: exists and is not a rosbag2 bag; not replacing it")
        shutil.rmtree(out)
    seq = read_sequence(Path(seq_dir), skip_bad=skip_bad)
    batches = [
        m.gpr_batch(seq.gpr),
        m.imu_batch(seq.imu, use_orientation=use_imu_orientation),
        m.wheel_batch(seq.wheel),
        m.ground_truth_batch(seq.total_station),
    ]
    total = sum(len(b.t_ns) for b in batches)
    summary = ConversionSummary(bag=out, dropped=[str(row) for row in seq.dropped])
    store = gpr_typestore()
    with Writer(out, version=9, storage_plugin=STORAGE[storage]) as writer:
        connections = {topic: writer.add_connection(topic, msgtype, typestore=store)
                       for topic, msgtype in m.MSGTYPES.items()}
        merged = heapq.merge(*(zip(b.t_ns.tolist(), [b.topic] * len(b.data), b.data, strict=True) for b in batches))
        for t_ns, topic, data in tqdm(merged, total=total, unit="msg", disable=not progress, desc=out.name,
                                      leave=False, mininterval=0.5):
            writer.write(connections[topic], t_ns, data)
        summary.counts.update({b.topic: len(b.data) for b in batches})
    return summary
