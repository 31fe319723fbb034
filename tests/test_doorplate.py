"""Doorplates render where a pinhole camera predicts, read un-mirrored, and have no collision."""

import math

import cv2
import numpy as np
import pybullet as p
import pytest

from twin.doorplate import add_plate, render_plate_texture, style_tag, write_plate_assets

W, H, FOV = 640, 480, 60.0
CENTER = np.array([0.0, 0.0, 1.4])
PLATE_WH = (0.20, 0.10)
CAM_DIST = 0.9
WALL_HALF = (0.05, 1.0, 1.5)  # box half extents in the plate's frame (x = along normal)
PROUD = 0.001


@pytest.fixture
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _normal(yaw):
    return np.array([math.cos(yaw), math.sin(yaw), 0.0])


def _add_wall(client, yaw):
    """Grey box whose front face is PROUD behind the plate's plane."""
    pos = CENTER - (PROUD + WALL_HALF[0]) * _normal(yaw)
    orn = p.getQuaternionFromEuler([0, 0, yaw])
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=WALL_HALF, physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=WALL_HALF, rgbaColor=[0.45, 0.45, 0.45, 1],
                              physicsClientId=client)
    return p.createMultiBody(0, col, vis, pos.tolist(), orn, physicsClientId=client)


def _render(client, eye, target):
    view = p.computeViewMatrix(list(eye), list(target), [0, 0, 1], physicsClientId=client)
    proj = p.computeProjectionMatrixFOV(FOV, W / H, 0.05, 20, physicsClientId=client)
    rgba = p.getCameraImage(W, H, view, proj, renderer=p.ER_TINY_RENDERER,
                            physicsClientId=client)[2]
    return np.reshape(np.asarray(rgba, np.uint8), (H, W, 4))[:, :, :3]


def _expected_box():
    """Pinhole projection of the plate seen head-on from CAM_DIST: (x0, y0, x1, y1) in pixels."""
    f = (H / 2) / math.tan(math.radians(FOV) / 2)
    hw = f * PLATE_WH[0] / 2 / CAM_DIST
    hh = f * PLATE_WH[1] / 2 / CAM_DIST
    return W / 2 - hw, H / 2 - hh, W / 2 + hw, H / 2 + hh


def _scene(client, yaw, tmp_path, text="507"):
    _add_wall(client, yaw)
    plate = add_plate(client, text, center_xyz=tuple(CENTER), facing_yaw=yaw, size_wh=PLATE_WH,
                      cache_dir=tmp_path)
    eye = CENTER + CAM_DIST * _normal(yaw)
    return plate, _render(client, eye, CENTER)


@pytest.mark.parametrize("yaw", [math.pi / 2, 0.0, math.pi, -math.pi / 2])
def test_plate_projects_where_expected_and_reads_unmirrored(client, tmp_path, yaw):
    _, img = _scene(client, yaw, tmp_path)

    # Plate pixels = everything that differs from the (uniformly lit) wall.
    wall = img[5, 5].astype(int)
    mask = np.abs(img.astype(int) - wall).max(axis=2) > 20
    ys, xs = np.nonzero(mask)
    x0, y0, x1, y1 = _expected_box()
    # Pixel i spans [i, i+1); the last covered pixel is ~x1 - 1.
    got = (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
    assert np.allclose(got, (x0, y0, x1, y1), atol=2.0), (got, (x0, y0, x1, y1))
    # The plate's off-white background renders clearly brighter than the wall.
    assert np.median(img[mask].mean(axis=1)) > wall.mean() + 40

    # Crop the predicted box, bring it to texture size and correlate with the texture, its
    # mirror image and its upside-down image.  Only the inner part is compared (the border and
    # margins look the same either way); a mirrored or upside-down "507" still overlaps a lot (NCC ~0.65-0.7),
    # hence the moderate margin.
    tex = cv2.cvtColor(render_plate_texture("507"), cv2.COLOR_RGB2GRAY)
    th, tw = tex.shape
    crop = img[round(y0):round(y1), round(x0):round(x1)]
    crop = cv2.resize(cv2.cvtColor(crop, cv2.COLOR_RGB2GRAY), (tw, th),
                      interpolation=cv2.INTER_LINEAR)
    inner = (slice(th // 10, th - th // 10), slice(tw // 10, tw - tw // 10))

    def ncc(ref):
        return float(cv2.matchTemplate(crop[inner], np.ascontiguousarray(ref[inner]),
                                       cv2.TM_CCOEFF_NORMED)[0, 0])

    straight, mirrored, upside_down = ncc(tex), ncc(tex[:, ::-1]), ncc(tex[::-1, :])
    assert straight > 0.8, straight
    assert straight > mirrored + 0.15, (straight, mirrored)
    assert straight > upside_down + 0.15, (straight, upside_down)


def test_plate_back_is_culled(client, tmp_path):
    """TinyRenderer culls back faces: seen from behind (no wall) the plate is invisible."""
    add_plate(client, "507", center_xyz=tuple(CENTER), facing_yaw=math.pi / 2, size_wh=PLATE_WH,
              cache_dir=tmp_path)
    front = _render(client, CENTER + [0, CAM_DIST, 0], CENTER)
    back = _render(client, CENTER - [0, CAM_DIST, 0], CENTER)
    assert (front.min(axis=2) < 100).sum() > 500  # border + digits
    assert (back.min(axis=2) < 250).sum() == 0  # only the empty background


def test_plate_has_no_collision(client, tmp_path):
    yaw = math.pi / 2
    wall = _add_wall(client, yaw)
    plate = add_plate(client, "507", center_xyz=tuple(CENTER), facing_yaw=yaw, size_wh=PLATE_WH,
                      cache_dir=tmp_path)
    assert p.getCollisionShapeData(plate, -1, physicsClientId=client) == ()
    hit = p.rayTest((CENTER + [0, 1, 0]).tolist(), (CENTER - [0, 1, 0]).tolist(),
                    physicsClientId=client)[0]
    assert hit[0] == wall
    assert hit[3][1] == pytest.approx(-PROUD, abs=1e-4)


def test_texture_survives_reset_and_reconnect(tmp_path):
    """Texture ids die with resetSimulation / disconnect; the cache must notice and reload."""
    def ink_pixels(cid):
        img = _render(cid, CENTER + [0, CAM_DIST, 0], CENTER)
        return int((img.max(axis=2) < 60).sum())

    cid = p.connect(p.DIRECT)
    try:
        counts = []
        for step in range(3):
            if step == 1:
                p.resetSimulation(physicsClientId=cid)
            if step == 2:
                p.disconnect(cid)
                cid = p.connect(p.DIRECT)
            _add_wall(cid, math.pi / 2)
            add_plate(cid, "507", center_xyz=tuple(CENTER), facing_yaw=math.pi / 2,
                      size_wh=PLATE_WH, cache_dir=tmp_path)
            counts.append(ink_pixels(cid))
        assert min(counts) > 300 and max(counts) == min(counts), counts
    finally:
        p.disconnect(cid)


def test_render_plate_texture_deterministic_and_distinct():
    a = render_plate_texture("507")
    assert a.shape == (256, 512, 3) and a.dtype == np.uint8
    assert np.array_equal(a, render_plate_texture("507"))
    assert not np.array_equal(a, render_plate_texture("508"))
    assert tuple(a[128, 5]) != (235, 235, 225) or tuple(a[1, 256]) != (235, 235, 225)  # border
    assert tuple(a[30, 30]) == (235, 235, 225)  # background
    small = render_plate_texture("5F", width_px=256, height_px=128)
    assert small.shape == (128, 256, 3)
    ink = lambda img: int((img.max(axis=2) < 60).sum())  # noqa: E731
    assert ink(render_plate_texture("5F", big=True)) > 1.2 * ink(render_plate_texture("5F"))


def test_text_fills_the_plate():
    img = render_plate_texture("507")
    b = max(2, round(256 * 0.03)) + 2
    ys, xs = np.nonzero(img[b:-b, b:-b].max(axis=2) < 60)
    w, h = np.ptp(xs) + 1, np.ptp(ys) + 1
    assert 0.6 * 512 <= w <= 0.75 * 512 or 0.5 * 256 <= h <= 0.65 * 256, (w, h)
    assert abs((xs.min() + xs.max()) / 2 + b - 256) < 8  # centred horizontally
    assert abs((ys.min() + ys.max()) / 2 + b - 128) < 8  # and vertically


def test_write_plate_assets_idempotent(tmp_path):
    obj, png = write_plate_assets("507", tmp_path)
    assert obj == tmp_path / "plate_quad.obj" and png == tmp_path / f"plate_507_512x256_{style_tag()}.png"
    first = {f.name: f.read_bytes() for f in tmp_path.iterdir()}
    assert write_plate_assets("507", tmp_path) == (obj, png)
    assert {f.name: f.read_bytes() for f in tmp_path.iterdir()} == first  # no tmp leftovers
    decoded = cv2.cvtColor(cv2.imread(str(png)), cv2.COLOR_BGR2RGB)
    assert np.array_equal(decoded, render_plate_texture("507"))
    _, png2 = write_plate_assets("A/12 b", tmp_path, width_px=256, height_px=128)
    assert png2.name.startswith("plate_A_12_b-") and png2.name.endswith(f"_256x128_{style_tag()}.png")
    assert write_plate_assets("A_12_b", tmp_path, width_px=256, height_px=128)[1] != png2
    assert write_plate_assets("5F", tmp_path, big=True)[1] != write_plate_assets("5F", tmp_path)[1]


def test_digits_are_printed_type_not_stroke_font():
    """DejaVu Sans Bold: the zero is open, with no slash through its counter as Hershey's has."""
    zero = render_plate_texture("0")
    assert tuple(zero[128, 256]) == (235, 235, 225)  # the counter's centre is background
    b = max(2, round(256 * 0.03)) + 2
    ink = zero[b:-b, b:-b].max(axis=2) < 60
    assert not ink[ink.shape[0] // 2 - 10:ink.shape[0] // 2 + 10, ink.shape[1] // 2 - 10:ink.shape[1] // 2 + 10].any()


def test_png_name_changes_with_the_plate_style(tmp_path, monkeypatch):
    """Cached textures are keyed by the style, so a PNG drawn by an older style is not reused."""
    import twin.doorplate as doorplate
    _, png = write_plate_assets("507", tmp_path)
    monkeypatch.setattr(doorplate, "STYLE_VERSION", doorplate.STYLE_VERSION + 1)
    doorplate.style_tag.cache_clear()
    try:
        _, png_next = write_plate_assets("507", tmp_path)
    finally:
        monkeypatch.undo()
        doorplate.style_tag.cache_clear()
    assert png_next != png and png_next.name.startswith("plate_507_512x256_")
    assert write_plate_assets("507", tmp_path)[1] == png
