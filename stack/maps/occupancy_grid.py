"""Occupancy grid map with nav2 map_server compatible YAML + image I/O.

Conventions (those of nav_msgs/OccupancyGrid):

* ``data[j, i]`` (row ``j``, column ``i``) is the cell whose lower-left corner is
  ``origin + (i * resolution, j * resolution)``; row 0 is the row with the SMALLEST y.
* Cell values: 100 occupied, 0 free, -1 unknown. Values 1..99 (probabilities, as
  produced by ``mode: scale``) are valid but count as neither free nor occupied.
* ``origin`` is ``(x, y, yaw)`` of the lower-left corner of cell (0, 0); yaw must be 0
  (nav2's costmap and AMCL ignore it, so a rotated map would silently be misplaced).
* World <-> cell: ``i = floor((x - origin_x) / resolution)``, likewise for j; a cell's
  world position is its centre.

Map files follow nav2 map_server / map_saver: the image's TOP row is the row with the
LARGEST y, so rows are flipped on save and load; see :meth:`OccupancyGrid.load` for how
pixel values are interpreted.

Bounds on loading (a map sizes every method's tables): at most MAX_CELLS cells (25 M: a
250 m x 250 m floor at 5 cm), checked from the image header before any pixel is decoded;
an image file of at most MAX_IMAGE_BYTES; a resolution from MIN_RESOLUTION to
MAX_RESOLUTION; an origin within MAX_ORIGIN; the YAML itself within stack.core.params's
YAML bounds.
"""

from __future__ import annotations

import hashlib
import io
import math
import re
from os import PathLike
from pathlib import Path

import cv2
import numpy as np
import yaml

from stack.core.yaml_input import YamlInputError, load_yaml

OCCUPIED = 100
FREE = 0
UNKNOWN = -1

# Pixel values map_saver writes in trinary mode.
PIXEL_OCCUPIED = 0
PIXEL_FREE = 254
PIXEL_UNKNOWN = 205

# Thresholds written by save(). occupied_thresh is nav2's default. nav2's default
# free_thresh (0.25) would make map_server read our own unknown pixels (205, i.e.
# p = 50/255 = 0.196) back as FREE; ROS 1's map_saver wrote 0.196 for exactly this
# reason, and so do we: 205 then stays unknown (0.19608 is not < 0.196) and 206..255 free.
SAVE_OCCUPIED_THRESH = 0.65
SAVE_FREE_THRESH = 0.196

MODES = ("trinary", "scale", "raw")
PERCENT = 100.0  # nav2 maps occupancy probabilities [0, 1] to cell values [0, 100]
RAW_SCALE = 255.0  # raw mode: cell value = pixel brightness on a 0..255 scale

YamlPath = str | PathLike

MAX_CELLS = 25_000_000  # cells of one map: 25 MB as int8, ~100 MB per float32 table of the methods
MAX_IMAGE_BYTES = 8 * MAX_CELLS + 1_000_000  # an uncompressed 16-bit RGBA image of MAX_CELLS pixels
MIN_RESOLUTION = 0.001  # m per cell (1 mm; SLAM maps use 2 to 10 cm)
MAX_RESOLUTION = 10.0  # m per cell
MAX_ORIGIN = 1.0e6  # m, |origin x| and |origin y|


def check_cells(width: int, height: int) -> None:
    """Raise ValueError when a width x height grid is beyond MAX_CELLS."""
    if width * height > MAX_CELLS:
        raise ValueError(f"{width} x {height} = {width * height / 1e6:.1f} M cells; a map has at most "
                         f"{MAX_CELLS / 1e6:g} M (MAX_CELLS)")


class MapFormatError(ValueError):
    """A map YAML or image that is missing, unreadable or malformed. The message names
    the YAML file and, where it applies, the offending field."""


class OccupancyGrid:
    """A 2D occupancy grid; see the module docstring for the conventions."""

    def __init__(self, data: np.ndarray, resolution: float, origin=(0.0, 0.0, 0.0)):
        data = np.asarray(data)
        if data.ndim != 2 or data.size == 0:
            raise ValueError(f"data must be a non-empty 2D array, got shape {data.shape}")
        if not np.issubdtype(data.dtype, np.integer):
            raise ValueError(f"data must have an integer dtype, got {data.dtype}")
        if ((data < UNKNOWN) | (data > OCCUPIED)).any():
            raise ValueError(f"data values must be {UNKNOWN} (unknown) or in "
                             f"[{FREE}, {OCCUPIED}]")
        resolution = float(resolution)
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f"resolution must be a positive number, got {resolution}")
        origin = tuple(float(v) for v in origin)
        if len(origin) == 2:
            origin += (0.0,)
        if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
            raise ValueError(f"origin must be finite (x, y[, yaw]), got {origin}")
        if origin[2] != 0.0:
            raise ValueError(f"origin yaw must be 0, got {origin[2]}: rotated maps are not "
                             "supported (nav2 ignores the yaw too)")
        self.data = np.array(data, dtype=np.int8, order="C")
        self.resolution = resolution
        self.origin = origin

    def __repr__(self) -> str:
        return (f"OccupancyGrid(width={self.width}, height={self.height}, "
                f"resolution={self.resolution}, origin={self.origin})")

    @classmethod
    def from_occupied(cls, mask_occ: np.ndarray, mask_free: np.ndarray | None,
                      resolution: float, origin=(0.0, 0.0, 0.0)) -> OccupancyGrid:
        """Grid with OCCUPIED where ``mask_occ``, FREE where ``mask_free`` and UNKNOWN
        elsewhere (masks indexed like ``data``: row 0 = smallest y). ``mask_free=None``
        means every non-occupied cell is free. Overlapping masks are an error."""
        mask_occ = np.asarray(mask_occ, dtype=bool)
        mask_free = ~mask_occ if mask_free is None else np.asarray(mask_free, dtype=bool)
        if mask_occ.shape != mask_free.shape:
            raise ValueError(f"mask shapes differ: {mask_occ.shape} vs {mask_free.shape}")
        if (mask_occ & mask_free).any():
            raise ValueError("a cell cannot be both occupied and free")
        data = np.full(mask_occ.shape, UNKNOWN, dtype=np.int8)
        data[mask_free] = FREE
        data[mask_occ] = OCCUPIED
        return cls(data, resolution, origin)

    # ------------------------------------------------------------------ geometry
    @property
    def width(self) -> int:
        """Number of columns (cells along x)."""
        return self.data.shape[1]

    @property
    def height(self) -> int:
        """Number of rows (cells along y)."""
        return self.data.shape[0]

    @property
    def origin_xy(self) -> np.ndarray:
        return np.array(self.origin[:2])

    def world_to_cell(self, xy) -> np.ndarray:
        """(..., 2) world points -> (..., 2) int64 cell indices (i = column, j = row) of
        the cells containing them. Points off the map give indices outside
        [0, width) x [0, height); check with :meth:`contains`."""
        xy = np.asarray(xy, dtype=np.float64)
        return np.floor((xy - self.origin_xy) / self.resolution).astype(np.int64)

    def cell_to_world(self, ij) -> np.ndarray:
        """(..., 2) cell indices (i, j) -> (..., 2) world coordinates of the cell centres."""
        ij = np.asarray(ij, dtype=np.float64)
        return self.origin_xy + (ij + 0.5) * self.resolution

    def contains(self, ij) -> np.ndarray:
        """Bool array (...) telling which cell indices (..., 2) lie on the map."""
        ij = np.asarray(ij)
        i, j = ij[..., 0], ij[..., 1]
        return (i >= 0) & (i < self.width) & (j >= 0) & (j < self.height)

    def _values(self, ij, fill: int) -> np.ndarray:
        ij = np.asarray(ij)
        inside = self.contains(ij)
        values = np.full(inside.shape, fill, dtype=np.int8)
        values[inside] = self.data[ij[..., 1][inside], ij[..., 0][inside]]
        return values

    def is_occupied(self, ij) -> np.ndarray:
        """Bool array (...): cells (..., 2) that are occupied; False off the map."""
        return self._values(ij, UNKNOWN) >= OCCUPIED

    def is_free(self, ij) -> np.ndarray:
        """Bool array (...): cells (..., 2) that are free; False off the map."""
        return self._values(ij, UNKNOWN) == FREE

    @property
    def occupied_mask(self) -> np.ndarray:
        """(height, width) bool array of occupied cells, indexed like ``data``."""
        return self.data >= OCCUPIED

    @property
    def free_mask(self) -> np.ndarray:
        """(height, width) bool array of free cells, indexed like ``data``."""
        return self.data == FREE

    @property
    def unknown_mask(self) -> np.ndarray:
        """(height, width) bool array of unknown cells, indexed like ``data``."""
        return self.data < FREE

    def digest(self) -> str:
        """A digest of the map's content: its cells, shape, resolution and origin. Maps with the
        same content have the same digest; the key of every table made from a map."""
        h = hashlib.sha1()
        h.update(np.ascontiguousarray(self.data).tobytes())
        h.update(repr((self.data.shape, round(self.resolution, 12), tuple(round(v, 12) for v in self.origin))).encode())
        return h.hexdigest()

    # ------------------------------------------------------------------ files
    def save(self, yaml_path: YamlPath) -> Path:
        """Write the map as nav2 map_saver does in trinary mode: a binary 8-bit PGM with
        the YAML's stem next to it (occupied 0, free 254, unknown 205, top image row =
        largest y) and the YAML (see SAVE_FREE_THRESH for the one deliberate difference
        from map_saver's defaults). Returns the image path."""
        yaml_path = Path(yaml_path)
        image_path = yaml_path.with_suffix(".pgm")
        free_max = round(SAVE_FREE_THRESH * PERCENT)  # map_saver's rint(thresh * 100)
        occupied_min = round(SAVE_OCCUPIED_THRESH * PERCENT)
        pixels = np.full(self.data.shape, PIXEL_UNKNOWN, dtype=np.uint8)
        pixels[(self.data >= FREE) & (self.data <= free_max)] = PIXEL_FREE
        pixels[self.data >= occupied_min] = PIXEL_OCCUPIED
        header = f"P5\n{self.width} {self.height}\n255\n".encode("ascii")
        image_path.write_bytes(header + np.flipud(pixels).tobytes())
        meta = {
            "image": image_path.name,
            "mode": "trinary",
            "resolution": self.resolution,
            "origin": [self.origin[0], self.origin[1], 0.0],
            "negate": 0,
            "occupied_thresh": SAVE_OCCUPIED_THRESH,
            "free_thresh": SAVE_FREE_THRESH,
        }
        yaml_path.write_text(yaml.safe_dump(meta, sort_keys=False, default_flow_style=None))
        return image_path

    @classmethod
    def load(cls, yaml_path: YamlPath) -> OccupancyGrid:
        """Read a nav2 map_server YAML and its image (binary PGM, PNG or anything else
        OpenCV decodes), interpreting pixels exactly as nav2's map_io does:

        * ``shade`` = pixel brightness in [0, 1] (value / max value; the mean of the
          colour channels for colour images);
        * ``p = 1 - shade`` (``shade`` when ``negate`` is 1) is the occupancy probability;
        * ``trinary`` (default): p > occupied_thresh -> 100, p < free_thresh -> 0, else -1;
          an alpha channel is averaged in with the colour channels;
        * ``scale``: not fully opaque -> -1, then as trinary except that in-between
          values become rint(100 * (p - free_thresh) / (occupied_thresh - free_thresh));
        * ``raw``: round(255 * shade) if it is in [0, 100], else -1 (negate ignored).

        ``image`` may be absolute or relative to the YAML's directory. Required keys:
        image, resolution, origin, negate, occupied_thresh, free_thresh; ``mode`` is
        optional. Raises MapFormatError naming the file and field on any problem.
        """
        meta = _MapMetadata.read(yaml_path)
        shade, opaque = _read_shade(meta.image_path, meta.mode, meta.error)
        p = shade if meta.negate else 1.0 - shade  # 1 - shade, bit for bit as nav2
        data = np.full(shade.shape, UNKNOWN, dtype=np.int8)
        if meta.mode == "raw":
            value = np.floor(shade * RAW_SCALE + 0.5)  # std::round (values are >= 0)
            in_range = (value >= FREE) & (value <= OCCUPIED)
            data[in_range] = value[in_range]
        else:
            occupied = p > meta.occupied_thresh
            free = p < meta.free_thresh
            if meta.mode == "scale":
                between = opaque & ~occupied & ~free
                span = meta.occupied_thresh - meta.free_thresh
                data[between] = np.rint((p[between] - meta.free_thresh) / span * PERCENT)
                occupied &= opaque
                free &= opaque
            data[free] = FREE
            data[occupied] = OCCUPIED
        return cls(np.flipud(data), meta.resolution, meta.origin)


# ---------------------------------------------------------------------- YAML parsing
class _MapYamlLoader(yaml.SafeLoader):
    """SafeLoader that, like yaml-cpp (YAML 1.2), also reads exponent floats without a
    dot such as ``5e-2`` as numbers (PyYAML's YAML 1.1 rules make them strings)."""


_MapYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class _MapMetadata:
    """The validated fields of a map YAML."""

    def __init__(self, yaml_path: YamlPath, doc: dict):
        self.yaml_path = yaml_path
        self.doc = doc
        image = self._field("image")
        if not isinstance(image, str) or not image:
            raise self.error("image", f"must be a non-empty file name, got {image!r}")
        self.image_path = Path(yaml_path).parent / image  # absolute `image` wins
        self.resolution = self._field("resolution")
        if not (_is_number(self.resolution) and math.isfinite(self.resolution)
                and self.resolution > 0):
            raise self.error("resolution",
                             f"must be a positive number, got {self.resolution!r}")
        if not MIN_RESOLUTION <= self.resolution <= MAX_RESOLUTION:
            raise self.error("resolution", f"must be from {MIN_RESOLUTION:g} to {MAX_RESOLUTION:g} m per cell "
                             f"(MIN_RESOLUTION, MAX_RESOLUTION), got {self.resolution!r}")
        self.origin = self._origin()
        self.negate = self._field("negate")
        if self.negate not in (0, 1):  # also accepts true / false
            raise self.error("negate", f"must be 0 or 1, got {self.negate!r}")
        self.occupied_thresh = self._threshold("occupied_thresh")
        self.free_thresh = self._threshold("free_thresh")
        if not self.free_thresh < self.occupied_thresh:
            raise self.error("free_thresh", f"must be below occupied_thresh "
                             f"({self.occupied_thresh}), got {self.free_thresh}")
        self.mode = doc.get("mode", "trinary")
        if self.mode not in MODES:
            raise self.error("mode", f"must be one of {', '.join(MODES)}, got {self.mode!r}")

    @classmethod
    def read(cls, yaml_path: YamlPath) -> _MapMetadata:
        try:
            with open(yaml_path, encoding="utf-8") as f:
                doc = load_yaml(f.read(), _MapYamlLoader)  # bounded (stack.core.params)
        except (OSError, UnicodeDecodeError, yaml.YAMLError, YamlInputError) as e:
            raise MapFormatError(f"{yaml_path}: cannot read map YAML: {e}") from e
        if not isinstance(doc, dict):
            raise MapFormatError(f"{yaml_path}: must be a YAML mapping of map fields, "
                                 f"got {type(doc).__name__}")
        return cls(yaml_path, doc)

    def error(self, key: str, problem: str) -> MapFormatError:
        return MapFormatError(f"{self.yaml_path}: field '{key}': {problem}")

    def _field(self, key: str):
        if key not in self.doc:
            raise self.error(key, "missing")
        return self.doc[key]

    def _threshold(self, key: str) -> float:
        value = self._field(key)
        if not (_is_number(value) and 0.0 <= value <= 1.0):
            raise self.error(key, f"must be a number in [0, 1], got {value!r}")
        return float(value)

    def _origin(self) -> tuple[float, float, float]:
        origin = self._field("origin")
        if not (isinstance(origin, list) and len(origin) == 3
                and all(_is_number(v) and math.isfinite(v) for v in origin)):
            raise self.error("origin", f"must be a list of 3 numbers [x, y, yaw], "
                             f"got {origin!r}")
        if max(abs(origin[0]), abs(origin[1])) > MAX_ORIGIN:
            raise self.error("origin", f"x and y must be within +-{MAX_ORIGIN:g} m (MAX_ORIGIN), got {origin!r}")
        if origin[2] != 0:
            raise self.error("origin", f"yaw must be 0, got {origin[2]!r}: rotated maps "
                             "are not supported (nav2 ignores the yaw too)")
        return float(origin[0]), float(origin[1]), 0.0


# ---------------------------------------------------------------------- images
PGM_BINARY_MAGIC = b"P5"
PGM_HEADER_TOKEN = re.compile(rb"(?:\s|#[^\n]*\n)*(\S+)")  # skips whitespace, comments
PGM_MAX_8BIT = 255
ALPHA_CHANNEL = 3  # OpenCV's BGRA order


def _read_shade(image_path: Path, mode: str, error) -> tuple[np.ndarray, np.ndarray]:
    """Brightness in [0, 1] of each pixel (image row order) and whether the pixel is
    fully opaque, computed as nav2's map_io averages channels."""
    try:
        size = image_path.stat().st_size
        if size > MAX_IMAGE_BYTES:
            raise error("image", f"'{image_path}' is {size / 1e6:.0f} MB; a map image is at most "
                        f"{MAX_IMAGE_BYTES / 1e6:.0f} MB (MAX_IMAGE_BYTES)")
        raw = image_path.read_bytes()
    except OSError as e:
        raise error("image", f"cannot read image file '{image_path}': "
                    f"{e.strerror or e}") from e
    if raw.startswith(PGM_BINARY_MAGIC):
        pixels, max_value = _decode_pgm(raw, image_path, error)
    else:
        _check_image_size(raw, image_path, error)
        try:
            pixels = cv2.imdecode(np.frombuffer(raw, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
        except cv2.error as e:  # e.g. above OpenCV's CV_IO_MAX_IMAGE_PIXELS
            raise error("image", f"cannot decode image file '{image_path}': {e.err}") from None
        if pixels is None or pixels.size == 0:
            raise error("image", f"cannot decode image file '{image_path}'")
        try:
            check_cells(pixels.shape[1], pixels.shape[0])
        except ValueError as e:
            raise error("image", f"'{image_path}': {e}") from None
        if pixels.dtype not in (np.uint8, np.uint16):
            raise error("image", f"'{image_path}': unsupported pixel type {pixels.dtype}")
        max_value = np.iinfo(pixels.dtype).max
    channels = pixels.astype(np.float64)
    if channels.ndim == 2:
        return channels / max_value, np.ones(channels.shape, dtype=bool)
    if channels.shape[2] == 2:  # grey + alpha: expand the grey to three colour channels
        channels = channels[..., [0, 0, 0, 1]]
    colour = channels[..., :ALPHA_CHANNEL]
    if channels.shape[2] <= ALPHA_CHANNEL:
        return colour.mean(axis=2) / max_value, np.ones(colour.shape[:2], dtype=bool)
    alpha = channels[..., ALPHA_CHANNEL]
    used = channels if mode == "trinary" else colour  # nav2 averages alpha in trinary only
    return used.mean(axis=2) / max_value, alpha == max_value


def _check_image_size(raw: bytes, image_path: Path, error) -> None:
    """The image's pixel count from its header (Pillow reads no pixels to tell it), before
    OpenCV decodes it: a small PNG can say 100000 x 100000."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(raw)) as image:
            width, height = image.size
    except Image.DecompressionBombError as e:  # Pillow's own cap (~179 M pixels) is above MAX_CELLS
        raise error("image", f"'{image_path}': more than {MAX_CELLS / 1e6:g} M cells (MAX_CELLS): {e}") from None
    except (UnidentifiedImageError, OSError, ValueError):
        return  # not a format Pillow knows: OpenCV decodes it, and its size is checked after
    try:
        check_cells(width, height)
    except ValueError as e:
        raise error("image", f"'{image_path}': {e}") from None


def _decode_pgm(raw: bytes, image_path: Path, error) -> tuple[np.ndarray, int]:
    """Decode a binary (P5) PGM, keeping its maxval so that brightness is value / maxval
    as GraphicsMagick reads it (OpenCV ignores maxval)."""
    tokens: list[bytes] = []
    pos = len(PGM_BINARY_MAGIC)
    while len(tokens) < 3:  # width, height, maxval, with '#' comments allowed between
        match = PGM_HEADER_TOKEN.match(raw, pos)
        if match is None or not match.group(1).isdigit():
            raise error("image", f"'{image_path}': malformed PGM header")
        tokens.append(match.group(1))
        pos = match.end()
    pos += 1  # the single whitespace byte that ends the header
    width, height, max_value = (int(t) for t in tokens)
    try:
        check_cells(width, height)
    except ValueError as e:
        raise error("image", f"'{image_path}': {e}") from None
    dtype = np.dtype(np.uint8) if max_value <= PGM_MAX_8BIT else np.dtype(">u2")
    count = width * height
    if width == 0 or height == 0 or not 0 < max_value < 2 ** 16 \
            or len(raw) < pos + count * dtype.itemsize:
        raise error("image", f"'{image_path}': malformed or truncated PGM "
                    f"({width} x {height}, maxval {max_value})")
    pixels = np.frombuffer(raw, dtype=dtype, count=count, offset=pos)
    return pixels.reshape(height, width), max_value
