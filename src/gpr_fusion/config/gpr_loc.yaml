# gpr-loc parameters: one section per node, ROS 2 --params-file format.
# Generated from the node configs by `gpr-loc launch --write-params FILE`; every value is
# documented as: meaning [unit]; range; default. Start the graph with
#   gpr-loc launch --params THIS_FILE            (this machine, one process per node)
#   ros2 launch gpr_fusion gpr_loc.launch.py params:=THIS_FILE   (a real ROS 2 Jazzy install)

# gpr_preproc: raw traces -> preprocessed, overlapping B-scan pairs
gpr_preproc:
  ros__parameters:
    # samples per trace (fast-time length) [samples]; range 16..4096; default 201
    n_samples: 201
    # fast-time sample interval (5 GHz) [ns]; range 0.001..100.0; default 0.2
    sample_interval_ns: 0.2
    # amplitude of a full-scale count (32767); mV = counts / 32767 * full_scale_mv [mV]; range 1e-06..1000000.0; default 50.0
    full_scale_mv: 50.0
    # nominal trace rate, used only to state latencies in seconds [Hz]; range 0.1..10000.0; default 20.0
    nominal_trace_rate_hz: 20.0
    # a stamp step above this starts a new segment (nothing is glued across it) [s]; range 1e-06..3600.0; default 0.25
    gap_threshold_s: 0.25
    # subtract a centred moving mean trace (along the track); default false
    background_enabled: false
    # traces in the centred moving mean (odd); look-ahead (B-1)/2 [traces]; range 3..2001; default 51
    background_traces: 51
    # subtract a least-squares polynomial over each trace; default true
    dewow_enabled: true
    # degree of the dewow polynomial [-]; range 0..8; default 3
    dewow_degree: 3
    # zero-phase Butterworth filter along fast time (sosfiltfilt); default true
    butter_enabled: true
    # Butterworth response; one of bandpass|lowpass|highpass; default bandpass
    butter_kind: bandpass
    # Butterworth order (per pass) [-]; range 1..10; default 4
    butter_order: 4
    # Butterworth low cut-off (bandpass, highpass) [MHz]; range 0.001..1000000.0; default 100.0
    butter_low_mhz: 100.0
    # Butterworth high cut-off (bandpass, lowpass) [MHz]; range 0.001..1000000.0; default 1200.0
    butter_high_mhz: 1200.0
    # FIR band-pass along fast time, applied forward and backward; default true
    fir_enabled: true
    # FIR length (odd) [taps]; range 3..1001; default 101
    fir_taps: 101
    # FIR pass-band low edge [MHz]; range 0.001..1000000.0; default 200.0
    fir_low_mhz: 200.0
    # FIR pass-band high edge [MHz]; range 0.001..1000000.0; default 850.0
    fir_high_mhz: 850.0
    # window of the FIR design (scipy.signal.firwin); one of triang|hamming|hann|blackman|boxcar; default triang
    fir_window: triang
    # shift the traces so that their air wave's picked lobe lands on zero_time_sample; default true
    zero_time_enabled: true
    # trace: each trace is shifted by its own pick; segment: one shift per gap-free segment, picked on the mean of its first zero_time_traces traces (the CMU-GPR utilities apply one shift to a sequence); one of trace|segment; default segment
    zero_time_mode: segment
    # segment mode: a segment's first traces (at most window_traces, so that holding them delays no pair) whose mean trace is picked [traces]; range 1..4096; default 20
    zero_time_traces: 20
    # the lobe picked: abs_peak, the largest |x| after the first threshold crossing (it can jump between the air wave's and the ground wave's lobes); first_negative / first_positive, the first lobe of that sign (the CMU-GPR utilities put the first negative lobe at row 0); one of abs_peak|first_negative|first_positive; default first_positive
    zero_time_pick: first_positive
    # sample where the picked lobe is put [sample]; range 0..4095; default 10
    zero_time_sample: 10
    # the airwave is searched in the first this many samples [samples]; range 2..4096; default 100
    airwave_search_samples: 100
    # first sample with |x| above this fraction of the search-range maximum starts the airwave [-]; range 0.01..1.0; default 0.5
    airwave_threshold_frac: 0.5
    # the peak of |x| is taken within this many samples after that first sample [samples]; range 1..1000; default 10
    airwave_peak_samples: 10
    # spreading-and-exponential-compensation gain t^b * exp(a t); default true
    sec_enabled: true
    # SEC exponential rate a (t in samples) [1/sample]; range 0.0..1.0; default 0.03
    sec_a: 0.03
    # SEC power b [-]; range 0.0..5.0; default 0.7
    sec_b: 0.7
    # SEC gain is held flat after this sample [sample]; range 0..4095; default 80
    sec_threshold_sample: 80
    # wavelet soft-threshold denoising; default true
    wavelet_enabled: true
    # trace: each trace in 1-D with the universal threshold (wavelet_name, wavelet_level); window: each output window in 2-D with BayesShrink (wavelet_2d_name, wavelet_2d_level), as the CMU-GPR utilities denoise a B-scan, after the Gaussian; one of trace|window; default trace
    wavelet_mode: trace
    # window mode: PyWavelets wavelet; one of haar|db1|db2|db4|db6|sym4|sym6|sym8|coif2; default db1
    wavelet_2d_name: db1
    # window mode: decomposition levels [-]; range 1..10; default 3
    wavelet_2d_level: 3
    # PyWavelets wavelet; one of haar|db1|db2|db4|db6|sym4|sym6|sym8|coif2; default db4
    wavelet_name: db4
    # decomposition levels [-]; range 1..10; default 3
    wavelet_level: 3
    # multiplier on the universal threshold sigma*sqrt(2 ln n) [-]; range 0.0..10.0; default 1.0
    wavelet_threshold_scale: 1.0
    # 1-D Gaussian smoothing along the track (across traces); default true
    gauss_enabled: true
    # Gaussian sigma along the track [traces]; range 0.05..50.0; default 1.0
    gauss_sigma_traces: 1.0
    # kernel radius in sigmas: radius = int(truncate*sigma + 0.5) traces [sigma]; range 0.5..10.0; default 3.0
    gauss_truncate: 3.0
    # traces per B-scan window (W) [traces]; range 2..4096; default 64
    window_traces: 64
    # a new pair every k traces; a pair is windows k traces apart (k) [traces]; range 1..4096; default 8
    pair_step_traces: 8
    # rows (depth samples) of the output windows by linear interpolation; 0 keeps n_samples [rows]; range 0..4096; default 0
    resample_rows: 0

# gpr_saliency: HVS-Net gate decision per B-scan pair
gpr_saliency:
  ros__parameters:
    # HVS-Net weights file (.pt with manifest); empty = the shipped weights; default 
    weights: ''
    # branches of HVS-Net to use; one of hvs|hv|hs|vs; default hvs
    variant: hvs
    # decision threshold on the salient score; -1 = the one chosen on validation (manifest); range -1.0..1.0; default -1.0
    threshold: -1.0
    # torch intra-op threads [threads]; range 1..16; default 1
    num_threads: 1

# gpr_odom: GPR-OdomNet displacement of gated pairs -> forward-velocity observations
gpr_odom:
  ros__parameters:
    # GPR-OdomNet weights file (.pt with manifest); empty = the shipped weights; default 
    weights: ''
    # site whose learned wave-speed scale the network applies; empty = unknown site (blind scale); one of |gates_g|nsh_b|nsh_h; default 
    site: ''
    # estimate only pairs HVS-Net marked salient (intermittent fusion); false = every pair (continuous); default true
    gate: true
    # pairs and decisions waiting for their partner, by pair index; older ones are dropped and counted [entries]; range 1..10000; default 64
    match_buffer: 64
    # sign of the speed (a B-scan pair shows distance, not direction): the wheel encoder's displacement over the pair interval, or none (publish the unsigned speed); one of wheel|none; default wheel
    direction_source: wheel
    # wheel speeds kept for the direction look-up: at least the pair's span plus how far behind the wheel stream its handling comes, in bag time (at 10x replay a second of the nodes' lag is 10 s) [s]; range 1.0..600.0; default 60.0
    wheel_history_s: 60.0
    # torch intra-op threads [threads]; range 1..16; default 1
    num_threads: 1
    # frame of the published velocity (body frame, REP-105); default base_link
    frame_id: base_link
    # variance on the twist entries GPR does not observe (lateral, vertical, angular) [(m/s)^2 or (rad/s)^2]; range 1.0..1000000000000.0; default 1000000.0
    unobserved_variance: 1000000.0

# gpr_fusion: iSAM2 fusion of IMU, wheel encoder and GPR velocity -> /odometry
gpr_fusion:
  ros__parameters:
    # fuse GPR forward-speed observations (false: IMU + wheel encoder only); default true
    use_gpr: true
    # rotation of the IMU's axes in base_link, roll pitch yaw about fixed x y z (v_base = R v_imu); its samples are turned into base_link's [rad]; range -3.1416..3.1416; default [0.0, 0.0, 0.0]
    imu_mount_rpy_rad: [0.0, 0.0, 0.0]
    # position of the IMU in base_link: its centripetal and tangential acceleration is taken out of its samples [m]; range -5.0..5.0; default [0.0, 0.0, 0.0]
    imu_mount_xyz_m: [0.0, 0.0, 0.0]
    # position of the GPR antenna in base_link: its speed v + omega x r is turned into the body origin's [m]; range -5.0..5.0; default [0.0, 0.0, 0.0]
    gpr_antenna_xyz_m: [0.0, 0.0, 0.0]
    # frame_id the IMU messages should carry (the frame the mounting describes); a message with another is used, counted and warned about once; empty = not checked; default 
    imu_frame: ''
    # frame of the published pose (header.frame_id of /odometry and TF); default odom
    odom_frame: odom
    # body frame (child_frame_id of /odometry and TF); default base_link
    base_frame: base_link
    # broadcast the odom -> base_link transform on /tf after each update; default true
    publish_tf: true
    # the published pose (REP-105: continuous) follows the estimated motion and closes its distance to the estimate at most this fast; 0 with odom_max_correction_radps 0: publish the estimate as is (continuity.py) [m/s]; range 0.0..100.0; default 0.1
    odom_max_correction_mps: 0.1
    # the published orientation closes its angle to the estimate at most this fast [rad/s]; range 0.0..100.0; default 0.02
    odom_max_correction_radps: 0.02
    # also publish the IMU-rate prediction between updates on /odometry/imu_rate; default false
    publish_imu_rate: false
    # at an IMU-count keyframe, publish the IMU's prediction from the last solved keyframe first and solve the keyframe after it: /odometry waits for no smoother update, and the published pose takes in each solution one keyframe later (docs/DESIGN.md, section 2.11); default true
    odom_publish_before_solve: true
    # magnitude of gravity in the odom frame [m/s^2]; range 9.7..9.9; default 9.80665
    gravity_mps2: 9.80665
    # gyroscope white-noise density [rad/s/sqrt(Hz)]; range 1e-06..1.0; default 0.00228
    imu_gyro_noise_density: 0.00228
    # accelerometer white-noise density [m/s^2/sqrt(Hz)]; range 1e-06..10.0; default 0.00827
    imu_accel_noise_density: 0.00827
    # gyroscope bias random walk [rad/s^2/sqrt(Hz)]; range 1e-09..1.0; default 5.02e-05
    imu_gyro_bias_random_walk: 5.02e-05
    # accelerometer bias random walk [m/s^3/sqrt(Hz)]; range 1e-09..10.0; default 0.000133
    imu_accel_bias_random_walk: 0.000133
    # preintegration position integration noise [m/sqrt(Hz)]; range 1e-09..1.0; default 0.0001
    imu_integration_sigma: 0.0001
    # longest span one IMU sample is held for; beyond it the interval is an IMU gap [s]; range 0.001..1.0; default 0.05
    imu_max_hold_s: 0.05
    # factor on the IMU noise densities for an interval with an IMU gap; range 1.0..10000.0; default 30.0
    imu_gap_noise_scale: 30.0
    # accelerometer readings above this are rejected [m/s^2]; range 1.0..10000.0; default 160.0
    imu_max_accel_mps2: 160.0
    # gyroscope readings above this are rejected [rad/s]; range 0.1..1000.0; default 35.0
    imu_max_gyro_radps: 35.0
    # IMU samples since the last keyframe that trigger a new one (N) [samples]; range 1..10000; default 20
    keyframe_imu_samples: 20
    # time since the last keyframe (ROS clock) that triggers a new one [s]; range 0.005..5.0; default 0.25
    keyframe_timer_interval_s: 0.25
    # a keyframe interval longer than this resets the graph (must stay below the lag) [s]; range 0.01..60.0; default 2.0
    max_keyframe_gap_s: 2.0
    # fixed-lag smoother window: older keyframes are marginalised; keep it above twice the GPR latency (docs/DESIGN.md, section 2.7) [s]; range 0.1..600.0; default 8.0
    smoother_lag_s: 8.0
    # smoother stamps are floored to blocks of this length, so keyframes leave the window a block at a time (docs/DESIGN.md, section 2.7) [s]; range 0.001..60.0; default 0.5
    marginalize_block_s: 0.5
    # iSAM2 linear factorization; one of QR|CHOLESKY; default QR
    factorization: QR
    # let iSAM2 relinearize (off: every factor keeps its first linearization point; docs/DESIGN.md, section 2.7); default false
    relinearize: false
    # iSAM2 relinearizes a pose whose rotation delta exceeds this [rad]; range 0.0..10.0; default 0.1
    relinearize_rotation_rad: 0.1
    # iSAM2 relinearizes a pose whose translation delta exceeds this [m]; range 0.0..1000.0; default 10.0
    relinearize_translation_m: 10.0
    # iSAM2 relinearizes a velocity whose delta exceeds this [m/s]; range 0.0..100.0; default 1.0
    relinearize_velocity_mps: 1.0
    # iSAM2 relinearizes a bias whose delta exceeds this (rad/s and m/s^2); range 0.0..100.0; default 0.1
    relinearize_bias: 0.1
    # iSAM2 Gauss-Newton wildfire threshold: deltas below it stop the back-substitution; range 0.0..1.0; default 0.001
    wildfire_threshold: 0.001
    # iSAM2 checks for relinearization every this many updates; range 1..100; default 1
    relinearize_skip: 1
    # compute pose/twist marginal covariances after every update; default true
    compute_covariance: true
    # factor on the reported wheel-speed sigma for the forward component; range 0.01..1000.0; default 1.0
    wheel_forward_sigma_scale: 1.0
    # floor of the forward wheel-speed sigma [m/s]; range 1e-06..10.0; default 0.01
    wheel_forward_sigma_min_mps: 0.01
    # non-holonomic sigma of the lateral body velocity [m/s]; range 1e-06..10.0; default 0.05
    wheel_lateral_sigma_mps: 0.05
    # non-holonomic sigma of the vertical body velocity [m/s]; range 1e-06..10.0; default 0.05
    wheel_vertical_sigma_mps: 0.05
    # calibrate the wheel's speed scale s (its radius error) against the GPR speeds too, beside the IMU (wheel_scale_from_imu); the wheel factors use s x wheel speed (see wheel_scale.py). Off by default: it needs a GPR reader whose per-run scale bias is below the wheel's radius error, which the shipped GPR-OdomNet's is not (see docs/DESIGN.md, section 4.7); default false
    wheel_scale_state: false
    # prior sigma of the wheel scale s (mean 1): the spread of the wheel's scale error over runs (`gpr-loc calibrate scale-priors` measures it on the training split; see docs/DESIGN.md, section 4.7); range 1e-06..1.0; default 0.03
    wheel_scale_prior_sigma: 0.03
    # prior sigma of GPR's own scale error, one for all its speeds of a run (wave speed, ground; `gpr-loc calibrate scale-priors` measures it on GPR-OdomNet's validation sequences; see docs/DESIGN.md, section 4.7): however many GPR speeds agree, s moves only prior_sigma^2 / (prior_sigma^2 + this^2) of the way to them (0.26 with the defaults); 0 = GPR's scale taken as exact; range 0.0..1.0; default 0.05
    wheel_scale_gpr_bias_sigma: 0.05
    # random-walk density of the wheel scale s [1/sqrt(s)]; range 0.0..1.0; default 0.0001
    wheel_scale_random_walk: 0.0001
    # GPR windows where the wheel's mean speed is below this carry no scale information [m/s]; range 0.0..10.0; default 0.1
    wheel_scale_min_speed_mps: 0.1
    # a GPR speed further than this many sigmas from s x wheel speed does not update s (0: no gate); range 0.0..1000.0; default 3.0
    wheel_scale_gate_sigmas: 3.0
    # wheel speeds kept to compare with late GPR windows [s]; range 0.1..600.0; default 10.0
    wheel_scale_history_s: 10.0
    # a GPR speed is compared with the wheel's mean speed from this long before its window's start to this long after its end: the span of traces its pair was read from (half a B-scan window, 32 traces at 20 Hz; see wheel_scale.py) [s]; range 0.0..60.0; default 1.6
    wheel_scale_window_pad_s: 1.6
    # calibrate the wheel's speed scale s against the IMU: the change of the wheel's mean speed from one wheel_scale_imu_window_s to the next against the one the forward specific force integrates to (see speed_changes.py, wheel_scale.py); the wheel factors use s x wheel speed in every mode; default true
    wheel_scale_from_imu: true
    # length of the windows whose mean speeds are compared, two by two [s]; range 0.05..60.0; default 1.0
    wheel_scale_imu_window_s: 1.0
    # a pair of windows in which the wheel's readings or the IMU's samples are further apart than this is not used (a slip's left-out readings, a sensor that stopped) [s]; range 0.001..10.0; default 0.1
    wheel_scale_imu_max_gap_s: 0.1
    # prior sigma of the forward specific force that is no acceleration (accelerometer bias, gravity along a tilted axis), estimated with s [m/s^2]; range 1e-06..10.0; default 0.1
    wheel_scale_imu_bias_sigma: 0.1
    # random-walk density of that forward bias [m/s^2/sqrt(s)]; range 0.0..10.0; default 0.001
    wheel_scale_imu_bias_walk: 0.001
    # leave out the wheel readings of a slip, found against the IMU (see slips.py): the wheel's change of speed over wheel_slip_window_s falls short of the IMU's integrated forward acceleration by more than wheel_slip_threshold_mps; counted as wheel_slipping on /diagnostics; default true
    wheel_slip_detection: true
    # take a slip's onset back out of the graph: the readings from the start of the span that showed the slip to its detection went into wheel factors before the detector saw it; those factors are replaced in the next update by ones without them (see retraction.py); counted as wheel_retracted on /diagnostics; default true
    wheel_slip_retract: true
    # shortfall of the wheel's speed change against the IMU's that starts a slip; the slip ends when the wheel is back within half of it of the speed the IMU carried forward [m/s]; range 0.0001..10.0; default 0.08
    wheel_slip_threshold_mps: 0.08
    # span over which the wheel's and the IMU's speed changes are compared (a slip's onset takes ~0.2 s) [s]; range 0.02..10.0; default 0.3
    wheel_slip_window_s: 0.3
    # each end of that span is the mean of the wheel's readings over this (a reading's noise would start false slips) [s]; range 0.01..10.0; default 0.1
    wheel_slip_average_s: 0.1
    # a slip ends at the latest this long after its span began (the IMU's integrated speed drifts) [s]; range 0.1..60.0; default 3.5
    wheel_slip_max_s: 3.5
    # trailing mean of the forward specific force taken as its slow part (accelerometer bias, gravity along a tilted axis) and removed before integrating [s]; range 0.5..600.0; default 10.0
    wheel_slip_bias_window_s: 10.0
    # at a standstill (every wheel reading of a keyframe interval at or below still_speed_mps) the interval's mean gyro measures the gyro bias (zero angular-rate update); default true
    stationary_gyro_bias: true
    # no stationary update when the mean gyro differs from the current bias by more than this (turning in place) [rad/s]; range 0.0..10.0; default 0.02
    stationary_max_rate_radps: 0.02
    # wheel-speed variances above this are rejected [m^2/s^2]; range 1e-09..1000000.0; default 100.0
    wheel_max_variance: 100.0
    # wheel speeds above this are rejected [m/s]; range 0.1..100.0; default 10.0
    wheel_max_speed_mps: 10.0
    # factor on the reported GPR speed sigma; range 0.01..1000.0; default 1.0
    gpr_sigma_scale: 1.0
    # floor of the GPR speed sigma [m/s]; range 1e-06..10.0; default 0.005
    gpr_sigma_min_mps: 0.005
    # M-estimator on the GPR factors: a GPR speed more than gpr_robust_k sigmas off pulls with a bounded (huber) or vanishing (cauchy) force; one of none|huber|cauchy; default none
    gpr_robust_kernel: none
    # threshold of gpr_robust_kernel, in sigmas of the GPR speed; range 0.01..100.0; default 1.345
    gpr_robust_k: 1.345
    # GPR speed variances above this are rejected [m^2/s^2]; range 1e-09..1000000.0; default 100.0
    gpr_max_variance: 100.0
    # GPR speeds above this are rejected [m/s]; range 0.1..100.0; default 10.0
    gpr_max_speed_mps: 10.0
    # GPR observations spanning more than this are rejected [s]; range 0.01..600.0; default 30.0
    gpr_max_window_s: 30.0
    # GPR observations waiting for their keyframe; more are dropped; range 1..100000; default 200
    gpr_max_pending: 200
    # IMU samples averaged for gravity alignment (and the gyro bias) [samples]; range 1..100000; default 200
    init_imu_samples: 200
    # while the wheel encoder reads standstill, the start-up window grows up to this many IMU samples (a longer gyro-bias average); it closes at the first wheel motion [samples]; range 1..1000000; default 2000
    init_max_imu_samples: 2000
    # wheel speed at or below which the cart counts as standing (start-up window, stationary gyro bias) [m/s]; range 0.0..1.0; default 0.005
    still_speed_mps: 0.005
    # per-axis accel std below which the start-up window counts as static [m/s^2]; range 0.0..10.0; default 0.4
    init_static_accel_std_mps2: 0.4
    # per-axis gyro std below which the start-up window counts as static [rad/s]; range 0.0..10.0; default 0.1
    init_static_gyro_std_radps: 0.1
    # prior sigma of roll/pitch after a static alignment [rad]; range 1e-06..3.0; default 0.02
    init_tilt_sigma_rad: 0.02
    # prior sigma of roll/pitch when not static [rad]; range 1e-06..3.0; default 0.1
    init_tilt_sigma_moving_rad: 0.1
    # prior sigma of yaw (the odom frame's yaw is fixed) [rad]; range 1e-06..3.0; default 0.001
    init_yaw_sigma_rad: 0.001
    # prior sigma of the first position [m]; range 1e-06..100.0; default 0.001
    init_position_sigma_m: 0.001
    # prior sigma of the first velocity when static [m/s]; range 1e-06..10.0; default 0.02
    init_velocity_sigma_mps: 0.02
    # prior sigma of the first velocity when not static [m/s]; range 1e-06..10.0; default 0.5
    init_velocity_sigma_moving_mps: 0.5
    # static start-up: floor of the gyro-bias prior sigma, added in quadrature to the standard error of the window's mean gyro (imu_gyro_noise_density / sqrt(window)); see alignment.gyro_bias_prior_sigma [rad/s]; range 1e-09..1.0; default 0.0005
    init_gyro_bias_sigma_radps: 0.0005
    # prior sigma of the gyro bias when not static [rad/s]; range 1e-09..1.0; default 0.05
    init_gyro_bias_sigma_moving_radps: 0.05
    # prior sigma of the accelerometer bias [m/s^2]; range 1e-09..10.0; default 0.1
    init_accel_bias_sigma_mps2: 0.1
    # estimated speeds above this reset the graph [m/s]; range 0.1..1000.0; default 15.0
    sanity_max_speed_mps: 15.0
    # estimated gyro biases above this reset the graph [rad/s]; range 0.0001..100.0; default 0.5
    sanity_max_gyro_bias_radps: 0.5
    # estimated accel biases above this reset the graph [m/s^2]; range 0.001..100.0; default 3.0
    sanity_max_accel_bias_mps2: 3.0
    # a stamp or clock going back by more than this resets the graph (bag loop); less is rejected [s]; range 0.0..3600.0; default 1.0
    clock_jump_back_s: 1.0
