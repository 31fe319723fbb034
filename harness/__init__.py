"""The harness: scenario files, the runner, scoring, sweeps, traces, replay and the `twin` command.

It drives the stack (`stack/`) with messages from the simulator (`twin/`, imported only when
a scenario runs it) or from a recorded trace, and never needs PyBullet for the latter.
"""
