"""A folder of frames: ``frame_0000.png`` ..., a table of each frame's values (``sweep.csv``:
the frame's number, then one column per key), and ``frames.jsonl``, the record of the frames
written: one line per frame once its file is in place (its file, the hash of its scene, its
values, the version of shadelab that rendered it).

Each file is written beside its name and renamed over it, and each record appended whole or
not at all, so the folder holds only complete frames and records whatever stops the run (a
full disk too: a frame without its record is rendered again). Run again, the frames whose file is there and whose record
names the same scene, values and version are kept; the others are rendered. Before the first
frame is written, the records that no longer hold are dropped, so a record never speaks for a
file that another run has replaced.
"""

import csv
import io
import json
import re
from pathlib import Path

from .. import __version__
from ..image import append_file, output_folder, replace_file
from .params import label

RECORDS = "frames.jsonl"


class FrameFolder:
    """The frames ``folder`` (made by ``start`` if missing) of ``count`` frames: ``table`` (a file
    name) lists each frame's value of ``keys``."""

    def __init__(self, folder, count, keys, table="sweep.csv"):
        self.folder, self.keys, self.table, self.count = Path(folder), list(keys), table, count
        self.width = max(4, len(str(count - 1)))
        self._started = None            # the table's text and the records kept, until ``flush`` writes them

    def path(self, index):
        return self.folder / f"frame_{index:0{self.width}d}.png"

    def start(self, digests, params, force=False):
        """Make the folder, keep the records that still hold for the scenes' ``digests`` (one per
        frame) unless ``force``, and return the frames to render: those without one. The table
        of the frames' ``params`` (dicts) and the records kept are written by ``flush``, which
        the first ``write`` calls (so that, in this process, while the first frame renders).
        ``digests`` and ``params`` are sequences, read one item at a time."""
        output_folder(self.folder)
        kept, done = [], set()
        for line in [] if force else self._records():
            name = json.loads(line)["file"]
            index = self._index(name)
            if (index is not None and line == _record(name, digests[index], params[index])
                    and (self.folder / name).is_file()):
                kept.append(line)
                done.add(index)
        self._started = params, "".join(kept)
        return [index for index in range(len(params)) if index not in done]

    def _index(self, name):
        """The frame whose file is called ``name``, or None."""
        match = re.fullmatch(rf"frame_(\d{{{self.width}}})\.png", name)
        return int(match.group(1)) if match and int(match.group(1)) < self.count else None

    def flush(self):
        """Write the table and the records that ``start`` kept, where not written yet."""
        if self._started is not None:
            params, records = self._started

            def table(stream):
                text = io.TextIOWrapper(stream, encoding="utf-8", newline="")
                writer = csv.writer(text, lineterminator="\n")
                writer.writerow(["frame", *self.keys])
                writer.writerows([index, *(label(values[key]) for key in self.keys)]
                                 for index, values in enumerate(params))
                text.flush()
                text.detach()

            replace_file(self.folder / self.table, table)
            replace_file(self.folder / RECORDS, lambda stream: stream.write(records.encode()))
            self._started = None

    def write(self, index, png, digest, params):
        """Frame ``index``'s PNG bytes, then its record (the table and records first: ``flush``)."""
        self.flush()
        path = self.path(index)
        replace_file(path, lambda stream: stream.write(png))
        append_file(self.folder / RECORDS, _record(path.name, digest, params).encode())

    def _records(self):
        """The record lines on disk, complete ones only (a line cut short by a stop is not one)."""
        try:
            text = (self.folder / RECORDS).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            return []
        lines = []
        for line in text.splitlines(keepends=True):
            try:
                if line.endswith("\n") and isinstance(json.loads(line).get("file"), str):
                    lines.append(line)
            except (ValueError, AttributeError):
                continue
        return lines


def _record(name, digest, params):
    """A frame's record line: its file name, its scene's digest, its values and the version of
    shadelab (the cluster's workers run this process's), as JSON."""
    return json.dumps({"file": name, "scene": digest, "params": params, "version": __version__}, sort_keys=True) + "\n"
