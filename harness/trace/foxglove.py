"""The Foxglove layout shipped with loc-twin (``foxglove_layout.json`` beside this module,
package data): a 3D panel (map, scan, world markers, robot model, particles, estimate,
true pose), the camera, plots of the errors and the belief, the /rosout log. Its two user
scripts turn /particle_cloud (nav2_msgs/ParticleCloud, which Foxglove's 3D panel does not
draw) into foxglove.PosesInFrame and /ground_truth (frame ``map_<floor>``) into the
``map`` frame. ``twin layout foxglove PATH`` writes it; docs/traces.md "Foxglove"."""

from __future__ import annotations

from importlib import resources

LAYOUT_FILE = "foxglove_layout.json"


def foxglove_layout() -> str:
    """The layout's JSON text, as Foxglove's "Import layout" reads it."""
    return resources.files(__package__).joinpath(LAYOUT_FILE).read_text(encoding="utf-8")
