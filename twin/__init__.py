"""The simulator: PyBullet worlds, robots driving under physics, lidar, wheel odometry, camera.

World specs, presets, robot profiles and map export are plain data and load without
PyBullet; only the modules that simulate (`twin.sim` and what it builds on) import it,
through `twin.bullet`.
"""
