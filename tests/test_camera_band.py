"""A camera's render_band: the rows it renders are the full render's, pixel for pixel, noise
included, so the doorplate reader (which reads only its band) reads the same; the rows left
out are flat; the scenario field robot.camera_band is checked at load. A column window
(render_columns) is the full render's but for a pixel or two on a triangle's edge, and the
doorplate reader searching that window (its rows and columns) reads what the default reader
(the upper half, full width) reads in the full render; Table 3's files declare the same window
to the twin and to the reader."""

import math
from dataclasses import replace

import numpy as np
import pybullet as p
import pytest

from harness.scenario.loader import load_scenario
from harness.scenario.model import ScenarioError
from stack.text.doorplate_reader import ReaderParams
from twin.camera import RENDER_FILL, projection
from twin.presets import preset
from twin.robots import RobotProfileError, robot_profile, with_camera_band
from twin.sim import Simulation

SCENARIO = "scenarios/paper001_table3_global_smoke.yaml"


def _shots(profile, seed=5, captures=2, door=0, dx=0.0, dyaw=0.0):
    """`captures` images of a door (room 501's) from the same pose (the second with the noise stream advanced)."""
    world = preset("paper001_corridor")
    door = world.corridor.doors[door]
    with Simulation(world, profile, (door.position + dx, 0.925, math.pi / 2 + dyaw), seed=seed) as sim:
        for _ in range(30):
            sim.step(0.0, 0.0)
        return [sim.capture_image()[0] for _ in range(captures)]


@pytest.fixture(scope="module")
def full_and_band():
    full = robot_profile("kobuki")
    reader = ReaderParams()
    band = with_camera_band(full, reader.band_top, reader.band_bottom)
    return _shots(full), _shots(band), band.camera


def test_band_rows_equal_the_full_render(full_and_band):
    fulls, bands, spec = full_and_band
    first, end = spec.rendered_rows
    assert (first, end) == (0, spec.height // 2)
    for full, band in zip(fulls, bands, strict=True):
        assert band.data.shape == full.data.shape and (band.height, band.width) == (full.height, full.width)
        assert np.array_equal(band.data[first:end], full.data[first:end])
        assert np.all(band.data[end:] == RENDER_FILL)
    # the band holds the plate (not a blank wall that any render would match)
    assert np.ptp(fulls[0].data[first:end]) > 100
    assert not np.array_equal(fulls[0].data, fulls[1].data)  # the noise differs capture to capture


def test_whole_frame_projection_is_the_fov_one():
    spec = robot_profile("kobuki").camera
    vfov = 2.0 * math.degrees(math.atan((spec.height / 2.0) / spec.fx))
    fov = p.computeProjectionMatrixFOV(fov=vfov, aspect=spec.width / spec.height, nearVal=spec.near, farVal=spec.far)
    np.testing.assert_allclose(projection(spec, 0, spec.height), fov, rtol=1e-6, atol=1e-7)


def test_off_centre_band_matches_too():
    profile = robot_profile("kobuki")
    spec = profile.camera.at_resolution(320, 240)
    small = replace(profile, camera=spec)
    full = _shots(small, captures=1)[0]
    band = _shots(with_camera_band(small, 0.3, 0.7), captures=1)[0]
    first, end = with_camera_band(small, 0.3, 0.7).camera.rendered_rows
    assert (first, end) == (72, 168)
    assert np.array_equal(band.data[first:end], full.data[first:end])
    assert np.all(band.data[:first] == RENDER_FILL) and np.all(band.data[end:] == RENDER_FILL)


@pytest.mark.parametrize("band", [(0.5, 0.5), (-0.1, 0.5), (0.0, 1.5), (0.0, math.nan)])
def test_bad_band_refused(band):
    with pytest.raises(RobotProfileError, match="render_band"):
        with_camera_band(robot_profile("kobuki"), *band)


@pytest.mark.parametrize("field, shipped, value, message", [
    ("camera_band", "[0.07, 0.37]", "[0.0, 0.5, 0.7]", "two fractions"),
    ("camera_band", "[0.07, 0.37]", "[0.6, 0.5]", "render_band"),
    ("camera_band", "[0.07, 0.37]", "0.5", "a list"),
    ("camera_columns", "[0.4, 0.6]", "[0.25]", "two fractions"),
    ("camera_columns", "[0.4, 0.6]", "[0.75, 0.25]", "render_columns"),
    ("camera_columns", "[0.4, 0.6]", "[0.0, 1.5]", "render_columns"),
])
def test_scenario_field_checked(tmp_path, field, shipped, value, message):
    text = open(SCENARIO).read()
    assert f"{field}: {shipped}" in text
    path = tmp_path / "s.yaml"
    path.write_text(text.replace(f"{field}: {shipped}", f"{field}: {value}"))
    with pytest.raises(ScenarioError, match=rf"robot\.{field}.*{message}"):
        load_scenario(path)


COLUMNS = (0.4, 0.6)  # Table 3's robot.camera_columns and Text-MCL's reader_columns
ROWS = (0.07, 0.37)  # ... and its robot.camera_band and Text-MCL's reader_rows


@pytest.fixture(scope="module")
def full_and_window():
    """Full frames and (Table 3's rows, the centred 20 % of the columns) windows of two doors, off
    centre and turned by a capture offset (3 deg) as the moving strategy's captures are."""
    full = robot_profile("kobuki")
    window = with_camera_band(full, *ROWS, columns=COLUMNS)
    poses = [dict(door=0), dict(door=3, dx=0.02, dyaw=math.radians(3.0))]
    return ([_shots(full, captures=1, **pose)[0] for pose in poses],
            [_shots(window, captures=1, **pose)[0] for pose in poses], window.camera)


def test_column_window_is_the_full_render_but_for_edge_pixels(full_and_window):
    fulls, windows, spec = full_and_window
    (first, end), (left, right) = spec.rendered_rows, spec.rendered_columns
    assert (first, end, left, right) == (67, 356, 512, 768)
    for full, window in zip(fulls, windows, strict=True):
        assert window.data.shape == full.data.shape
        inside = window.data[first:end, left:right]
        differ = np.count_nonzero(np.any(inside != full.data[first:end, left:right], axis=2))
        assert differ <= 8, differ  # of 73 984 pixels: TinyRenderer's edge rounding, noise aligned
        assert np.ptp(inside) > 100  # the plate is in the window
        outside = window.data.copy()
        outside[first:end, left:right] = RENDER_FILL
        assert np.all(outside == RENDER_FILL)


def test_reader_of_the_window_reads_as_in_the_full_render(full_and_window):
    from stack.text.doorplate_reader import shared_reader
    fulls, windows, _ = full_and_window
    whole = shared_reader()
    windowed = shared_reader(ReaderParams(band_top=ROWS[0], band_bottom=ROWS[1], band_left=COLUMNS[0],
                                          band_right=COLUMNS[1]))
    texts = []
    for full, window in zip(fulls, windows, strict=True):
        expected = whole.read(full)
        assert windowed.read(full) == expected  # the reader's window alone changes nothing
        assert windowed.read(window).text == expected.text  # nor the window's render
        texts.append(expected.text)
    assert texts == ["501", "504"]


def test_table3_files_declare_one_window_to_the_twin_and_the_reader():
    for path in (SCENARIO, "scenarios/paper001_table3_global.yaml"):
        sc = load_scenario(path)
        assert sc.robot.camera_band == ROWS
        assert sc.robot.camera_columns == COLUMNS
        params = sc.variant("Text-MCL 100").stack.params
        assert tuple(params["reader_columns"]) == COLUMNS and tuple(params["reader_rows"]) == ROWS


@pytest.mark.parametrize("value", [[0.5], [0.7, 0.2], [0.0, 1.2], ["a", 0.5], [True, 0.5]])
def test_reader_columns_checked(value):
    from stack.core.params import resolve
    from stack.localizer import StackConfigError
    from stack.text.text_mcl import PARAMS
    with pytest.raises(StackConfigError, match=r"stack\.params\.reader_columns: must be \[left, right\]"):
        resolve("text_mcl", PARAMS, {"landmarks": "x.yaml", "reader_columns": value})
    assert resolve("text_mcl", PARAMS, {"landmarks": "x.yaml", "reader_columns": [0.25, 0.75]})["reader_columns"] \
        == (0.25, 0.75)


@pytest.mark.parametrize("value", [[0.5], [0.7, 0.2], [0.0, 1.2], ["a", 0.5], [True, 0.5], [float("nan"), 0.5]])
def test_reader_rows_checked(value):
    from stack.core.params import resolve
    from stack.localizer import StackConfigError
    from stack.text.text_mcl import PARAMS
    with pytest.raises(StackConfigError, match=r"stack\.params\.reader_rows: must be \[top, bottom\], fractions of "
                                               r"the image height"):
        resolve("text_mcl", PARAMS, {"landmarks": "x.yaml", "reader_rows": value})
    resolved = resolve("text_mcl", PARAMS, {"landmarks": "x.yaml"})
    assert resolved["reader_rows"] == (ReaderParams.band_top, ReaderParams.band_bottom) == (0.0, 0.5)
    assert resolve("text_mcl", PARAMS, {"landmarks": "x.yaml", "reader_rows": [0.1, 0.4]})["reader_rows"] == (0.1, 0.4)


def test_text_mcl_reads_its_reader_window(tmp_path):
    """The params reach the doorplate reader Text-MCL reads with."""
    from stack.maps import OccupancyGrid
    from stack.text.text_mcl import create
    landmarks = "scenarios/maps/paper001_text_landmarks.yaml"
    grid = OccupancyGrid(np.zeros((20, 20), dtype=np.int8), 0.05)
    mcl = create(grid, {"landmarks": landmarks, "reader_rows": list(ROWS), "reader_columns": list(COLUMNS)},
                 np.random.default_rng(0))
    assert mcl.reader_params == ReaderParams(band_top=ROWS[0], band_bottom=ROWS[1], band_left=COLUMNS[0],
                                             band_right=COLUMNS[1])
