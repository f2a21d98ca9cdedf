"""TUM trajectory files (`stamp x y z qx qy qz qw`, one pose a line) from recorded bags.

evo and most SLAM evaluation tools read this format. Stamps are the messages' header stamps in
seconds with 9 decimals. A position-only topic (the total station) gets the identity rotation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bag_convert.replay import open_bag

POSE_TYPES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PointStamped", "geometry_msgs/msg/PoseStamped")


def write_tum(path: Path, t_ns: np.ndarray, p_m: np.ndarray, quat_xyzw: np.ndarray) -> Path:
    """Write N poses: t_ns (N,), p_m (N,3), quat_xyzw (N,4)."""
    with open(path, "w") as f:
        for t, p, q in zip(np.asarray(t_ns).tolist(), np.asarray(p_m).tolist(), np.asarray(quat_xyzw).tolist(),
                           strict=True):
            s, ns = divmod(int(t), 1_000_000_000)
            f.write(f"{s}.{ns:09d} {p[0]:.6f} {p[1]:.6f} {p[2]:.6f} {q[0]:.9f} {q[1]:.9f} {q[2]:.9f} {q[3]:.9f}\n")
    return Path(path)


def read_tum(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t_ns (N,), p_m (N,3), quat_xyzw (N,4) from a TUM file written by `write_tum`."""
    rows = [line.split() for line in Path(path).read_text().splitlines() if line and not line.startswith("#")]
    t_ns = np.array([int(r[0].split(".")[0]) * 1_000_000_000 + int(r[0].split(".")[1].ljust(9, "0")[:9])
                     for r in rows], dtype=np.int64)
    values = np.array([[float(v) for v in r[1:8]] for r in rows]).reshape(-1, 7)
    return t_ns, values[:, :3], values[:, 3:]


def topic_poses(bag: Path, topic: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Header stamps and poses of one topic of a bag (Odometry, PointStamped or PoseStamped)."""
    reader = open_bag(bag)
    try:
        conns = [c for c in reader.connections if c.topic == topic and c.msgtype in POSE_TYPES]
        t_ns, p, q = [], [], []
        for conn, _, data in reader.messages(connections=conns):
            msg = reader.deserialize(data, conn.msgtype)
            stamp = msg.header.stamp
            t_ns.append(stamp.sec * 1_000_000_000 + stamp.nanosec)
            if conn.msgtype == "geometry_msgs/msg/PointStamped":
                p.append((msg.point.x, msg.point.y, msg.point.z))
                q.append((0.0, 0.0, 0.0, 1.0))
            else:
                pose = msg.pose.pose if conn.msgtype == "nav_msgs/msg/Odometry" else msg.pose
                p.append((pose.position.x, pose.position.y, pose.position.z))
                o = pose.orientation
                q.append((o.x, o.y, o.z, o.w))
        return np.array(t_ns, dtype=np.int64), np.array(p).reshape(-1, 3), np.array(q).reshape(-1, 4)
    finally:
        reader.close()
