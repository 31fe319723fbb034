"""A robot's URDF as the simulator reads it: xacro expanded, `package://` URIs resolved.

`resolve_urdf(path, package_path)` returns a plain URDF file every reader (PyBullet,
`UrdfModel`, `nominal_geometry`) can open without ROS:

* a file ending `.xacro` is expanded with the `xacro` package from PyPI (no ROS needed);
* every `filename="package://NAME/REST"` (meshes, textures) becomes an absolute path: NAME
  is looked up in the search path (`package_path` first, then the directories of
  ROS_PACKAGE_PATH, then `share/` of each AMENT_PREFIX_PATH entry), as the directory
  `DIR/NAME` or a directory `DIR` that is itself named NAME; `file://` URIs and relative
  file names become absolute too (relative to the URDF's directory);
* every file so named must exist.

A URDF needing none of this is returned as it is; otherwise the resolved text is written
once to a file named after its content under the temporary directory. Failures are a
`UrdfError` naming the URDF file and the URI.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from twin.urdf_frames import UrdfError

PACKAGE = "package://"
FILE = "file://"
RESOLVED_DIR = "loc-twin-urdf"  # under tempfile.gettempdir()


def package_search_path(package_path: Sequence[Path | str] = ()) -> list[Path]:
    """Where `package://NAME` is looked for, in order."""
    dirs = [Path(d) for d in package_path]
    dirs += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    dirs += [Path(d) / "share" for d in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if d]
    return dirs


def find_package(name: str, search: Sequence[Path]) -> Path | None:
    for d in search:
        if (d / name).is_dir():
            return d / name
        if d.name == name and d.is_dir():
            return d
    return None


def resolve_urdf(path: Path | str, package_path: Sequence[Path | str] = ()) -> Path:
    path = Path(path)
    if not path.is_file():
        raise UrdfError(f"{path}: URDF file not found")
    if path.name.endswith(".xacro"):
        text = _expand_xacro(path)
    else:
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise UrdfError(f"{path}: cannot read URDF: {err}") from None
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise UrdfError(f"{path}: not valid XML{' after xacro expansion' if path.suffix == '.xacro' else ''}: "
                        f"{err}") from None
    search = package_search_path(package_path)
    changed = path.name.endswith(".xacro")
    for element in root.iter():
        uri = element.get("filename")
        if uri is None:
            continue
        target = _resolve_uri(uri, path, search)
        if str(target) != uri:
            element.set("filename", str(target))
            changed = True
    if not changed:
        return path
    resolved = ET.tostring(root, encoding="unicode")
    out_dir = Path(tempfile.gettempdir()) / RESOLVED_DIR
    out_dir.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256(f"{path.resolve()}\n{resolved}".encode()).hexdigest()[:20]
    out = out_dir / f"{path.name.removesuffix('.xacro').removesuffix('.urdf')}-{digest}.urdf"
    if not out.is_file():
        tmp = out.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(resolved, encoding="utf-8")
        tmp.replace(out)  # atomic: parallel sweep workers write the same content
    return out


def _resolve_uri(uri: str, urdf: Path, search: Sequence[Path]) -> Path:
    if uri.startswith(PACKAGE):
        name, _, rest = uri[len(PACKAGE):].partition("/")
        package = find_package(name, search)
        if package is None:
            where = ", ".join(str(d) for d in search) or "nothing (give robot.package_path or set ROS_PACKAGE_PATH)"
            raise UrdfError(f"{urdf}: {uri!r}: package {name!r} not found; searched {where}")
        target = package / rest
    elif uri.startswith(FILE):
        target = Path(uri[len(FILE):])
    else:
        target = Path(uri) if Path(uri).is_absolute() else urdf.resolve().parent / uri
    if not target.is_file():
        raise UrdfError(f"{urdf}: {uri!r}: file not found ({target})")
    return target.resolve()


def _expand_xacro(path: Path) -> str:
    try:
        import xacro
    except ImportError:
        raise UrdfError(f"{path}: expanding a .xacro needs the 'xacro' package (pip install xacro)") from None
    try:
        return xacro.process_file(str(path)).toxml()
    except Exception as err:  # xacro raises XacroException, but also NameError, KeyError, ... for bad macros
        raise UrdfError(f"{path}: xacro expansion failed: {type(err).__name__}: {err}") from None
