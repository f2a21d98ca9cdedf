# Two preprocessed B-scan windows of consecutive, overlapping stretches of track.
# header.stamp: stamp of the current window (time of its centre trace); header.frame_id: antenna frame.
std_msgs/Header header

# Stamp of the previous window (time of its centre trace).
builtin_interfaces/Time prev_stamp

# Increasing index of the pair in the stream; SaliencyDecision.pair_index refers to it.
uint64 pair_index

# Window shape: rows = depth (fast-time) samples, cols = traces.
uint32 rows
uint32 cols

# Median time between consecutive traces in the windows [s].
float64 trace_interval_s

# Both windows, row-major (rows x cols), preprocessed amplitudes (dimensionless after gain).
float32[] prev
float32[] curr
