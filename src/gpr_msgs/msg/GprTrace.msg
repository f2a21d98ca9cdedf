# One GPR A-scan (trace) as the radar digitised it.
# header.stamp: acquisition time of the trace; header.frame_id: the antenna frame (e.g. gpr_link).
std_msgs/Header header

# Raw amplitudes in ADC counts, fast-time order (sample 0 = start of the receive window).
# Noggin 500 in CMU-GPR: 201 samples.
int16[] samples

# Time between two samples of the trace [s] (CMU-GPR: 2.0e-10, i.e. 5 GHz sampling).
float64 sample_interval_s

# Factor from counts to millivolts: mV = counts * counts_to_mv (CMU-GPR: 50 / 32767).
float64 counts_to_mv
