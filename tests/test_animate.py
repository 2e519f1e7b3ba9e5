"""Animations: values interpolated over the frames, the camera's orbit, and the video files."""

import dataclasses

import numpy as np
import pytest
from PIL import Image

import shadelab
from shadelab.scale.animate import animate, save_video
from shadelab.scale.params import Span

from conftest import run

SMALL = {"render.width": 32, "render.height": 16}


def test_values_go_from_a_at_the_first_frame_to_b_at_the_last(spheres):
    result = animate(spheres, {"materials.left.n": Span(1, 201), "camera.position": ([0, 0, 6], [0, 1, 4]),
                               "render.samples": (1, 4), "render.renderer": "raytrace", **SMALL},
                     frames=5, workers=1, progress=False)
    n = [p["materials.left.n"] for p in result.params]
    assert n == [1, 51, 101, 151, 201]
    assert [p["camera.position"] for p in result.params][::2] == [[0, 0, 6], [0, 0.5, 5], [0, 1, 4]]
    samples = [p["render.samples"] for p in result.params]
    assert samples == [1, 2, 2, 3, 4] and all(isinstance(s, int) for s in samples)   # the nearest whole number
    assert result.axes == [("frame", [0, 1, 2, 3, 4])] and result.images.shape == (5, 16, 32, 3)
    scene = shadelab.load_scene(spheres)
    scene.materials["left"].n = 101
    middle = dataclasses.replace(scene, camera=shadelab.Camera(position=[0, 0.5, 5], fov=20))
    assert np.array_equal(result.images[2], shadelab.render(middle, renderer="raytrace", samples=2, width=32,
                                                            height=16, progress=False))


def test_an_orbit_turns_the_camera_about_look_at_a_whole_turn_looping(spheres):
    result = animate(spheres, SMALL, frames=4, orbit=360, workers=1, progress=False)
    assert [p["orbit"] for p in result.params] == [0, 90, 180, 270]
    camera = shadelab.load_scene(spheres).camera
    for image, yaw in zip(result.images, (0, 90, 180, 270)):
        scene = dataclasses.replace(shadelab.load_scene(spheres), camera=camera.orbit(yaw))
        assert np.array_equal(image, shadelab.render(scene, width=32, height=16, progress=False))
    assert not np.array_equal(result.images[0], result.images[1])


def test_an_mp4_and_a_gif_hold_every_frame(capsys, tmp_path, spheres):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    for name in ("n.mp4", "n.gif", "n.webm"):
        status, out, err = run(capsys, "animate", spheres, "--frames", 6, "--set", "materials.center.n=1..200",
                               "--set", "render.width=32", "--set", "render.height=16", "--orbit", 90, "--fps", 10,
                               "-o", tmp_path / name, "--workers", 1)
        assert (status, out, err) == (0, f"{tmp_path / name}\n", "")
    frames = imageio_ffmpeg.read_frames(str(tmp_path / "n.mp4"))
    meta = next(frames)
    assert meta["size"] == (32, 16) and meta["fps"] == 10 and sum(1 for _ in frames) == 6
    assert sum(1 for _ in imageio_ffmpeg.read_frames(str(tmp_path / "n.webm"))) - 1 == 6
    with Image.open(tmp_path / "n.gif") as gif:
        assert (gif.n_frames, gif.size, gif.info["duration"]) == (6, (32, 16), 100)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["n.gif", "n.mp4", "n.webm"]     # nothing else left


def test_a_folder_of_frames_with_their_values(capsys, tmp_path, spheres):
    output = tmp_path / "frames"
    status, out, _ = run(capsys, "animate", spheres, "--frames", 3, "--set", "ambient.intensity=0..0.5", "--set",
                         "render.width=32", "--set", "render.height=16", "-o", output, "--workers", 1)
    assert (status, out) == (0, f"{output}\n")
    assert (output / "frames.csv").read_text() == "frame,ambient.intensity\n0,0\n1,0.25\n2,0.5\n"
    assert sorted(p.name for p in output.glob("frame_*.png")) == ["frame_0000.png", "frame_0001.png",
                                                                  "frame_0002.png"]


@pytest.mark.parametrize("arguments, message", [
    (["--set", "materials.left.n=1,5"], "{scene}: materials.left.n: an animation takes one value or a..b (from a at "
                                        "the first frame to b at the last), got 2 values"),
    (["--set", "materials.left.n=1..x"], '{scene}: materials.left.n: malformed interpolation "1..x" (expected a..b, '
                                         "from a at the first frame to b at the last: numbers, or vectors of one "
                                         "length)"),
    (["--set", "materials.left.ks=0..3"], "{scene}: materials.left.ks: must be between 0 and 1, got 2"),
    (["--set", "render.width=16..32"], "{scene}: render.width: the frames of an animation share one size: give it "
                                       "one value"),
    (["--frames", "0"], "--frames: must be between 1 and 1000000, got 0"),
    (["--orbit", "inf"], "--orbit: expected a finite number, got inf"),
    (["--fps", "-5"], "--fps: must be between 0.01 and 1000, got -5"),
    (["--fps", "0"], "--fps: must be between 0.01 and 1000, got 0"),
    (["-o", "{tmp}/n.avi"], 'output: cannot write "{tmp}/n.avi": an animation is written as .mp4, .webm, .gif or to a '
                            "folder (a name without a suffix) of PNG frames"),
])
def test_a_bad_animation_is_one_line_and_exit_2(capsys, tmp_path, spheres, arguments, message):
    arguments = [a.format(tmp=tmp_path) for a in arguments]
    output = [] if "-o" in arguments else ["-o", tmp_path / "n.mp4"]
    status, out, err = run(capsys, "animate", spheres, "--frames", 4, *arguments, *output, "--workers", 1)
    assert (status, out, err) == (2, "", f"shadelab: {message.format(scene=spheres, tmp=tmp_path)}\n")
    assert list(tmp_path.iterdir()) == []


def test_a_gif_keeps_the_mean_frame_rate_in_hundredths_of_a_second(tmp_path):
    pixels = [np.full((4, 4, 3), 40 * k, np.uint8) for k in range(6)]     # six different frames
    save_video(pixels, tmp_path / "a.gif", 30)
    with Image.open(tmp_path / "a.gif") as gif:
        times = []
        for k in range(gif.n_frames):
            gif.seek(k)
            times.append(gif.info["duration"])
    assert times == [30, 40, 30, 30, 40, 30] and sum(times) == 6 * 1000 / 30       # 1000 / 30 ms a frame on average
