"""Float RGB images to pixels and files: clamping, gamma, PNG and the other formats, and contact
sheets.

Linear encoding is the lecture's: value = round(clamp(I, 0, 1) * 255). ``srgb`` applies the
sRGB transfer curve to the clamped intensity first.
"""

import contextlib
import errno
import io
import os
import secrets
import stat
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

# The suffixes written as 8-bit pictures, each by a Pillow format that holds an RGB image at its
# size (tests/test_image.py checks them against Pillow's): not .gif (256 colours), .ico or .icns
# (icon sizes), .eps, .ps or .pdf (documents), .im (deprecated by Pillow), nor .pbm, .pgm, .pfm,
# .bw or .rgba, names of a one- or four-channel file under which Pillow writes an RGB one.
PICTURES = {
    ".png": "PNG", ".apng": "PNG", ".jpg": "JPEG", ".jpeg": "JPEG", ".jpe": "JPEG", ".jfif": "JPEG",
    ".tif": "TIFF", ".tiff": "TIFF", ".webp": "WEBP", ".avif": "AVIF", ".avifs": "AVIF",
    ".bmp": "BMP", ".dib": "DIB", ".tga": "TGA", ".icb": "TGA", ".vda": "TGA", ".vst": "TGA",
    ".ppm": "PPM", ".pnm": "PPM", ".qoi": "QOI", ".jp2": "JPEG2000", ".j2k": "JPEG2000",
    ".j2c": "JPEG2000", ".jpc": "JPEG2000", ".jpf": "JPEG2000", ".jpx": "JPEG2000",
    ".sgi": "SGI", ".rgb": "SGI", ".dds": "DDS", ".pcx": "PCX", ".mpo": "MPO",
}
# The suffixes written with the float32 values as they are: OpenEXR (R, G, B channels, or Y for
# an (H, W) array; 32-bit float, ZIP compressed) and NumPy's .npy.
VALUES = (".exr", ".npy")


class Image(np.ndarray):
    """A rendered image: an (H, W, 3) float32 array of linear, unclamped intensities that also
    shows itself inline in Jupyter (``_repr_png_``) with its scene's ``gamma``."""

    def __new__(cls, array, gamma="linear"):
        image = np.asarray(array, dtype=np.float32).view(cls)
        image.gamma = gamma
        return image

    def __array_finalize__(self, obj):
        self.gamma = getattr(obj, "gamma", "linear")

    def __reduce__(self):
        """Pickled with its gamma (NumPy's pickling keeps no attribute), as from a Dask worker."""
        rebuild, args, state = super().__reduce__()
        return rebuild, args, (state, self.gamma)

    def __setstate__(self, state):
        array_state, self.gamma = state
        super().__setstate__(array_state)

    def _repr_png_(self):
        return png_bytes(self, self.gamma)


def encode(image, gamma="linear"):
    """(H, W, 3) float intensities -> (H, W, 3) uint8 pixel values (NaN counts as 0)."""
    values = np.fmax(np.asarray(image, dtype=np.float32), 0.0)     # fmax takes 0 over NaN: NaN, -inf -> 0
    np.fmin(values, 1.0, out=values)                                # +inf -> 1
    values = _transfer(values, gamma)
    values *= 255
    values += 0.5
    return values.astype(np.uint8)


def _transfer(values, gamma):
    """Clamped intensities in [0, 1] -> encoded values in [0, 1]: themselves, or the sRGB curve."""
    if gamma == "srgb":
        return np.where(values <= 0.0031308, 12.92 * values, 1.055 * values ** (1 / 2.4) - 0.055)
    return values


def decode(pixels, gamma="linear"):
    """(H, W, 3) uint8 pixel values -> float64 intensities in [0, 1]: ``encode``'s inverse, each
    value v the intensity I with transfer(I) * 255 = v (the transfer curve inverted by bisection)."""
    codes = np.arange(256) / 255.0
    low, high = np.zeros(256), np.ones(256)
    for _ in range(60):
        middle = (low + high) / 2
        below = _transfer(middle, gamma) < codes
        low, high = np.where(below, middle, low), np.where(below, high, middle)
    levels = (low + high) / 2
    levels[0] = 0.0                         # both curves start at 0
    return levels[np.asarray(pixels, dtype=np.uint8)]


def aov_picture(values, name):
    """An AOV as a picture: terms as they are, normals as (N + 1) / 2, depth from near (white) to
    far (black), masks and factors as grey levels, derivatives (``d_...``) in ``diverging``."""
    if name.startswith("d_"):
        return diverging(values.mean(axis=-1) if values.ndim == 3 else values)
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


DIVERGING = np.array([[0.23, 0.30, 0.75], [0.97, 0.97, 0.97], [0.71, 0.02, 0.15]])   # -1, 0, +1


def diverging(values):
    """(H, W) signed values -> (H, W, 3): blue below 0, white at 0, red above, scaled by the
    largest magnitude (linear between the three colours of DIVERGING; NaN as 0)."""
    values = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    top = np.abs(values).max() if values.size else 0.0
    t = values / top if top > 0 else values
    end = np.where(t[..., None] < 0, DIVERGING[0], DIVERGING[2])
    return DIVERGING[1] + np.abs(t)[..., None] * (end - DIVERGING[1])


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
    """Write ``image`` ((H, W, 3) or (H, W) floats, or a PIL image) to ``path``, in the format
    its suffix names: .exr and .npy keep the float32 values as they are (linear, unclamped,
    inf and NaN included; a PIL image's as its pixel values / 255), the ``PICTURES`` formats
    hold the pixels ``encode`` makes with ``gamma`` (default: the image's own).

    The file is written beside the target and renamed over it, so an existing file is replaced
    only by a complete new one, which keeps the replaced file's mode (a new file gets 0666
    less the umask). A file that cannot be written is a SceneError naming it and the cause.
    """
    path = check_output(path)
    suffix = path.suffix.lower()
    if suffix in VALUES:
        pixels = np.asarray(image.convert("RGB"), np.float32) / 255 if hasattr(image, "save") else image
        values = np.ascontiguousarray(pixels, dtype=np.float32)
        write = _write_exr if suffix == ".exr" else _write_npy
        replace_file(path, lambda stream: write(stream, values))
    else:
        picture = image if hasattr(image, "save") else to_pil(image, gamma or getattr(image, "gamma", "linear"))
        image_format = PICTURES[suffix]
        options = PNG if image_format == "PNG" else {}
        replace_file(path, lambda stream: picture.save(stream, format=image_format, **options))
    return path


def save_aov(values, name, path):
    """Write the AOV ``name`` to ``path``: its values as they are in .exr or .npy, else its
    ``aov_picture``. Returns the path."""
    keep = Path(path).suffix.lower() in VALUES
    return save_image(values if keep else aov_picture(values, name), path)


def check_output(path, suffixes=None, kind="a format for RGB images"):
    """``path`` as a Path if an image (or a file of one of ``suffixes``, ``kind`` naming them)
    can be written there (a suffix of ``formats()``, an existing folder this process may write
    into, not a folder itself, a name the folder's file system takes); else the SceneError
    (field "output") that writing would end in."""
    path = Path(path)
    if os.path.isdir(path):
        raise _cannot(path, "it is a folder")
    known = (path.suffix.lower() in suffixes if suffixes is not None
             else path.suffix.lower() in VALUES or _pillow_format(path.suffix.lower()) is not None)
    if not known:
        named = f'"{path.suffix}"' if path.suffix else "a name without a suffix"
        raise SceneError(f'cannot write "{path}": {named} is not {kind} '
                         f"(use {', '.join(formats() if suffixes is None else suffixes)})", "output")
    directory = path.parent
    if not os.path.isdir(directory):
        raise SceneError(f'cannot write "{path}": folder "{directory}" does not exist', "output")
    try:
        length, most = len(os.fsencode(path.name)), os.pathconf(directory, "PC_NAME_MAX")
        denied = _denied(directory)
    except OSError as error:
        raise _cannot(path, error) from None
    if length > most:
        raise _cannot(path, f"file name too long ({length} bytes, the most here is {most})")
    if denied:
        raise _cannot(path, denied)
    return path


def output_folder(folder):
    """``folder`` as a Path, made with its parents where it is missing, if images can be written
    into it; else a SceneError (field "output")."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        denied = _denied(folder)
    except OSError as error:
        raise _cannot(folder, error, "make folder") from None
    if denied:
        raise _cannot(folder, denied, "write into folder")
    return folder


def formats():
    """The suffixes ``save_image`` writes with the Pillow installed: ``PICTURES`` and ``VALUES``."""
    return [suffix for suffix in PICTURES if _pillow_format(suffix)] + list(VALUES)


def _pillow_format(suffix):
    """The Pillow format that writes ``suffix``, if it is one of ``PICTURES`` this Pillow has
    (loading Pillow's every plugin, 0.1 s, only for a suffix its first few do not write)."""
    from PIL import Image as PILImage

    name = PICTURES.get(suffix)
    if name is not None and name not in PILImage.SAVE:
        PILImage.preinit()
        if name not in PILImage.SAVE:
            PILImage.init()
    return name if name in PILImage.SAVE else None


def _write_npy(stream, values):
    """The file ``np.save`` writes, through ``stream.write`` (``np.save`` writes a file's data
    with C calls that tell a full disk only as a short write)."""
    np.lib.format.write_array_header_1_0(stream, np.lib.format.header_data_from_array_1_0(values))
    stream.write(values.data)


def _write_exr(stream, values):
    import OpenEXR

    channels = {"RGB" if values.ndim == 3 else "Y": values}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, channels).write(stream)


def replace_file(path, write):
    """Call ``write(stream)`` on a new file beside ``path``, then rename it over ``path``; on
    any failure remove the new file and leave ``path`` as it was."""
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        mode = None
    except OSError as error:
        raise _cannot(path, error) from None
    handle, temporary = _create_beside(path)
    try:
        with os.fdopen(handle, "wb") as stream:
            if mode is not None:
                os.chmod(temporary, mode)
            write(stream)
        os.replace(temporary, path)
    except BaseException as error:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        if isinstance(error, (OSError, ValueError)):      # Pillow's encoders refuse with either
            raise _cannot(path, error) from None
        raise


def append_file(path, data):
    """Append the bytes ``data`` to the file ``path`` (made where missing) in one write; on
    any failure cut the file back to its length before, so that it holds all of ``data`` or
    none of it."""
    try:
        handle = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    except OSError as error:
        raise _cannot(path, error) from None
    try:
        length = os.fstat(handle).st_size
        try:
            if os.write(handle, data) != len(data):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        except BaseException:
            with contextlib.suppress(OSError):
                os.ftruncate(handle, length)
            raise
    except OSError as error:
        raise _cannot(path, error) from None
    finally:
        os.close(handle)


def _create_beside(path):
    """(fd, path) of a new empty file in ``path``'s folder, ``.NAME.XXXXXXXX.part`` with NAME
    the first 16 characters of ``path``'s (so that any name that fits leaves room for it),
    created with the mode the umask leaves of 0666, as for any new file."""
    for _ in range(100):
        temporary = path.with_name(f".{path.name[:16]}.{secrets.token_hex(4)}.part")
        try:
            return os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666), temporary
        except FileExistsError:
            continue
        except OSError as error:
            raise _cannot(path, error) from None
    raise _cannot(path, OSError(errno.EEXIST, ""))


def _denied(directory):
    """Why this process may not create files in ``directory`` (an OSError), or None."""
    if os.access(directory, os.W_OK | os.X_OK, effective_ids=os.access in os.supports_effective_ids):
        return None
    return OSError(errno.EROFS if os.statvfs(directory).f_flag & os.ST_RDONLY else errno.EACCES, "")


def _cannot(path, cause, doing="write"):
    """The SceneError (field "output") "cannot DOING "PATH": CAUSE", CAUSE an OSError's (its
    errno's words), an encoder's ValueError or a text."""
    if isinstance(cause, OSError) and cause.errno is not None:
        cause = os.strerror(cause.errno)
    text = str(cause)
    return SceneError(f'cannot {doing} "{path}": {text[:1].lower()}{text[1:]}', "output")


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
