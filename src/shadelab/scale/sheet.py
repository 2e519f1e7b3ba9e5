"""A sweep's contact sheet: its frames on a grid, the columns and the rows labelled with the
values they vary, as the lecture's slides lay out their tables of spheres (slide 14: n along a
row, ks down the columns)."""

import math

MAX_WIDTH = 2048    # pixels: a sheet's frames are shrunk to keep it this wide at most
MAX_COLUMNS = 8     # frames of one key on a row, before the row wraps
GAP = 6             # pixels between frames and around labels
BACKGROUND, INK, FAINT = (24, 24, 24), (235, 235, 235), (170, 170, 170)


def labelled_grid(pictures, columns, column_labels=(), row_labels=(), captions=(), title=""):
    """``pictures`` (PIL images of one size) left to right, top to bottom on ``columns``
    columns, with ``column_labels`` above the columns, ``row_labels`` left of the rows,
    ``captions`` (one per picture) above each, and the lines of ``title`` above everything.
    Returns a PIL image."""
    from PIL import Image, ImageDraw, ImageFont

    width, height = pictures[0].size
    draw = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    font = ImageFont.load_default(size=max(12, min(width, MAX_WIDTH // columns) // 32))
    line = font.size + GAP

    def widest(texts):
        return int(max((draw.textlength(text, font=font) for text in texts), default=0))

    left = widest(row_labels) + 2 * GAP if row_labels else 0
    scale = min(1.0, (MAX_WIDTH - left - (columns + 1) * GAP) / (columns * width))
    if scale < 1:
        pictures = [shrunk(p, max(1, int(width * scale))) for p in pictures]
        width, height = pictures[0].size
    pitch = max(width, widest([*column_labels, *captions])) + GAP      # a column, its label's width at least
    rows = -(-len(pictures) // columns)
    titles = [text for text in title.splitlines() if text]
    top = GAP + line * len(titles) + (line if column_labels else 0)
    cell = height + GAP + (line if captions else 0)
    size = (max(left + columns * pitch + GAP, widest(titles) + 2 * GAP), top + rows * cell + GAP)
    sheet = Image.new("RGB", size, BACKGROUND)
    draw = ImageDraw.Draw(sheet)
    for k, text in enumerate(titles):
        draw.text((GAP, GAP + k * line), text, fill=INK, font=font)
    for c, text in enumerate(column_labels):
        draw.text((left + GAP + c * pitch + (pitch - GAP) / 2, top - line + GAP / 2), text, fill=INK, font=font,
                  anchor="ma")
    for r, text in enumerate(row_labels):
        draw.text((GAP, top + r * cell + cell / 2), text, fill=INK, font=font, anchor="lm")
    for index, picture in enumerate(pictures):
        r, c = divmod(index, columns)
        x, y = left + GAP + c * pitch + (pitch - GAP - width) // 2, top + r * cell
        if captions:
            draw.text((x + width / 2, y), captions[index], fill=FAINT, font=font, anchor="ma")
            y += line
        sheet.paste(picture, (x, y))
    return sheet


def columns_for(count):
    """How many columns a sheet of ``count`` frames of one key has: all of them on one row, up
    to MAX_COLUMNS, else a grid about as wide as it is tall."""
    return count if count <= MAX_COLUMNS else math.ceil(math.sqrt(count))


def shrunk(picture, width):
    """A PIL ``picture`` at most ``width`` pixels wide, its aspect kept: each pixel the mean of
    those it covers (a box filter)."""
    from PIL import Image

    if picture.width <= width:
        return picture
    return picture.resize((width, max(1, round(picture.height * width / picture.width))), Image.BOX)


def frame_width(columns):
    """How wide a frame of a sheet of ``columns`` columns is at most (before its labels)."""
    return MAX_WIDTH // columns
