"""Float RGB images to pixels and files: clamping, gamma, PNG, and contact sheets.

Linear encoding is the lecture's: value = round(clamp(I, 0, 1) * 255). ``srgb`` applies the
sRGB transfer curve to the clamped intensity first.
"""

import io
import os
import tempfile
import textwrap
import zlib
from pathlib import Path

import numpy as np

from .scene.fields import SceneError

# How the PNGs are compressed (the pixels are the same whatever the settings): zlib level 3,
# with its run-length strategy, which suits a rendering's smooth rows after PNG's filters.
# A 1920x1080 render is written in about 40% of the time of Pillow's default (level 6), and
# in about three quarters of level 3's time with the default strategy, for no more bytes.
PNG = {"compress_level": 3, "compress_type": zlib.Z_RLE}


class Image(np.ndarray):
    """A rendered image: an (H, W, 3) float32 array of linear, unclamped intensities that also
    shows itself inline in Jupyter (``_repr_png_``) with its scene's ``gamma``."""

    def __new__(cls, array, gamma="linear"):
        image = np.asarray(array, dtype=np.float32).view(cls)
        image.gamma = gamma
        return image

    def __array_finalize__(self, obj):
        self.gamma = getattr(obj, "gamma", "linear")

    def _repr_png_(self):
        return png_bytes(self, self.gamma)


def encode(image, gamma="linear"):
    """(H, W, 3) float intensities -> (H, W, 3) uint8 pixel values (NaN counts as 0)."""
    values = np.fmax(np.asarray(image, dtype=np.float32), 0.0)     # fmax takes 0 over NaN: NaN, -inf -> 0
    np.fmin(values, 1.0, out=values)                                # +inf -> 1
    if gamma == "srgb":
        values = np.where(values <= 0.0031308, 12.92 * values, 1.055 * values ** (1 / 2.4) - 0.055)
    values *= 255
    values += 0.5
    return values.astype(np.uint8)


def aov_picture(values, name):
    """An AOV as a picture: terms as they are, normals as (N + 1) / 2, depth from near (white) to
    far (black), masks and factors as grey levels."""
    if name == "normal":
        return np.where(np.any(values != 0, axis=-1, keepdims=True), (values + 1) / 2, 0)
    if name == "depth":
        hit = np.isfinite(values)
        if not hit.any():
            return np.zeros(values.shape + (3,))
        near, far = values[hit].min(), values[hit].max()
        scaled = np.where(hit, 1 - 0.8 * (values - near) / max(far - near, 1e-12), 0)
        return np.repeat(scaled[..., None], 3, axis=2)
    return values if values.ndim == 3 else np.repeat(values[..., None], 3, axis=2)


def to_pil(image, gamma="linear"):
    from PIL import Image as PILImage

    array = np.asarray(image)
    if array.ndim == 2:
        array = np.repeat(array[..., None], 3, axis=2)
    return PILImage.fromarray(encode(array, gamma), "RGB")


def png_bytes(image, gamma="linear", compress_level=None):
    """(H, W, 3) float intensities -> PNG file bytes."""
    buffer = io.BytesIO()
    options = PNG if compress_level is None else {**PNG, "compress_level": compress_level}
    to_pil(image, gamma).save(buffer, format="PNG", **options)
    return buffer.getvalue()


def save_image(image, path, gamma=None):
    """Write ``image`` (H, W, 3) floats, or a PIL image, to ``path`` (format from the suffix).

    The file is written beside the target and renamed over it, so an existing file is replaced
    only by a complete new one.
    """
    from PIL import Image as PILImage

    path = Path(path)
    # PNG without asking Pillow for its every format (which loads each plugin, 0.1 s)
    suffix = path.suffix.lower()
    image_format = "PNG" if suffix == ".png" else PILImage.registered_extensions().get(suffix)
    if image_format is None:
        raise SceneError(f'cannot write "{path}": unknown image format "{path.suffix}" (use .png)', "output")
    directory = path.parent
    if not directory.is_dir():
        raise SceneError(f'cannot write "{path}": folder "{directory}" does not exist', "output")
    if gamma is None:
        gamma = getattr(image, "gamma", "linear")
    picture = image if hasattr(image, "save") else to_pil(image, gamma)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=directory)
    try:
        with os.fdopen(handle, "wb") as stream:
            picture.save(stream, format=image_format, **(PNG if image_format == "PNG" else {}))
        os.replace(temporary, path)
    except BaseException:
        if os.path.exists(temporary):
            os.unlink(temporary)
        raise
    return path


def contact_sheet(panels, columns, captions=None, title=None, gamma="linear", caption_height=None):
    """Panels (a list of (H, W, 3) float images of one size, encoded with ``gamma``, or of PIL
    images, taken as they are) laid out on a grid, left to right then top to bottom, on a dark
    background; ``captions`` is a list (one per panel) of lists of (x_pixel, text) lines
    printed under each panel at those x positions. Returns a PIL image.
    """
    from PIL import Image as PILImage
    from PIL import ImageDraw, ImageFont

    pictures = [panel if hasattr(panel, "save") else to_pil(panel, gamma) for panel in panels]
    width, height = pictures[0].size
    font = ImageFont.load_default(size=max(11, width // 40))
    line = font.size + 4
    lines = max((len(t.splitlines()) for c in (captions or []) for _, t in c), default=0)
    caption_height = caption_height if caption_height is not None else (lines * line + 8 if lines else 0)
    rows = -(-len(pictures) // columns)
    gap = 6
    if title:
        per_line = max(20, int((columns * (width + gap)) / (font.size * 0.52)))
        title = "\n".join(textwrap.wrap(title, per_line))
    title_height = line * (len(title.splitlines()) + 1) if title else 0
    sheet = PILImage.new("RGB", (columns * width + (columns + 1) * gap,
                                 title_height + rows * (height + caption_height + gap) + gap), (24, 24, 24))
    draw = ImageDraw.Draw(sheet)
    if title:
        draw.multiline_text((gap, line // 2), title, fill=(235, 235, 235), font=font)
    for index, picture in enumerate(pictures):
        col, row = index % columns, index // columns
        left = gap + col * (width + gap)
        top = title_height + gap + row * (height + caption_height + gap)
        sheet.paste(picture, (left, top))
        for x, text in (captions[index] if captions else []):
            draw.multiline_text((left + x, top + height + 4), text, fill=(220, 220, 220), font=font,
                                anchor="ma", align="center")
    return sheet
