"""What a render will hold in memory, estimated before anything is allocated, and the refusal,
with one line naming the field, of a render the machine cannot hold.

The estimate is a sum of what grows: bytes per triangle of each object (its packing, the
rasterizer's setup records or Embree's copy and hierarchy) and bytes per pixel of the
renderer's buffers and accumulators (more with AOVs, and per light), plus the arrays of one
tile of rays in flight. The figures are measured peaks (tracemalloc) of each renderer with some
headroom: samples never count, since every renderer sums them as they come.
"""

from ..packed import exact_row
from ..scene.fields import SceneError
from ..scene.scene import TRACERS

MIB = 1 << 20
PER_TRIANGLE = {"raster": 420, "raytrace": 520, "pathtrace": 520, "radiosity": 520}
PER_PIXEL = {"raster": 48, "raytrace": 64, "pathtrace": 128, "radiosity": 64}
PER_PIXEL_AOVS = {"raster": 400, "raytrace": 500, "pathtrace": 880, "radiosity": 200}
PER_PIXEL_LIGHT_AOVS = 240          # each light's terms and factors, with AOVs
PER_RAY = 1200                      # the arrays of one ray in flight in the tracers' tiles
TILE_RAYS = 1 << 17


def estimate(scene, renderer, width, height, aovs=False):
    """[(bytes, field, what)]: the render's main holdings, the largest first (``what`` a
    phrase such as "1920 x 1080 pixels")."""
    pixels = width * height
    per_pixel = PER_PIXEL[renderer] + (PER_PIXEL_AOVS[renderer] + PER_PIXEL_LIGHT_AOVS * len(scene.lights)
                                       if aovs else 0)
    parts = [(pixels * per_pixel, "render.width", f"{width} x {height} pixels")]
    if renderer != "raster":
        parts.append((min(pixels, TILE_RAYS) * PER_RAY, "render.width", "the rays in flight"))
    for index, obj in enumerate(scene.objects):
        if renderer in TRACERS and exact_row(obj) is not None:
            continue                    # a sphere or plane the tracers intersect as it is
        count = obj.triangle_count()
        parts.append((count * PER_TRIANGLE[renderer], f"objects[{index}]", f"{count:,} triangles"))
    return sorted(parts, key=lambda part: -part[0])


def check(scene, renderer, width, height, aovs=False, limit=None):
    """SceneError, before anything is allocated, where the render's estimate exceeds ``limit``
    bytes (default: the memory the machine has free), naming its largest holding's field."""
    parts = estimate(scene, renderer, width, height, aovs)
    refuse(sum(part[0] for part in parts), *parts[0], limit)


def refuse(total, largest, field, what, limit=None):
    """SceneError naming ``field`` where ``total`` bytes (of which ``largest`` for ``what``)
    exceed ``limit`` (default: the memory free)."""
    allowed = "allowed" if limit is not None else "free"
    limit = available_memory() if limit is None else limit
    if limit is not None and total > limit:
        raise SceneError(f"the render needs about {total / MIB:,.0f} MiB ({what}: {largest / MIB:,.0f} MiB), more than "
                         f"the {limit / MIB:,.0f} MiB {allowed} (--max-memory to allow more)", field)


def out_of_memory(scene, renderer, width, height, aovs=False):
    """The SceneError of a render that ran out of memory all the same, naming the field of its
    largest holding."""
    largest, field, what = estimate(scene, renderer, width, height, aovs)[0]
    return SceneError(f"the render ran out of memory ({what}: about {largest / MIB:,.0f} MiB)", field)


def available_memory():
    """Bytes this process may still allocate, or None where unknown: the least of Linux's
    MemAvailable, the address-space and data limits (RLIMIT_AS, RLIMIT_DATA) less what the
    process holds of each (VmSize, VmData), and its cgroup's limit less its use (v2 or v1)."""
    meminfo = _fields("/proc/meminfo")
    status = _fields("/proc/self/status")
    room = [meminfo.get("MemAvailable")]
    for limit, used in (("RLIMIT_AS", "VmSize"), ("RLIMIT_DATA", "VmData")):
        soft = _rlimit(limit)
        if soft is not None:
            room.append(max(0, soft - status.get(used, 0)))
    room.append(_cgroup_room())
    room = [r for r in room if r is not None]
    return min(room) if room else None


def _fields(path):
    """{name: bytes} of a /proc file of ``name:  N kB`` lines ({} where unreadable)."""
    values = {}
    try:
        with open(path, encoding="ascii", errors="replace") as lines:
            for line in lines:
                name, _, rest = line.partition(":")
                parts = rest.split()
                if len(parts) == 2 and parts[1] == "kB" and parts[0].isdigit():
                    values[name] = int(parts[0]) * 1024
    except OSError:
        pass
    return values


def _rlimit(name):
    """The soft limit ``resource.NAME`` in bytes, or None where there is none."""
    try:
        import resource
    except ImportError:
        return None
    soft = resource.getrlimit(getattr(resource, name))[0]
    return None if soft == resource.RLIM_INFINITY else soft


CGROUP_FILES = {"2": ("memory.max", "memory.current"), "1": ("memory.limit_in_bytes", "memory.usage_in_bytes")}


def _cgroup_room(proc="/proc/self/cgroup", root="/sys/fs/cgroup"):
    """The limit less the use of this process's cgroup, or None where it has no limit: v2's
    memory.max less memory.current (the ``0::path`` line, under ``root``), else v1's
    memory.limit_in_bytes less memory.usage_in_bytes (the ``n:memory:path`` line, under
    ``root``/memory); a path not mounted (a container's own) is looked for at the mount."""
    try:
        with open(proc, encoding="ascii", errors="replace") as lines:
            entries = [line.rstrip("\n").split(":", 2) for line in lines]
        for version, controllers, path in (entry for entry in entries if len(entry) == 3):
            if version == "0" and controllers == "":
                mount, files = root, CGROUP_FILES["2"]
            elif "memory" in controllers.split(","):
                mount, files = f"{root}/memory", CGROUP_FILES["1"]
            else:
                continue
            room = _room(f"{mount}{path.rstrip('/')}", *files)
            if room is None and path.strip("/"):
                room = _room(mount, *files)
            if room is not None:
                return None if room == "max" else room
        return None
    except (OSError, ValueError, IndexError):
        return None


def _room(folder, limit_file, usage_file):
    """int(limit) - int(usage) of two files of ``folder`` (at least 0), "max" where the limit
    is "max", None where the files are not there."""
    try:
        with open(f"{folder}/{limit_file}", encoding="ascii") as limit:
            text = limit.read().strip()
        if text == "max":
            return "max"
        with open(f"{folder}/{usage_file}", encoding="ascii") as usage:
            return max(0, int(text) - int(usage.read().strip()))
    except FileNotFoundError:
        return None
