# TurtleBot3 Burger (ROBOTIS) with its LDS-01 lidar; no camera. Its URDF is
# turtlebot3_burger.urdf (geometry, masses, frames); every other number is here, with its
# source. Format: docs/robots.md.
name: turtlebot3_burger
base_frame: base_footprint
caster_link: caster_back_link    # the ball caster: its soft contact is the merged base's

drive:
  # ROBOTIS e-Manual, Burger specifications: maximum translational velocity 0.22 m/s,
  # maximum rotational velocity 2.84 rad/s (162.7 deg/s).
  max_linear: 0.22                # m/s
  max_angular: 2.84               # rad/s
  # nav2's velocity smoother defaults (max_accel [2.5, 0.0, 3.2]).
  max_linear_accel: 2.5           # m/s^2
  max_angular_accel: 3.2          # rad/s^2
  # DYNAMIXEL XL430-W250-T e-Manual: stall torque 1.4 N m at 11.1 V.
  wheel_max_torque: 1.4           # N m per wheel motor
  # the servo's gear train at the axle, ours: XL430 gear ratio 258.5 squared x a ~1e-8 kg m^2
  # coreless rotor (not published); docs/physics.md
  wheel_armature: 6.7e-4          # kg m^2
  # e-Manual: wheel radius 0.033 m, wheel separation 0.160 m (checked against the URDF).
  wheel_radius: 0.033             # m
  wheel_separation: 0.160         # m

odometry:
  # XL430-W250-T: contactless absolute encoder, 4096 pulses per revolution (12 bit, 0.088
  # deg); its Present Position register is 4 bytes.
  ticks_per_revolution: 4096
  encoder_bits: 32
  rate_hz: 25                     # ASSUMED: the OpenCR's odometry rate is not stated; 25 Hz
  # turtlebot3_node (ROS 2) integrates the heading from the OpenCR's IMU (odometry
  # use_imu: true). MPU-9250 datasheet: gyro rate noise spectral density 0.01 deg/s/sqrt(Hz).
  use_gyro_heading: true
  gyro_noise_density_deg: 0.01    # deg/s/sqrt(Hz)
  gyro_bias_sigma_deg: 0.005      # deg/s, ASSUMED residual bias after the start-up calibration (as the Kobuki's)

lidar:
  # LDS-01 (HLS-LFCD2) datasheet: 360 deg, 1 deg angular resolution, 300 rpm = 5 Hz,
  # sampling rate 1.8 kHz (= 360 samples per turn), range 120 to 3500 mm; accuracy
  # +-15 mm from 0.12 to 0.499 m and +-5 % from 0.5 to 3.5 m (taken as 1 sigma: a
  # conservative reading, as for the Kobuki's RPLIDAR). The ROS driver
  # (hls_lfcd_lds_driver) publishes angle_min 0, one beam per degree counter-clockwise.
  frame_id: base_scan
  angle_min_deg: 0
  angle_increment_deg: 1.0
  beam_count: 360
  rate_hz: 5
  sweep_fraction: 1.0
  samples_per_second: 1800
  range_min: 0.12                 # m
  range_max: 3.5                  # m
  noise_sigma_near: 0.015         # m, below noise_near_limit
  noise_near_limit: 0.5           # m
  noise_sigma_rel: 0.05           # of the range, from noise_near_limit on
  systematic_error: 0.0
