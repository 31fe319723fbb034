"""Localization methods by name: `create_localizer("amcl", grid, params, rng)`.

Built-in methods and a team's own are found the same way (`stack.plugins`): Python entry
points of group `loc_twin.localizers` (this package declares its own in pyproject.toml; a
team's package declares theirs), a `package.module:factory` path in `stack.method`, or
`register(name, factory)` in this process only. A factory takes (grid, params, rng) and
returns a `stack.localizer.Localizer`.
"""

from __future__ import annotations

import numpy as np

from stack.localizer import Localizer, LocalizerFactory, StackConfigError
from stack.maps import OccupancyGrid
from stack.plugins import PluginError, Plugins

LOCALIZERS = Plugins("loc_twin.localizers", "method", "stack.method")
REQUIRED = ("initialize", "on_odometry", "on_scan", "on_image", "on_static_transform", "take_notes")


def register(name: str, factory: LocalizerFactory) -> None:
    """Make `name` known in this process (spawned sweep workers will not see it: declare an
    entry point, or name the factory by its module path, for those)."""
    LOCALIZERS.register(name, factory)


def methods() -> list[str]:
    return LOCALIZERS.names()


def create_localizer(method: str, grid: OccupancyGrid, params: dict | None, rng: np.random.Generator) -> Localizer:
    try:
        factory = LOCALIZERS.factory(method)
    except PluginError as err:
        raise StackConfigError(str(err)) from None
    localizer = factory(grid, dict(params or {}), rng)
    missing = [m for m in REQUIRED if not callable(getattr(localizer, m, None))]
    if missing:
        raise StackConfigError(f"stack.method {method!r}: {type(localizer).__name__} lacks {', '.join(missing)}; "
                               "derive it from stack.localizer.LocalizerBase for the optional hooks")
    return localizer
