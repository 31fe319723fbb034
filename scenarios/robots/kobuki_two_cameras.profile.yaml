# Kobuki + RPLIDAR A2 + two cameras, a copy of kobuki.profile.yaml (paper 001's robot) with a
# second, side-looking camera, on kobuki_two_cameras.urdf. The example of a robot with several
# cameras (docs/robots.md "cameras"); every number but the second camera's mount is the Kobuki's.
name: kobuki_two_cameras
base_frame: base_footprint
caster_link: caster_front_link   # its sprung contact (see the URDF header) is the merged base's

# FACTS: top speed about 0.7 m/s, about 180 deg/s. Accelerations: the kobuki velocity
# smoother's defaults (1.0 m/s^2, 2.0 rad/s^2).
drive:
  max_linear: 0.7                 # m/s
  max_angular: 3.141592653589793  # rad/s (pi: 180 deg/s)
  max_linear_accel: 1.0           # m/s^2
  max_angular_accel: 2.0          # rad/s^2
  wheel_max_torque: 1.0           # N m per wheel motor
  wheel_armature: 2.5e-4          # kg m^2 at the axle, as twin/urdf/kobuki.profile.yaml

# Kobuki: 2578.33 ticks per wheel revolution, 16-bit counters, core sensors at 50 Hz, and
# kobuki_node takes the heading from the on-board gyro. Gyro (L3G4200D class): noise
# density 0.03 deg/s/sqrt(Hz).
odometry:
  ticks_per_revolution: 2578.33
  encoder_bits: 16
  rate_hz: 50
  use_gyro_heading: true
  gyro_noise_density_deg: 0.03    # deg/s/sqrt(Hz)
  gyro_bias_sigma_deg: 0.005      # deg/s, residual bias after the start-up calibration

# RPLIDAR A2M8 datasheet: 360 deg, 8000 samples/s, 10 Hz -> 800 beams of 0.45 deg;
# 0.15 m to 12 m (8 m in paper 001's test); resolution < 0.5 mm below 1.5 m and < 1 % of
# the distance beyond (taken as 1 sigma = 1 % there, a conservative reading).
lidar:
  frame_id: laser_link
  angle_min_deg: -180
  angle_increment_deg: 0.45
  beam_count: 800
  rate_hz: 10
  sweep_fraction: 1.0
  range_min: 0.15
  range_max: 12.0
  noise_sigma_near: 0.0005
  noise_near_limit: 1.5
  noise_sigma_rel: 0.01
  systematic_error: 0.0
  samples_per_second: 8000

# Paper 001: 1280 x 960 at 30 frames/s. Lens not given; 70 deg horizontal is ours. The left
# camera is the same model (ASSUMED: the example adds it, paper 001 has one camera).
cameras:
  - topic: /camera                     # the front camera, as kobuki.profile.yaml's
    frame_id: camera_optical_frame
    width: 1280
    height: 960
    horizontal_fov_deg: 70
    rate_hz: 30
  - topic: /camera_left                # looks at the left wall's plates
    frame_id: camera_left_optical_frame
    width: 1280
    height: 960
    horizontal_fov_deg: 70
    rate_hz: 30
