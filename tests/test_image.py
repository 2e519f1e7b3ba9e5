"""Float images to pixels and files: the lecture's linear encoding, sRGB, inline display, the
formats written, and a write that fails (through the API and the command line): one line naming
the file and the cause, the previous file kept, no file left behind; the modes of the files."""

import errno
import io
import os
import types
import warnings

import numpy as np
import OpenEXR
import pytest
from numpy.testing import assert_array_equal
from PIL import Image as PILImage

import shadelab
from shadelab.image import PICTURES, VALUES, contact_sheet, encode, formats, save_aov, save_image
from shadelab.scene.fields import SceneError

from conftest import run


def test_linear_encoding_is_clamp_times_255_rounded():
    values = np.array([[[-1.0, 0.0, 0.2], [0.5, 1.0, 7.0]]])
    assert_array_equal(encode(values), [[[0, 0, 51], [128, 255, 255]]])


def test_srgb_encoding():
    assert_array_equal(encode(np.array([[[0.0, 0.5, 1.0]]]), "srgb"), [[[0, 188, 255]]])


def test_rendered_images_show_inline():
    scene = shadelab.Scene(render=shadelab.RenderSettings(width=8, height=6), ambient=1,
                           objects=[shadelab.Sphere(radius=1)])
    image = shadelab.render(scene)
    assert isinstance(image, np.ndarray) and image.dtype == np.float32 and image.shape == (6, 8, 3)
    # an Image by its _repr_png_, a Scene by the PNG formatter shadelab registers with IPython
    for png in (image._repr_png_(), shadelab._scene_png(scene)):
        picture = PILImage.open(io.BytesIO(png))
        assert picture.size == (8, 6)


def test_contact_sheet_lays_out_panels_with_captions():
    panels = [np.full((10, 20, 3), v) for v in (0.2, 0.4, 0.6)]
    sheet = contact_sheet(panels, 2, [[(10, "a")], [(10, "b")], [(10, "c")]], title="T")
    assert sheet.width == 2 * 20 + 3 * 6
    pixels = np.asarray(sheet)
    for value in (51, 102, 153):     # each 10 x 20 panel is there whole (captions may add a few more)
        assert 200 <= (pixels == value).all(axis=2).sum() <= 210


# Pillow's names for a one- or four-channel file (a bitmap, a greymap, a float map, SGI's grey and
# RGBA files) under which it writes a three-channel one, and its deprecated IM format
LEFT_OUT = {".pbm", ".pgm", ".pfm", ".bw", ".rgba", ".im"}
LOSSY = {"JPEG", "WEBP", "AVIF", "MPO"}
PIXELS = np.random.default_rng(1).random((5, 7, 3)).astype(np.float32)
GRADIENT = np.stack([*np.meshgrid(np.linspace(0.2, 0.8, 16), np.linspace(0.3, 0.6, 8)), np.full((8, 16), 0.5)], axis=2)


def picture(path):
    with PILImage.open(path) as read:
        read.load()
    return read


def _round_trips(image_format):
    """Whether Pillow writes an RGB image as ``image_format`` and reads it back as RGB at its size
    (larger than an icon's)."""
    buffer = io.BytesIO()
    try:
        with warnings.catch_warnings(action="ignore", category=DeprecationWarning):
            PILImage.new("RGB", (300, 257), (20, 140, 250)).save(buffer, format=image_format)
            back = PILImage.open(io.BytesIO(buffer.getvalue()))
            back.load()
    except (KeyError, OSError, ValueError):       # no writer, a refusal, no reader
        return False
    return back.mode == "RGB" and back.size == (300, 257)


def test_the_picture_formats_are_pillows_that_hold_an_rgb_image():
    PILImage.init()
    for suffix, image_format in PILImage.registered_extensions().items():
        if suffix in PICTURES:
            assert image_format == PICTURES[suffix] and _round_trips(image_format), suffix
        else:
            assert suffix in LEFT_OUT or not _round_trips(image_format), suffix


@pytest.mark.parametrize("suffix", [s for s in PICTURES if s in formats()])
def test_each_picture_format_holds_the_image(tmp_path, suffix):
    path = save_image(GRADIENT, tmp_path / f"out{suffix}")
    back = picture(path)
    assert back.mode == "RGB" and back.size == (16, 8)
    error = np.abs(np.asarray(back, dtype=int) - encode(GRADIENT)).max()
    assert error <= (16 if PICTURES[suffix] in LOSSY else 0)


@pytest.mark.parametrize("suffix", [".psd", ".xpm", ".fits", ".gif", ".ico", ".pdf", ".pbm", ".txt", ""])
def test_other_formats_are_refused_with_those_that_can(tmp_path, suffix):
    path = tmp_path / f"out{suffix}"
    with pytest.raises(SceneError) as caught:
        save_image(PIXELS, path)
    named = f'"{suffix}"' if suffix else "a name without a suffix"
    assert str(caught.value) == (f'output: cannot write "{path}": {named} is not a format for RGB images '
                                 f"(use {', '.join(formats())})")
    assert formats()[:2] == [".png", ".apng"] and formats()[-2:] == [".exr", ".npy"] and "\n" not in str(caught.value)
    assert list(tmp_path.iterdir()) == []


def _exr(path):
    channels = OpenEXR.File(str(path)).channels()
    return {name: channel.pixels for name, channel in channels.items()}


def test_exr_and_npy_keep_the_float_values(tmp_path):
    values = PIXELS * 40 - 10
    values[0, 0] = [np.inf, -np.inf, np.nan]
    image = shadelab.Image(values, "srgb")                  # the gamma of a picture, not of the values
    assert_array_equal(np.load(save_image(image, tmp_path / "a.npy")), values)
    assert np.load(tmp_path / "a.npy").dtype == np.float32
    pixels = _exr(save_image(image, tmp_path / "a.EXR"))["RGB"]
    assert pixels.dtype == np.float32 and pixels.shape == (5, 7, 3)
    assert_array_equal(pixels, values)
    header = OpenEXR.File(str(tmp_path / "a.EXR")).header()     # float32 pixels: stored as FLOAT, not HALF
    assert [c.name for c in header["channels"]] == ["B", "G", "R"]


@pytest.mark.parametrize("suffix", VALUES)
def test_aovs_keep_their_values_in_exr_and_npy_and_are_pictures_otherwise(tmp_path, suffix):
    depth = np.array([[1.5, np.inf], [2.25, 1e30]], np.float32)
    path = save_aov(depth, "depth", tmp_path / f"depth{suffix}")
    kept = _exr(path)["Y"] if suffix == ".exr" else np.load(path)
    assert kept.dtype == np.float32 and kept.shape == (2, 2)
    assert_array_equal(kept, depth)
    pixels = np.asarray(picture(save_aov(depth, "depth", tmp_path / "depth.png")))
    assert pixels.shape == (2, 2, 3) and pixels[0, 1].max() == 0 and pixels[0, 0].min() == 255


# -- a write that fails ---------------------------------------------------------------------

class FullDisk:
    """The file ``os.fdopen`` gives, on a disk with ``room`` bytes left: a write past them fails
    with ENOSPC (no ``fileno``, so that Pillow and NumPy write through ``write``)."""

    def __init__(self, handle, room):
        self.file, self.room = io.FileIO(handle, "wb"), room

    def write(self, data):
        size = memoryview(data).nbytes
        if size > self.room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= size
        return self.file.write(data)

    def fileno(self):
        raise io.UnsupportedOperation("fileno")

    def __getattr__(self, name):
        return getattr(self.file, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.file.close()


def full_disk(monkeypatch, room=64):
    monkeypatch.setattr(os, "fdopen", lambda handle, mode: FullDisk(handle, room))


def read_only(monkeypatch, folder, flag=os.ST_RDONLY):
    """``folder`` as this process sees it on a read-only file system (``flag``), or without the
    right to write into it (``flag`` 0), whoever runs the tests (root may write anywhere)."""
    access, statvfs, open_ = os.access, os.statvfs, os.open

    def denied(path, *args, **kwargs):
        return os.path.realpath(path) == os.path.realpath(folder)

    monkeypatch.setattr(os, "access", lambda path, *a, **k: not denied(path) and access(path, *a, **k))
    monkeypatch.setattr(os, "statvfs", lambda path: types.SimpleNamespace(f_flag=flag) if denied(path)
                        else statvfs(path))

    def refused(path, *args, **kwargs):
        if denied(os.path.dirname(path)):
            code = errno.EROFS if flag else errno.EACCES
            raise OSError(code, os.strerror(code), path)
        return open_(path, *args, **kwargs)

    monkeypatch.setattr(os, "open", refused)


def previous(tmp_path, name="out.png"):
    path = tmp_path / name
    path.write_bytes(b"previous image")
    return path


def assert_kept(tmp_path, *paths):
    for path in paths:
        assert path.read_bytes() == b"previous image"
    assert sorted(tmp_path.iterdir()) == sorted(paths)       # no temporary file left


@pytest.mark.parametrize("suffix", [".png", ".tif", ".exr", ".npy"])
def test_a_full_disk_is_one_line_and_keeps_the_previous_file(tmp_path, monkeypatch, suffix):
    output = previous(tmp_path, f"out{suffix}")
    full_disk(monkeypatch)
    with pytest.raises(SceneError) as caught:
        save_image(PIXELS, output)
    assert str(caught.value) == f'output: cannot write "{output}": no space left on device'
    assert caught.value.field == "output"
    assert_kept(tmp_path, output)


@pytest.mark.parametrize("flag, cause", [(os.ST_RDONLY, "read-only file system"), (0, "permission denied")])
def test_a_folder_that_cannot_be_written_is_one_line(tmp_path, monkeypatch, flag, cause):
    output = previous(tmp_path)
    read_only(monkeypatch, tmp_path, flag)
    with pytest.raises(SceneError) as caught:
        save_image(PIXELS, output)
    assert str(caught.value) == f'output: cannot write "{output}": {cause}'
    assert_kept(tmp_path, output)


def test_a_folder_that_refuses_only_the_write_is_one_line(tmp_path, monkeypatch):
    output = previous(tmp_path)
    read_only(monkeypatch, tmp_path)
    monkeypatch.setattr(os, "access", lambda *args, **kwargs: True)         # as a check may be wrong
    with pytest.raises(SceneError) as caught:
        save_image(PIXELS, output)
    assert str(caught.value) == f'output: cannot write "{output}": read-only file system'
    assert_kept(tmp_path, output)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a folder without write permission")
def test_a_folder_without_write_permission(tmp_path):
    output = previous(tmp_path)
    tmp_path.chmod(0o555)
    try:
        with pytest.raises(SceneError, match="permission denied"):
            save_image(PIXELS, output)
    finally:
        tmp_path.chmod(0o755)
    assert_kept(tmp_path, output)


def test_an_encoder_that_refuses_the_image_is_one_line(tmp_path):
    output = previous(tmp_path, "wide.webp")
    with pytest.raises(SceneError) as caught:
        save_image(np.zeros((1, 16384, 3)), output)
    assert str(caught.value).startswith(f'output: cannot write "{output}": encoding error')
    assert_kept(tmp_path, output)


def test_a_folder_in_place_of_the_file(tmp_path):
    (tmp_path / "out.png").mkdir()
    with pytest.raises(SceneError) as caught:
        save_image(PIXELS, tmp_path / "out.png")
    assert str(caught.value) == f'output: cannot write "{tmp_path / "out.png"}": it is a folder'


@pytest.mark.parametrize("length", [252, 253, 254, 255])
def test_the_longest_names_are_written(tmp_path, length):
    output = previous(tmp_path, "x" * (length - 4) + ".png")
    save_image(PIXELS, output)
    assert picture(output).size == (7, 5)
    assert [p.name for p in tmp_path.iterdir()] == [output.name]


def test_a_name_too_long_is_one_line(tmp_path):
    output = tmp_path / ("é" * 126 + ".png")                                 # 256 bytes, 130 characters
    with pytest.raises(SceneError) as caught:
        save_image(PIXELS, output)
    assert str(caught.value) == f'output: cannot write "{output}": file name too long (256 bytes, the most here is 255)'


# -- modes ----------------------------------------------------------------------------------

@pytest.fixture
def umask():
    """Set the process's umask for a test: ``umask(0o027)``."""
    saved = os.umask(0o022)
    yield os.umask
    os.umask(saved)


def mode(path):
    return os.stat(path).st_mode & 0o777


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002, 0o027])
@pytest.mark.parametrize("suffix", [".png", ".exr", ".npy"])
def test_a_new_file_has_the_mode_the_umask_gives(tmp_path, umask, mask, suffix):
    umask(mask)
    assert mode(save_image(PIXELS, tmp_path / f"new{suffix}")) == 0o666 & ~mask


def test_a_replaced_file_keeps_its_mode(tmp_path, umask):
    umask(0o077)
    output = previous(tmp_path)
    for kept in (0o644, 0o640, 0o604):
        output.chmod(kept)
        save_image(PIXELS, output)
        assert mode(output) == kept


# -- the command line -----------------------------------------------------------------------


def test_cli_output_naming_a_folder_exits_2_before_rendering(capsys, tmp_path, examples_dir, monkeypatch):
    monkeypatch.setattr("shadelab.rendering.render", None)                  # never reached
    status, _, err = run(capsys, "render", examples_dir / "slide08_ambient.toml", "-o", tmp_path)
    assert status == 2 and err == f'shadelab: output: cannot write "{tmp_path}": it is a folder\n'


def test_cli_aov_into_a_read_only_folder_exits_2_and_keeps_the_images(capsys, tmp_path, examples_dir, monkeypatch):
    kept = [previous(tmp_path, name) for name in ("out.png", "out_depth.png")]
    read_only(monkeypatch, tmp_path)
    status, out, err = run(capsys, "render", examples_dir / "slide08_ambient.toml", "-o", tmp_path / "out.png",
                           "--aov", "depth", "--width", 16, "--height", 8)
    assert status == 2 and out == ""
    assert err == f'shadelab: output: cannot write "{tmp_path / "out.png"}": read-only file system\n'
    assert_kept(tmp_path, *kept)


def test_cli_full_disk_exits_2_and_keeps_the_image(capsys, tmp_path, examples_dir, monkeypatch):
    output = previous(tmp_path)
    full_disk(monkeypatch)
    status, _, err = run(capsys, "render", examples_dir / "slide08_ambient.toml", "-o", output,
                         "--width", 16, "--height", 8, "-q")
    assert status == 2 and err == f'shadelab: output: cannot write "{output}": no space left on device\n'
    assert_kept(tmp_path, output)


def test_cli_aov_name_too_long_exits_2_before_rendering(capsys, tmp_path, examples_dir, monkeypatch):
    monkeypatch.setattr("shadelab.rendering.render", None)
    output = tmp_path / ("x" * 245 + ".png")                                # fits; its _diffuse does not
    status, _, err = run(capsys, "render", examples_dir / "slide08_ambient.toml", "-o", output, "--aov", "diffuse")
    assert status == 2
    assert err.endswith("_diffuse.png\": file name too long (257 bytes, the most here is 255)\n")


def test_cli_writes_the_aovs_at_full_precision_in_exr(capsys, tmp_path, examples_dir):
    output = tmp_path / "spheres.exr"
    status, out, _ = run(capsys, "render", examples_dir / "slide14_specular_n.toml", "-o", output,
                         "--aov", "depth,diffuse", "--width", 40, "--height", 20)
    assert status == 0 and out.split() == [str(output), str(tmp_path / "spheres_depth.exr"),
                                           str(tmp_path / "spheres_diffuse.exr")]
    scene = shadelab.load_scene(examples_dir / "slide14_specular_n.toml")
    image, aovs = shadelab.render(scene, aovs=True, width=40, height=20, progress=False)
    assert_array_equal(_exr(output)["RGB"], image)
    depth = _exr(tmp_path / "spheres_depth.exr")["Y"]
    assert np.isinf(depth).any() and np.isfinite(depth).any()
    assert_array_equal(depth, aovs["depth"])
    assert_array_equal(_exr(tmp_path / "spheres_diffuse.exr")["RGB"], aovs["diffuse"])


def test_cli_files_have_the_mode_the_umask_gives(capsys, tmp_path, examples_dir, umask):
    umask(0o027)
    status, out, _ = run(capsys, "render", examples_dir / "slide08_ambient.toml", "-o", tmp_path / "a.png",
                         "--aov", "ambient,depth", "--width", 16, "--height", 8)
    assert status == 0 and [mode(path) for path in out.split()] == [0o640] * 3
    umask(0o002)
    status, out, _ = run(capsys, "figures", "-o", tmp_path / "figs", "--only", "slide08_ambient")
    assert status == 0 and [mode(path) for path in out.split()] == [0o664] * 2


def test_cli_figures_into_a_file_or_a_read_only_folder_exit_2(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr("shadelab.figures.write_figures", None)             # never reached
    previous(tmp_path, "figs")
    status, _, err = run(capsys, "figures", "-o", tmp_path / "figs", "--only", "slide08_ambient")
    assert status == 2 and err == f'shadelab: output: cannot make folder "{tmp_path / "figs"}": file exists\n'
    read_only(monkeypatch, tmp_path / "ro")
    (tmp_path / "ro").mkdir()
    status, _, err = run(capsys, "figures", "-o", tmp_path / "ro", "--only", "slide08_ambient")
    assert status == 2
    assert err == f'shadelab: output: cannot write into folder "{tmp_path / "ro"}": read-only file system\n'


def test_an_image_pickles_with_its_gamma():
    """A worker's Image reaches the client with its encoding (NumPy's pickling keeps no attribute)."""
    import pickle

    image = shadelab.Image(np.full((2, 3, 3), 0.25), gamma="srgb")
    back = pickle.loads(pickle.dumps(image))
    assert isinstance(back, shadelab.Image) and back.gamma == "srgb"
    assert back.dtype == np.float32
    assert_array_equal(back, image)
