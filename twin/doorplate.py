"""Doorplates (and elevator floor signs) as textured quads in PyBullet.

A plate is a static, visual-only body (no collision shape, so the lidar never
sees it) made of a shared unit quad mesh plus a per-text PNG texture.

What a plate looks like: an off-white board (235, 235, 225) with a thin dark
frame and the text centred in black DejaVu Sans Bold, a TrueType sans-serif of
the kind printed doorplates and floor signs use (the font file is matplotlib's
package data, drawn with Pillow, so no system fonts are needed). A room
number's ink fills at most 70 % of the plate's width and 60 % of its height, a
floor sign's ("big") 85 % and 80 %. The text used to be drawn with OpenCV's
Hershey Simplex, a single-line stroke font traced with a thick pen, which no
real plate uses: its zero is slashed, and its glyphs have round stroke ends
and narrow counters unlike printed type, so reading them measured the font
more than the reader.

The quad lives in its local Y-Z plane (x = 0) with its front normal along +x.
Texture coordinates are laid out so that a viewer on the +x side, looking
toward -x with z up, reads the texture upright and not mirrored: that viewer's
right is +y, so the image's left edge is at local y = -0.5 and its top edge at
z = +0.5.
``add_plate`` rotates the body by ``facing_yaw`` about z, so the front normal
points along (cos yaw, sin yaw, 0).

Textures are written to a shared cache directory under a name that carries the
text, the size and a tag of the plate style (font file and layout version), so a
PNG rendered by another style is never picked up for this one.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from pathlib import Path

from functools import lru_cache

import cv2
import matplotlib
import numpy as np
from twin.bullet import pybullet as p
from PIL import Image as PILImage
from PIL import ImageDraw, ImageFont

BACKGROUND = (235, 235, 225)
BORDER = (40, 40, 40)
INK = (0, 0, 0)
FONT_FILE = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans-Bold.ttf"
STYLE_VERSION = 2  # bump when the layout changes; 1 was the Hershey stroke font
_PROBE_PX = 200  # font size at which the text's ink box is measured before fitting

QUAD_OBJ_NAME = "plate_quad.obj"
TEXTURE_SIZE = (512, 256)  # px, width x height

# Looking toward -x with z up, the viewer's right is +y.  So u runs from
# y=-0.5 (image left) to y=+0.5 (image right) and v from z=-0.5 (image bottom)
# to z=+0.5 (image top), per the OBJ convention (v=0 at the bottom row).
# Only the front face (counter-clockwise seen from +x) is emitted: TinyRenderer
# culls back faces, and a back face could only ever show the text mirrored.
_QUAD_OBJ = """\
# unit doorplate quad: Y-Z plane, front normal +x
v 0 -0.5 -0.5
v 0 0.5 -0.5
v 0 0.5 0.5
v 0 -0.5 0.5
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 1 0 0
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""

# Loaded texture ids per (physics client, png path), plus per client one plate
# body used as a sentinel: p.resetSimulation (or a reconnect that reuses the
# client id) silently invalidates texture ids -- changeVisualShape then just
# leaves the plate untextured -- so the cache is dropped once that body is no
# longer one of our quads.
_TEXTURES: dict[tuple[int, str], int] = {}
_SENTINEL: dict[int, int] = {}


def render_plate_texture(text: str, *, width_px: int = TEXTURE_SIZE[0], height_px: int = TEXTURE_SIZE[1],
                         big: bool = False) -> np.ndarray:
    """RGB uint8 plate image: off-white, thin dark border, bold black centred text."""
    img = np.empty((height_px, width_px, 3), np.uint8)
    img[:] = BACKGROUND
    border = max(2, round(min(width_px, height_px) * 0.03))
    cv2.rectangle(img, (border // 2, border // 2),
                  (width_px - 1 - border // 2, height_px - 1 - border // 2),
                  BORDER, border, cv2.LINE_AA)
    if text:
        # Fit the actual ink box (not the font's line metrics) to the target fraction of
        # the plate, then centre that box.
        fill_w, fill_h = (0.85, 0.80) if big else (0.70, 0.60)
        probe = _ink(text, _PROBE_PX)
        ph, pw = probe.shape
        size = max(1, int(_PROBE_PX * min(fill_w * width_px / pw, fill_h * height_px / ph)))
        ink = _ink(text, size)
        while size > 1 and (ink.shape[1] > fill_w * width_px or ink.shape[0] > fill_h * height_px):
            size -= 1  # hinting can make the final size a pixel wider than the probe says
            ink = _ink(text, size)
        ih, iw = ink.shape
        x0, y0 = (width_px - iw) // 2, (height_px - ih) // 2
        alpha = ink.astype(np.float32)[..., None] / 255.0
        region = img[y0:y0 + ih, x0:x0 + iw].astype(np.float32)
        img[y0:y0 + ih, x0:x0 + iw] = np.round(region * (1 - alpha) + np.float32(INK) * alpha).astype(np.uint8)
    return img


def _ink(text: str, size_px: int) -> np.ndarray:
    """The text's anti-aliased coverage (uint8, 255 = ink) cropped to its ink box."""
    font = _font(size_px)
    x0, y0, x1, y1 = font.getbbox(text)
    pad = 2 + size_px // 10
    canvas = PILImage.new("L", (x1 - x0 + 2 * pad, y1 - y0 + 2 * pad), 0)
    ImageDraw.Draw(canvas).text((pad - x0, pad - y0), text, font=font, fill=255)
    cov = np.asarray(canvas)
    ys, xs = np.nonzero(cov)
    return cov[ys.min():ys.max() + 1, xs.min():xs.max() + 1]


@lru_cache(maxsize=64)
def _font(size_px: int) -> ImageFont.FreeTypeFont:
    return ImageFont.truetype(str(FONT_FILE), size_px)


@lru_cache(maxsize=1)
def style_tag() -> str:
    """Short tag of the plate style: the font file's bytes and STYLE_VERSION."""
    digest = hashlib.sha1(FONT_FILE.read_bytes())
    digest.update(f"plate style {STYLE_VERSION}".encode())
    return digest.hexdigest()[:8]


def _sanitise(text: str) -> str:
    """File-name-safe text; a short hash keeps e.g. "A/1" and "A_1" apart."""
    safe = re.sub(r"[^A-Za-z0-9_-]", "_", text)
    if safe != text or not text:
        safe += "-" + hashlib.sha1(text.encode()).hexdigest()[:6]
    return safe


def _atomic_write(path: Path, data: bytes) -> None:
    """Write via a temp file in the same directory + rename (atomic on POSIX)."""
    if path.exists() and path.read_bytes() == data:
        return
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def write_plate_assets(text: str, cache_dir: Path, **kw) -> tuple[Path, Path]:
    """Write the plate PNG and the shared quad OBJ into cache_dir; return (obj, png)."""
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    w, h = kw.get("width_px", TEXTURE_SIZE[0]), kw.get("height_px", TEXTURE_SIZE[1])
    suffix = "_big" if kw.get("big") else ""
    png_path = cache_dir / f"plate_{_sanitise(text)}{suffix}_{w}x{h}_{style_tag()}.png"
    if not png_path.exists():  # written atomically, so one that exists is whole (every run builds 22 plates)
        img = render_plate_texture(text, **kw)
        ok, buf = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        if not ok:
            raise RuntimeError(f"could not encode texture for {text!r}")
        _atomic_write(png_path, buf.tobytes())
    obj_path = cache_dir / QUAD_OBJ_NAME
    if not obj_path.exists():
        _atomic_write(obj_path, _QUAD_OBJ.encode())
    return obj_path, png_path


def add_plate(client: int, text: str, *, center_xyz: tuple[float, float, float],
              facing_yaw: float, size_wh: tuple[float, float], cache_dir: Path,
              big: bool = False) -> int:
    """Create a visual-only plate body whose readable front faces along facing_yaw."""
    obj_path, png_path = write_plate_assets(text, cache_dir, big=big)
    tex = _texture(client, png_path)  # before creating the body: see _SENTINEL
    w, h = size_wh
    vis = p.createVisualShape(p.GEOM_MESH, fileName=str(obj_path), meshScale=[1, w, h],
                              physicsClientId=client)
    body = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=-1,
                             baseVisualShapeIndex=vis, basePosition=list(center_xyz),
                             baseOrientation=p.getQuaternionFromEuler([0, 0, facing_yaw]),
                             physicsClientId=client)
    p.changeVisualShape(body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1],
                        physicsClientId=client)
    _SENTINEL.setdefault(client, body)
    return body


def _is_plate(client: int, body: int) -> bool:
    data = p.getVisualShapeData(body, physicsClientId=client)
    return bool(data) and data[0][4].decode().endswith(QUAD_OBJ_NAME)


def _texture(client: int, png_path: Path) -> int:
    """Load png once per client; reload after the client's world was reset."""
    sentinel = _SENTINEL.get(client)
    if sentinel is not None and not _is_plate(client, sentinel):
        del _SENTINEL[client]
        for key in [k for k in _TEXTURES if k[0] == client]:
            del _TEXTURES[key]
    key = (client, str(png_path.resolve()))
    if key not in _TEXTURES:
        _TEXTURES[key] = p.loadTexture(str(png_path), physicsClientId=client)
    return _TEXTURES[key]
