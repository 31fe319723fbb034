"""Find a factory by name: in-process registrations, Python entry points, or a
`package.module:factory` path.

Used by the localizer registry (`stack.registry`, group `loc_twin.localizers`) and the
harness's behaviours (`harness.scenario.behaviours`, group `loc_twin.behaviours`). A name
that an installed package declares as an entry point, or a path, resolves the same way in
every process, so spawned sweep workers find a team's own localizer without any
registration code running in them.
"""

from __future__ import annotations

import importlib
import sys
from importlib.metadata import entry_points
from typing import Any
from collections.abc import Callable


class PluginError(ValueError):
    """A name that resolves to no factory; the message says where it looked."""


class Plugins:
    def __init__(self, group: str, what: str, field: str) -> None:
        self.group, self.what, self.field = group, what, field  # e.g. "loc_twin.localizers", "method", "stack.method"
        self._registered: dict[str, Callable[..., Any]] = {}
        self._scanned: tuple[tuple[str, ...], dict[str, str]] | None = None  # (sys.path, name -> value)

    def _entry_points(self) -> dict[str, str]:
        """The group's entry points, scanned once per sys.path (a scan of every installed
        distribution costs ~16 ms, and a sweep builds a localizer per run)."""
        path = tuple(sys.path)
        if self._scanned is None or self._scanned[0] != path:
            found: dict[str, str] = {}
            for ep in entry_points(group=self.group):
                found.setdefault(ep.name, ep.value)
            self._scanned = (path, found)
        return self._scanned[1]

    def register(self, name: str, factory: Callable[..., Any]) -> None:
        """In this process only; installed packages declare an entry point instead."""
        self._registered[name] = factory

    def names(self) -> list[str]:
        return sorted(set(self._registered) | set(self._entry_points()))

    def factory(self, name: str) -> Callable[..., Any]:
        if name in self._registered:
            return self._registered[name]
        value = self._entry_points().get(name)
        if value is not None:
            return self._load(value, f"entry point {name!r} of group {self.group!r}")
        if ":" in name:
            return self._load(name, "path")
        known = ", ".join(self.names()) or f"none (no package declares entry points in {self.group!r}: is it installed?)"
        raise PluginError(f"{self.field} {name!r}: unknown {self.what}; known: {known}; "
                          f"or give a 'package.module:factory' path")

    def _load(self, path: str, how: str) -> Callable[..., Any]:
        module_name, _, attr = path.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as err:
            raise PluginError(f"{self.field} {path!r} ({how}): cannot import {module_name!r}: {err}") from None
        target: Any = module
        for part in attr.split(".") if attr else ():
            target = getattr(target, part, None)
            if target is None:
                raise PluginError(f"{self.field} {path!r} ({how}): {module_name!r} has no {attr!r}")
        if not callable(target):
            raise PluginError(f"{self.field} {path!r} ({how}): {attr or module_name!r} is not callable")
        return target
