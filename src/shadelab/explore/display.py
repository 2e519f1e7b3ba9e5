"""What a page shows: the final image or one term of the equation, of one light or all, or the
shading modes side by side; the views and gains it may choose."""

import dataclasses

from ..model import FACTOR_NAMES

VIEWS = ("image", "ambient", "diffuse", "specular", "normal", *FACTOR_NAMES, "clipped", "depth")
PER_LIGHT = FACTOR_NAMES                                      # views that need one light
SPLIT_BY_LIGHT = ("diffuse", "specular")                      # views of all lights or one
GAINS = (1, 2, 4, 8, 16, 32)
MAX_VIEWPORT = 65536    # device pixels a page may say it has on a side (the picture stays within CAPS)


@dataclasses.dataclass(frozen=True)
class Display:
    """What the page shows: the final image or one term (``view``, of light ``light`` or all
    lights when None), or with ``compare`` flat, Gouraud and Phong side by side and the
    difference of the shading modes ``pair`` times ``gain``. ``viewport``: the device pixels
    (width, height) the page has for the picture, or None (the scene's own render size)."""

    view: str = "image"
    light: int | None = None
    compare: bool = False
    pair: tuple = ("gouraud", "phong")
    gain: int = 4
    viewport: tuple | None = None


DISPLAY_KEYS = tuple(f.name for f in dataclasses.fields(Display))      # what a "display" message may set
