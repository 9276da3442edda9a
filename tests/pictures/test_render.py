"""Pictures: stick-figure renders (GIF, PNG sheets, MP4 when ffmpeg exists) and the report plots.

Every picture is decoded with Pillow and checked for size, frame count and content; the projection test checks
that joints are drawn where ``project`` says.
"""

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from mocapshape.errors import ArgumentError, MotionDataError, OutputError, SkeletonMismatchError
from mocapshape.io.bvh import read_bvh
from mocapshape.io.bvh_parse import parse_bvh
from mocapshape.operations.alignment import align
from mocapshape.operations.blending import blend_series
from mocapshape.operations.closing import close
from mocapshape.pictures.camera import fit_cameras, project
from mocapshape.pictures.plots import plot_blend, plot_close, plot_distances, plot_warp, pose_distance_curve
from mocapshape.pictures.render import GIF_MAX_FPS, ffmpeg_available, frame_plan, render_motions
from mocapshape.pictures.scene import CONTACT_COLOR, JOINT_COLOR

from conftest import FIXTURES, run_cli, shared

JOINT_RGB = np.array([int(JOINT_COLOR[i : i + 2], 16) for i in (1, 3, 5)])


@pytest.fixture(scope="module")
def walk12():
    return read_bvh(FIXTURES / "cmu_12_01_walk.bvh", warnings=[])


@pytest.fixture(scope="module")
def walk():
    return read_bvh(FIXTURES / "cmu_131_01_walk.bvh", warnings=[])


@pytest.fixture(scope="module")
def hop():
    return read_bvh(FIXTURES / "cmu_131_03_hop.bvh", warnings=[])


def frames_of(path):
    """All frames of a picture as RGB arrays."""
    image = Image.open(path)
    result = []
    for k in range(getattr(image, "n_frames", 1)):
        image.seek(k)
        result.append(np.asarray(image.convert("RGB")).astype(int))
    return result


def assert_not_blank(pixels, threshold=20.0):
    assert pixels.std(axis=(0, 1)).mean() > np.sqrt(threshold), "picture looks blank"


def is_joint_colour(pixels):
    return np.all(np.abs(pixels - JOINT_RGB) <= 12, axis=-1)


# --- timing rule ---------------------------------------------------------------------------------------------------


def test_frame_plan_subsamples_120_fps_gifs_to_40_fps(walk):
    motion = walk.frames(1, 501)
    rate, plan = frame_plan([motion])
    assert rate == pytest.approx(motion.fps / 3) and rate <= GIF_MAX_FPS
    assert plan.shape == (167, 1) == (math.ceil(500 / 3), 1)
    assert np.array_equal(plan[:, 0], np.arange(0, 500, 3))
    rate, plan = frame_plan([motion], gif=False)
    assert rate == pytest.approx(motion.fps) and np.array_equal(plan[:, 0], np.arange(500))
    rate, plan = frame_plan([motion], fps=30)
    assert rate == 30 and len(plan) == 1 + math.floor(499 / motion.fps * 30) == 125
    assert np.array_equal(plan[:5, 0], [0, 4, 8, 12, 16])


def test_frame_plan_of_motions_of_different_lengths_holds_the_shorter(walk, hop):
    short, long = walk.frames(1, 31), hop.frames(1, 91)
    _rate, plan = frame_plan([short, long])
    assert plan.shape == (30, 2)
    assert plan[-1].tolist() == [29, 87] and plan[15:, 0].max() == 29
    assert np.all(np.diff(plan[:, 1]) > 0), "every output frame shows a new frame of the longest motion"


# --- renders -------------------------------------------------------------------------------------------------------


def test_gif_has_the_predicted_size_frame_count_and_timing(walk, tmp_path):
    path = tmp_path / "walk.gif"
    result = render_motions(walk, path, frame_range=(1, 61), size=(320, 240))
    pictures = frames_of(path)
    assert result.frames == len(pictures) == 20
    assert Image.open(path).size == (320, 240)
    for picture in pictures[::5]:
        assert_not_blank(picture)
    assert np.abs(pictures[0] - pictures[-1]).sum() > 0, "the figure does not move"
    image = Image.open(path)
    durations = []
    for k in range(image.n_frames):
        image.seek(k)
        durations.append(image.info["duration"])
    assert np.mean(durations) == pytest.approx(1000 / result.fps, abs=1.5)


def test_png_contact_sheet_of_one_motion(walk, tmp_path):
    path = tmp_path / "sheet.png"
    result = render_motions(walk, path, frame_range=(1, None), size=(300, 200))
    image = Image.open(path)
    assert result.frames == 8 and image.size == (4 * 300, 2 * 200)
    pixels = np.asarray(image.convert("RGB")).astype(int)
    for cell in range(8):
        x, y = cell % 4 * 300, cell // 4 * 200
        assert_not_blank(pixels[y + 2 : y + 200, x + 2 : x + 300])


def test_compare_sheet_has_one_labelled_panel_per_motion_on_one_scale(walk, hop, tmp_path):
    a, b = walk.frames(1, 241), hop.frames(1, 241)
    cameras = fit_cameras([a, b], (600, 240))
    assert cameras[0].scale == pytest.approx(cameras[1].scale)
    assert np.allclose(cameras[0].right, cameras[1].right) and np.allclose(cameras[0].up, cameras[1].up)
    point = a.world_positions()[0, 0]
    assert project(point, cameras[0])[1] == pytest.approx(project(point, cameras[1])[1]), "heights differ by panel"
    assert project(point, cameras[1])[0] - project(point, cameras[0])[0] > 100
    path = tmp_path / "compare.png"
    render_motions([walk, hop], path, labels=["walk", "hop"], frame_range=(1, 241), size=(600, 240))
    pixels = np.asarray(Image.open(path).convert("RGB")).astype(int)
    assert pixels.shape == (8 * 240, 600, 3)
    for row in range(8):
        for panel in range(2):
            assert_not_blank(pixels[row * 240 + 2 : (row + 1) * 240, panel * 300 + 2 : (panel + 1) * 300])


def check_joints_where_projected(picture, motion, camera, frame=0, hidden=()):
    """Every joint's predicted pixel (or a neighbour) has the joint colour (but the ``hidden`` joints')."""
    pixels = project(motion.world_positions()[frame, : motion.skeleton.joint_count], camera)
    misses = []
    for name, (x, y) in zip(motion.skeleton.joint_names, pixels):
        if name in hidden:
            continue
        column, row = int(np.floor(x)), int(np.floor(y))
        patch = picture[max(row - 1, 0) : row + 2, max(column - 1, 0) : column + 2]
        if not is_joint_colour(patch).any():
            misses.append((name, round(x, 1), round(y, 1)))
    assert not misses, f"no joint drawn at the projected pixel of {misses}"
    return pixels


@pytest.mark.parametrize("suffix", [".png", ".gif"])
def test_joints_are_drawn_at_the_projected_pixels(walk12, tmp_path, suffix):
    tpose = walk12.frames(0, 1)
    path = tmp_path / f"tpose{suffix}"
    result = render_motions(walk12, path, frame_range=(0, 1), size=(640, 480))
    (picture,) = frames_of(path)
    assert result.frames == 1 and picture.shape == (480, 640, 3)
    pixels = check_joints_where_projected(picture, tpose, fit_cameras([tpose], (640, 480))[0])
    names = tpose.skeleton.joint_names
    head, foot = pixels[names.index("Head")], pixels[names.index("LeftFoot")]
    left, right = pixels[names.index("LeftHand")], pixels[names.index("RightHand")]
    assert head[1] < foot[1] - 200, "the up axis is not up on screen"
    assert left[0] > right[0] + 150, "the T-pose is not seen from the front (or the picture is mirrored)"
    # a point of the background far from the body is not drawn on
    assert not is_joint_colour(picture[10:60, 10:60]).any()


def test_joints_are_drawn_at_the_projected_pixels_in_every_panel(walk, hop, tmp_path):
    a, b = walk.frames(100, 101), hop.frames(100, 101)
    path = tmp_path / "two.png"
    render_motions([walk, hop], path, frame_range=(100, 101), size=(800, 400))
    picture = frames_of(path)[0]
    cameras = fit_cameras([a, b], (800, 400))
    check_joints_where_projected(picture, a, cameras[0])
    pixels = check_joints_where_projected(picture, b, cameras[1])
    assert pixels[:, 0].min() > 400, "the second motion is not in the right panel"


Z_UP_BVH = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT LeftLeg
\t{
\t\tOFFSET 3 0 -9
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 0 -9
\t\t}
\t}
\tJOINT RightLeg
\t{
\t\tOFFSET -3 0 -9
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 0 -9
\t\t}
\t}
\tJOINT Head
\t{
\t\tOFFSET 0 0 12
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 0 4
\t\t}
\t}
}
MOTION
Frames: 3
Frame Time: 0.04
0 0 18 0 0 0 0 0 0 0 0 0 0 0 0
0 5 18 0 0 0 20 0 0 -20 0 0 0 0 0
0 10 18 0 0 0 0 0 0 0 0 0 0 0 0
"""


def test_a_z_up_file_is_drawn_with_z_up(tmp_path):
    motion = parse_bvh(Z_UP_BVH, source="zup.bvh", warnings=[])
    assert motion.up_axis() == 2
    path = tmp_path / "zup.gif"
    assert render_motions(motion, path, size=(200, 300)).frames == 3
    pictures = frames_of(path)
    camera = fit_cameras([motion], (200, 300))[0]
    for k, picture in enumerate(pictures):
        pixels = check_joints_where_projected(picture, motion, camera, frame=k)
        assert pixels[3, 1] < pixels[0, 1] < pixels[1, 1], "head above hips above the legs"


def test_render_errors(walk, tmp_path):
    with pytest.raises(ArgumentError, match=r"use \.gif"):
        render_motions(walk, tmp_path / "a.jpg")
    with pytest.raises(MotionDataError):
        render_motions(walk, tmp_path / "a.gif", frame_range=(5000, 6000))
    with pytest.raises(ArgumentError, match="fps"):
        render_motions(walk, tmp_path / "a.gif", fps=-5)
    with pytest.raises(ArgumentError, match="too small"):
        render_motions(walk, tmp_path / "a.gif", size=(10, 10))
    with pytest.raises(OutputError, match="does not exist"):
        render_motions(walk, tmp_path / "missing" / "a.gif", frame_range=(1, 3))
    assert list(tmp_path.iterdir()) == []


def test_mp4_needs_ffmpeg(walk, tmp_path):
    path = tmp_path / "a.mp4"
    if not ffmpeg_available():
        with pytest.raises(ArgumentError, match="ffmpeg"):
            render_motions(walk, path, frame_range=(1, 31))
        assert not path.exists()
    else:
        result = render_motions(walk, path, frame_range=(1, 31), size=(321, 241))
        assert result.frames == 30 and b"ftyp" in path.read_bytes()[:16]
        imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
        frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
        assert frames == 30 and seconds == pytest.approx(30 / 120, abs=0.02)


def test_core_modules_import_no_cli_libraries():
    code = (
        "import sys, mocapshape.pictures.render, mocapshape.pictures.plots; "
        "bad = [m for m in ('click', 'rich', 'matplotlib.pyplot') if m in sys.modules]; assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# --- plots ---------------------------------------------------------------------------------------------------------


def check_plot(path, size):
    image = Image.open(path)
    assert image.format == "PNG" and image.size == size
    assert_not_blank(np.asarray(image.convert("RGB")).astype(int))


def test_plot_warp(walk, hop, tmp_path):
    a, b = walk.frames(1, 200), hop.frames(1, 250)
    report = align(a, b).report()
    plot_warp(report, tmp_path / "warp.png")
    check_plot(tmp_path / "warp.png", (800, 560))


def distance_like_report(files, labels=None, pair=False):
    """A report shaped like the distance command's (files, distance, unaligned, labels, pair)."""
    rng = np.random.default_rng(0)
    n = len(files)
    matrix = rng.uniform(1, 10, (n, n))
    matrix = (matrix + matrix.T) / 2
    np.fill_diagonal(matrix, 0)
    report = {"files": files, "distance": matrix.tolist(), "unaligned": (1.5 * matrix).tolist()}
    if labels:
        report["labels"] = labels
    if pair:
        shares = rng.dirichlet(np.ones(31))
        report["pair"] = {
            "forward": 3.0,
            "per_joint": [{"joint": f"Joint{k}", "squared": 9 * s, "share": s} for k, s in enumerate(shares)],
        }
    return report


def test_plot_distances_pair_matrix_and_reference(tmp_path):
    plot_distances(distance_like_report(["a/walk.bvh", "b/hop.bvh"], pair=True), tmp_path / "pair.png")
    check_plot(tmp_path / "pair.png", (800, 640))
    files = [f"clip{k}.bvh" for k in range(7)]
    labels = ["walk", "hop", "walk", "run", "hop", "walk", "run"]
    plot_distances(distance_like_report(files, labels), tmp_path / "matrix.png")
    check_plot(tmp_path / "matrix.png", (800, 640))
    plot_distances(distance_like_report([f"c{k}" for k in range(60)]), tmp_path / "big.png", size=(500, 500))
    check_plot(tmp_path / "big.png", (500, 500))
    one = {"files": files, "reference": "ref.bvh", "distance": list(range(7)), "unaligned": list(range(7))}
    plot_distances(one, tmp_path / "reference.png")
    check_plot(tmp_path / "reference.png", (800, 640))


def test_plot_close(walk12, tmp_path):
    report = close(walk12.frames(1, 200), tolerance=1e-6).report()
    plot_close(report, tmp_path / "close.png")
    check_plot(tmp_path / "close.png", (1000, 560))


def test_pose_distance_curve(walk, hop):
    a = walk.frames(1, 102)  # 101 frames: every other frame is 51 frames at the same normalized times
    assert np.allclose(pose_distance_curve(a, a), 0, atol=1e-7)
    # pre-rotating one joint by 30 degrees about its first Euler axis moves it by exactly 30 degrees
    column = a.skeleton.channel_starts[a.skeleton.index("LeftShoulder")]
    values = np.array(a.channel_values)
    values[:, column] += 30
    turned = replace(a, channel_values=values)
    assert np.allclose(pose_distance_curve(turned, a), np.radians(30), atol=1e-9)
    # the reference is sampled at the same normalized time, whatever its frame count
    every_other = replace(a, channel_values=a.channel_values[::2])
    assert np.allclose(pose_distance_curve(every_other, a), 0, atol=1e-7)
    assert pose_distance_curve(a, hop.frames(1, 102)).mean() > 0.3
    bad = parse_bvh(Z_UP_BVH, warnings=[])
    with pytest.raises(SkeletonMismatchError):
        pose_distance_curve(bad, a)


def test_plot_blend(walk, hop, tmp_path):
    a, b = walk.frames(1, 150), hop.frames(1, 180)
    blended = blend_series(a, b, [0.0, 0.5]).motions
    assert np.allclose(pose_distance_curve(blended[0], a), 0, atol=1e-6)
    plot_blend(blended[1], a, b, tmp_path / "blend.png", fraction=0.5)
    check_plot(tmp_path / "blend.png", (800, 500))


def test_render_command_and_plot_options_write_pictures(tmp_path):
    from PIL import Image

    walk, hop = FIXTURES / "cmu_131_01_walk.bvh", FIXTURES / "cmu_131_03_hop.bvh"
    gif = tmp_path / "pair.gif"
    result = run_cli("render", walk, "--compare", hop, "-o", gif, "--frames", "1:61", "--size", "320x200")
    assert result.exit_code == 0, result.stderr
    with Image.open(gif) as image:
        assert image.size == (320, 200) and image.n_frames == 20  # 1 + floor(59 / 120 * 40): 60 frames shown at 40 fps
    assert run_cli("render", walk, "-o", tmp_path / "x.gif", "--size", "10x10").exit_code == 2
    runs = [
        ("align", walk, hop, "-o", tmp_path / "a.bvh", "--frames", "1:200"),
        ("blend", walk, hop, "-o", tmp_path / "b.bvh", "--range", "1:200"),
        ("close", FIXTURES / "cmu_12_01_walk.bvh", "-o", tmp_path / "c.bvh", "--range", "1:"),
        ("distance", walk, hop, "--frames", "1:200", "--json"),
    ]
    for k, arguments in enumerate(runs):
        picture = tmp_path / f"plot{k}.png"
        result = run_cli(*arguments, "--plot", picture)
        assert result.exit_code == 0, result.stderr
        with Image.open(picture) as image:
            pixels = np.asarray(image.convert("L"), float)
        assert pixels.std() > 10, arguments[0]


# --- follow camera, planted feet, static reference roots (issue 11) -------------------------------------------------

CONTACT_RGB = np.array([int(CONTACT_COLOR[i : i + 2], 16) for i in (1, 3, 5)])


def is_contact_colour(pixels):
    return np.all(np.abs(pixels - CONTACT_RGB) <= 12, axis=-1)


def test_a_follow_camera_keeps_the_figure_large_and_draws_joints_where_it_projects(walk12, tmp_path):
    motion = walk12.frames(1, None)
    fixed, follow = fit_cameras([motion], (640, 480), camera="fixed")[0], fit_cameras([motion], (640, 480), "follow")[0]
    assert fit_cameras([motion], (640, 480))[0].track is None  # 2.3 body heights of travel: "auto" stays fixed
    assert follow.scale > 1.5 * fixed.scale and follow.track is not None and follow.track.shape == (523, 3)
    path = tmp_path / "follow.png"
    render_motions(motion, path, size=(640, 480), camera="follow", contacts=False)
    pictures = frames_of(path)
    _, plan = frame_plan([motion], gif=False)
    picks = np.unique(np.round(np.linspace(0, len(plan) - 1, 8)).astype(int))
    for cell, pick in enumerate(picks):  # every cell: the joints where the camera of that frame projects them
        x, y = cell % 4 * 640, cell // 4 * 480
        check_joints_where_projected(pictures[0][y : y + 480, x : x + 640], motion, follow.at(int(pick)), int(pick))
    assert (
        run_cli("render", FIXTURES / "cmu_12_01_walk.bvh", "-o", tmp_path / "x.gif", "--camera", "sideways").exit_code
        == 2
    )


def test_auto_camera_follows_a_long_walk():
    walk = read_bvh(shared("bandai1/dataset-1_walk_sad_001.bvh"))
    assert fit_cameras([walk])[0].track is not None  # 4.7 body heights of travel


def test_planted_feet_are_drawn_in_the_contact_colour(walk12, tmp_path):
    motion = walk12.frames(1, None)
    drawn, plain = tmp_path / "feet.png", tmp_path / "plain.png"
    render_motions(motion, drawn, frame_range=(150, 151), size=(640, 480))  # the left foot is planted there
    render_motions(motion, plain, frame_range=(150, 151), size=(640, 480), contacts=False)
    assert is_contact_colour(frames_of(drawn)[0]).sum() > 20
    assert not is_contact_colour(frames_of(plain)[0]).any()


def test_a_static_reference_root_is_not_drawn_as_a_bone_to_the_pelvis(tmp_path):
    walk = read_bvh(shared("bandai1/dataset-1_walk_normal_001.bvh"))
    frame = walk.frames(100, 101)
    path = tmp_path / "bandai.png"
    render_motions(walk, path, frame_range=(100, 101), size=(640, 480), camera="fixed")
    picture = frames_of(path)[0]
    camera = fit_cameras([frame], (640, 480), camera="fixed")[0]
    origin, hips = project(frame.world_positions()[0, :2], camera)  # joint_Root at the origin, then Hips
    for share in (0.3, 0.5, 0.7):  # along the segment from the origin to the hips: background only
        x, y = origin + share * (hips - origin)
        if 0 <= x < 640 and 0 <= y < 480:
            patch = picture[int(y) - 1 : int(y) + 2, int(x) - 1 : int(x) + 2]
            assert np.all(patch > 180), f"something drawn at {share} of the way from the origin to the hips"
    check_joints_where_projected(picture, frame, camera, hidden=("joint_Root",))
