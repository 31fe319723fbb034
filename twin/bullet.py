"""PyBullet, imported once with its build banner kept off the C stdout."""

from twin.quiet import quiet_stdout

with quiet_stdout():
    import pybullet

__all__ = ["pybullet"]
