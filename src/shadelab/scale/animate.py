"""Animations: frames of one scene whose fields go from one value to another, and whose camera
may turn about its ``look_at``::

    shadelab.animate("scene.toml", {"materials.shiny.n": (1, 200)}, frames=120, orbit=360,
                     output="n.mp4")

Frame f of F has t = f / (F - 1): a field given as (a, b) (``a..b`` on the command line) is
(1 - t) a + t b, vectors component by component, the nearest whole number for a field that
holds one. ``orbit`` degrees turn the camera about ``look_at`` around ``up`` (``Camera.orbit``)
over the animation, frame f at orbit f / F, so a whole turn loops without a frame twice. The
frames render as a sweep's do (``sweep.Frames``), then go to a video by the output's suffix:
.mp4 (H.264) or .webm (VP9) through imageio-ffmpeg, .gif through Pillow, or without a suffix a
folder of PNG frames (resumable, as a sweep's).
"""

import shutil
import tempfile
from pathlib import Path

from ..image import output_folder, replace_file
from ..scene.edit import field_value, with_field
from ..scene.fields import SceneError, integer, number
from .cluster import check
from .folder import FrameFolder
from .params import MAX_FRAMES, Span, is_whole, plain, span
from .sweep import SIZE_KEYS, Frames, Lazy, Sweep, in_file, opened

VIDEOS = {".mp4": "libx264", ".webm": "libvpx-vp9", ".gif": None}
MAX_FPS = 1000
MIN_FPS = 0.01      # a frame every 100 s (ffmpeg takes fps to 6 decimals, a GIF a frame's 655.35 s at most)
MAX_ORBIT = 360 * MAX_FRAMES    # degrees: a turn a frame at the most frames (f x orbit stays finite)
ORBIT = "orbit"     # the key of the camera's turn, in degrees, in a frame's values


def animate(scene, values=None, *, frames=60, orbit=0.0, fps=30, output=None, client=None, workers=None,
            scheduler=None, force=False, progress=True):
    """Render ``frames`` frames of ``scene`` (a Scene or a scene file's path) with ``values``
    {field path: (a, b) or a params.Span, or a value every frame has (a vector as a list)} and
    the camera turned by ``orbit``
    degrees over them. Returns a Sweep (its one axis "frame"; with an orbit each frame's values
    include "orbit", the degrees the camera has turned at it).

    ``output``: a .mp4, .webm or .gif file (at ``fps`` frames a second, MIN_FPS to MAX_FPS),
    ``orbit`` at most MAX_ORBIT degrees either way, or a folder of PNG
    frames with frames.csv (run again, the frames there for the same scene and values are
    kept, unless ``force``); None keeps the frames in the Sweep only. ``client``, ``workers``
    and ``scheduler`` say where the frames render, as for ``sweep``.
    """
    scene, base, source = opened(scene)
    count = integer(frames, "frames", 1, MAX_FRAMES)
    orbit = number(orbit, "orbit", -MAX_ORBIT, MAX_ORBIT)
    fps = number(fps, "fps", MIN_FPS, MAX_FPS)
    video = _video(output)
    spans = {}
    try:
        for key, value in (values or {}).items():
            if isinstance(value, tuple):
                if len(value) != 2:
                    raise SceneError(f"expected (a, b), from a at the first frame to b at the last, got {len(value)} "
                                     "values", key)
                value = span(*(plain(v) for v in value), key)
            if isinstance(value, Span):
                if key in SIZE_KEYS:
                    raise SceneError("the frames of an animation share one size: give it one value", key)
                spans[key] = (value, is_whole(field_value(scene, key)))
            else:
                scene = with_field(scene, key, plain(value), base)
    except SceneError as error:
        raise in_file(error, source) from None

    def changes(f):                 # frame f's values of the spanned fields, and its yaw
        t = f / (count - 1) if count > 1 else 0.0
        return [(key, span.at(t, whole)) for key, (span, whole) in spans.items()], orbit * f / count

    def params(f):
        values, yaw = changes(f)
        return {**dict(values), **({ORBIT: yaw} if orbit else {})}

    def edits(f):
        values, yaw = changes(f)
        if orbit:
            frame = scene
            for key, value in values:
                frame = with_field(frame, key, value, base)
            values.append(("camera.position", frame.camera.orbit(yaw).position.tolist()))
        return values

    frames = Frames(scene, base, source, Lazy(count, edits), Lazy(count, params))
    frames.check()
    check(client, workers, scheduler)
    keys = [*spans, *([ORBIT] if orbit else [])]
    folder = FrameFolder(output, count, keys, table="frames.csv") if output is not None and not video else None
    if video:
        output_folder(Path(output).parent)
    kind = "pixels" if video else "png" if folder is not None else "image"
    stored, _, rendered = frames.render(kind, client, workers, scheduler, folder, force, progress, "animation")
    files = [save_video(stored, output, fps)] if video else [folder.folder / folder.table] if folder else []
    return Sweep(frames.params, [("frame", list(range(count)))], stored, rendered, files)


def save_video(pixels, path, fps):
    """Write frames ((H, W, 3) uint8 each) as the video ``path`` names by its suffix, at ``fps``
    frames a second: written beside it and renamed over it."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        from PIL import Image

        pictures = [Image.fromarray(p, "RGB") for p in pixels]
        times = gif_durations(len(pictures), fps)
        replace_file(path, lambda stream: pictures[0].save(stream, format="GIF", save_all=True,
                                                       append_images=pictures[1:], duration=times, loop=0))
        return path
    try:
        import imageio_ffmpeg
    except ImportError:
        raise SceneError(f'writing {suffix} needs imageio-ffmpeg (imageio_ffmpeg is missing): '
                         'pip install "shadelab[scale]"', "output") from None
    height, width = pixels[0].shape[:2]
    with tempfile.TemporaryDirectory(prefix="shadelab-") as folder:
        encoded = Path(folder, "video" + suffix)
        try:
            writer = imageio_ffmpeg.write_frames(str(encoded), (width, height), fps=fps, codec=VIDEOS[suffix],
                                                 quality=8, macro_block_size=2, ffmpeg_log_level="quiet")
            writer.send(None)
            for frame in pixels:
                writer.send(frame)
            writer.close()
            source = open(encoded, "rb")
        except (OSError, RuntimeError) as error:
            raise SceneError(f'ffmpeg could not write "{path}": {error}', "output") from None
        with source:
            replace_file(path, lambda stream: shutil.copyfileobj(source, stream))
    return path


def gif_durations(count, fps):
    """The times of ``count`` GIF frames in ms, at ``fps`` frames a second: a GIF holds
    hundredths of a second, so frame f lasts round(100 (f + 1) / fps) - round(100 f / fps) of
    them (at 30 fps: 30, 30, 40, 30, ... ms, whose mean is 1000 / 30), and at least one."""
    ends = [round(100 * f / fps) for f in range(count + 1)]
    return [10 * max(1, b - a) for a, b in zip(ends[:-1], ends[1:])]


def _video(output):
    """Whether ``output`` names a video (else a folder, or None); a SceneError for another suffix."""
    if output is None or Path(output).is_dir() or not Path(output).suffix:
        return False
    if Path(output).suffix.lower() not in VIDEOS:
        raise SceneError(f'cannot write "{output}": an animation is written as {", ".join(VIDEOS)} or to a folder '
                         "(a name without a suffix) of PNG frames", "output")
    return True
