"""The explorer's latency, measured in the real browser: from a control's change to the new image
on screen (decoded, at the next animation frame), for the lecture's spheres and a 200,000-triangle
mesh in Phong shading with the picture 512 x 512 device pixels, and for the path tracer's and
radiosity's refining pictures.

    python bench/bench_explore.py [--repeats 30] [--seconds 3] [--only raster|refining] [--runs 1]

"step" is one change of ks (as a click on the slider or a key press gives), timed to the full
image; "drag" moves ks at 60 events a second, as a hand does, and times each image shown to the
change it shows, and counts the images shown per second (a half-resolution one where a full frame
would be slow); "orbit" drags the mouse across the mesh's picture at 60 events a second (the page
sends one camera message per animation frame) and counts the images shown per second; "probe"
clicks a pixel and times the click to the probe's panel, with its vector diagram, on screen. For
the path tracer, kd changes every PAUSE_S (so that the picture is refining when the change comes,
as it is while a student works) and each change is timed to the first picture of it on screen
(one pass, at a smaller size where a full pass would be slow) and to the first full-size one;
"at rest" does the same after the refinement has ended. Radiosity's rows time a change of a
material, after the form factors are computed once, to its first picture and to the converged
one. The server runs as ``shadelab explore --no-browser`` in its own process; the browser is
Debian's Chromium, its window sized so that the picture has SIZE x SIZE device pixels. Each table
row gives the load average of the machine while it was measured (the benchmark itself adds
about 1 to 2 of it: the server and the browser).
"""

import argparse
import dataclasses
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import shadelab
from shadelab.explore.lessons import default_scene

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SIZE = 512
PAUSE_S = 0.7       # between the path tracer's changes: each comes while the one before refines
HAND_HZ = 60        # a hand's events per second

STEPS = """async ([field, values]) => {
    const range = document.querySelector(`[data-field="${field}"] input[type=range]`);
    const times = [];
    for (const v of values) {
        range.value = v;
        range.dispatchEvent(new Event("change"));
        const seq = window.explorer.seq;
        await new Promise((done) => { const shown = (event) => { const s = event.detail;
            if (s.slot === "main" && s.seq >= seq && !s.preview) { removeEventListener("explorer:shown", shown); done(); } };
            addEventListener("explorer:shown", shown); });
        const s = window.explorer.last.main;
        times.push([s.at - window.explorer.sent[seq], s.ms, s.received - window.explorer.sent[seq]]);
        await new Promise((done) => setTimeout(done, 30 + 17 * Math.random()));   // at any phase of the display's frames
    }
    return times;
}"""

DRAG = """async ([field, seconds, hz]) => {
    const range = document.querySelector(`[data-field="${field}"] input[type=range]`);
    const first = window.explorer.seq + 1;
    const start = performance.now();
    let k = 0;
    while (performance.now() - start < seconds * 1000) {
        range.value = 0.2 + 0.6 * (0.5 + 0.5 * Math.sin(k++ / 10));
        range.dispatchEvent(new Event("input"));
        await new Promise((done) => setTimeout(done, 1000 / hz));
    }
    const end = performance.now();
    range.dispatchEvent(new Event("change"));
    await new Promise((done) => setTimeout(done, 500));
    const shown = window.explorer.shown.filter((s) => s.slot === "main" && s.seq >= first && s.at <= end);
    return {latencies: shown.map((s) => s.at - window.explorer.sent[s.seq]), sent: k, seconds: (end - start) / 1000,
            previews: shown.filter((s) => s.preview).length, frames: shown.length};
}"""

NOW = "() => performance.now()"

SHOWN = """([since, until]) => window.explorer.shown.filter((s) => s.slot === "main" && s.at >= since && s.at <= until)
    .map((s) => ({latency: s.at - window.explorer.sent[s.seq], preview: s.preview, width: s.width}))"""

# Before a click: once the probe's reply has filled the panel (its diagram drawn), the next
# animation frame is the panel on screen.
ARM_PROBE = """() => {
    window.probed = null;
    const image = document.getElementById("image-main"), panel = document.getElementById("probe");
    const before = window.explorer.probe;
    let clicked = null;
    image.addEventListener("click", () => { clicked = performance.now(); }, {capture: true, once: true});
    const observer = new MutationObserver(() => {
        const probe = window.explorer.probe;
        if (clicked === null || !probe || probe === before) return;
        observer.disconnect();
        requestAnimationFrame(() => { window.probed = {ms: performance.now() - clicked, hit: probe.hit,
                                                        diagram: (window.explorer.diagram || []).length}; });
    });
    observer.observe(panel, {childList: true, subtree: true});
}"""

FIRST_IMAGE = """async ([field, values, pause, rest]) => {
    const range = document.querySelector(`[data-field="${field}"] input[type=range]`);
    const next = (seq, test) => new Promise((done) => { const shown = (event) => { const s = event.detail;
        if (s.slot === "main" && s.seq >= seq && test(s)) { removeEventListener("explorer:shown", shown); done(s); } };
        addEventListener("explorer:shown", shown); });
    const settled = () => { const s = window.explorer.last.main;
        return s && s.seq >= window.explorer.seq && s.progress && s.progress.done; };
    const rows = [];
    for (const v of values) {
        if (rest && !settled()) await next(window.explorer.seq, (s) => s.progress && s.progress.done);
        range.value = v;
        range.dispatchEvent(new Event("change"));
        const seq = window.explorer.seq;
        const first = await next(seq, () => true);
        const full = first.preview ? await next(seq, (s) => !s.preview) : first;
        const done = rest ? (full.progress.done ? full : await next(seq, (s) => s.progress.done)) : full;
        rows.push({first: first.at - window.explorer.sent[seq], preview: first.preview, width: first.width,
                   full: full.at - window.explorer.sent[seq], done: done.at - window.explorer.sent[seq]});
        await new Promise((done) => setTimeout(done, pause * 1000));
    }
    return rows;
}"""


def default_at(size):
    scene = default_scene()
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=size, height=size))


def mesh_scene(folder, triangles=200_000):
    """A torus of ``triangles`` triangles written to a PLY file, in a scene file beside it."""
    import trimesh

    torus = shadelab.Torus(segments=500, tube_segments=triangles // 1000, major_radius=1.0, minor_radius=0.4)
    mesh = torus.tessellate()
    trimesh.Trimesh(mesh.vertices, mesh.faces, vertex_normals=mesh.normals, process=False).export(folder / "torus.ply")
    scene = shadelab.Scene(
        render=shadelab.RenderSettings(width=SIZE, height=SIZE, shading="phong"),
        camera=shadelab.Camera(position=[0, 2.5, 3.5], fov=40), ambient=0.2,
        lights=[shadelab.PointLight(position=[2, 3, 3], intensity=0.9)],
        materials={"torus": shadelab.Material(color=[0.9, 0.7, 0.4], ka=0.3, kd=0.6, ks=0.8, n=40)},
        objects=[shadelab.MeshObject(path=str(folder / "torus.ply"), material="torus")])
    assert len(shadelab.pack(scene).triangles) == triangles
    return scene


def path_traced(scene, samples):
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, renderer="pathtrace", samples=samples))


def radiosity(scene):
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, renderer="radiosity"))


def served(scene_file, work, size=None):
    """``work(page)`` on a page of ``shadelab explore scene_file`` in Chromium (its window sized
    so that the picture is ``size`` device pixels high, when given); its result."""
    from playwright.sync_api import sync_playwright

    server = subprocess.Popen([sys.executable, "-m", "shadelab.cli", "explore", str(scene_file), "--no-browser"],
                              stdout=subprocess.PIPE, text=True)
    try:
        line = ""
        while "explorer:" not in line:
            line = server.stdout.readline()
            if not line:
                raise SystemExit("the explorer did not start")
        url = line.split()[2]
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            page = browser.new_context(bypass_csp=True, viewport={"width": 1400, "height": 900}).new_page()
            page.goto(url)
            page.wait_for_function("() => window.explorer && window.explorer.last.main", timeout=120000)
            if size is not None:
                fit_window(page, size)
            result = work(page)
            browser.close()
    finally:
        server.terminate()
        server.wait(10)
    return result


def fit_window(page, size):
    """Resize the window until the picture's viewport is ``size`` device pixels high (and at
    least as wide), and wait for the first full-size frame of that (a square scene's) size."""
    window = dict(page.viewport_size)
    for _ in range(6):
        width, height = page.evaluate("() => window.explorer.viewport")
        if height == size and width >= size:
            break
        window["height"] += round((size - height) / 0.68) or (1 if height < size else -1)
        window["width"] = max(window["width"], window["width"] + size - width)
        page.set_viewport_size(window)
        page.wait_for_function("([w, h]) => { const v = window.explorer.viewport; return v[0] !== w || v[1] !== h; }",
                               arg=[width, height], timeout=5000)
    page.wait_for_function("() => { const s = window.explorer.last.main; return s && !s.preview"
                           " && s.width === Math.min(...window.explorer.viewport) }", timeout=60000)


def shown_size(page):
    shown = page.evaluate("() => window.explorer.last.main")
    return shown["width"], shown["height"]


def measure(scene_file, field, repeats, seconds):
    """The rows of the scene: (steps of ``field``, steps of the light's IL, drag, probes, size)."""
    def work(page):
        page.evaluate(STEPS, [field, [0.5, 0.6]])       # settle
        values = [round(0.3 + 0.4 * (i % 7) / 6 + 0.001 * i, 3) for i in range(repeats)]
        steps = page.evaluate(STEPS, [field, values])
        light = page.evaluate(STEPS, ["lights[0].intensity", values])
        drag = page.evaluate(DRAG, [field, seconds, HAND_HZ])
        return steps, light, drag, probes(page, repeats), shown_size(page)

    return served(scene_file, work, SIZE)


def probes(page, repeats):
    """Click times to the probe's panel on screen, at pixels of the centre sphere."""
    box = page.locator("#image-main").bounding_box()
    times = []
    for i in range(repeats + 1):
        page.wait_for_timeout(300)                      # past the page's click-after-drag guard, and idle
        page.evaluate(ARM_PROBE)
        fx = (0.42, 0.5, 0.58)[i % 3] + 0.002 * i
        page.mouse.click(box["x"] + fx * box["width"], box["y"] + 0.45 * box["height"])
        page.wait_for_function("() => window.probed", timeout=30000)
        probed = page.evaluate("() => window.probed")
        if not (probed["hit"] and probed["diagram"]):
            raise SystemExit(f"the probe at {fx:.3f} found no surface or drew no diagram: {probed}")
        if i:                                           # the first one warms up
            times.append(probed["ms"])
    return times


def measure_orbit(scene_file, seconds):
    """Drag the mouse across the picture (orbit) at HAND_HZ events a second for ``seconds``:
    (images shown per second, their latencies, previews among them, events sent, size)."""
    def work(page):
        box = page.locator("#image-main").bounding_box()
        cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        for settle in (True, False):
            page.mouse.move(cx, cy)
            page.mouse.down()
            start, began, k = page.evaluate(NOW), time.perf_counter(), 0
            while time.perf_counter() - began < (0.5 if settle else seconds):
                k += 1
                page.mouse.move(cx + 0.3 * box["width"] * math.sin(k / 40), cy + 0.1 * box["height"] * math.sin(k / 25))
                time.sleep(max(0.0, began + k / HAND_HZ - time.perf_counter()))
            end = page.evaluate(NOW)
            page.mouse.up()
            page.wait_for_timeout(800)
        shown = page.evaluate(SHOWN, [start, end])
        return (len(shown) / ((end - start) / 1000), [s["latency"] for s in shown],
                sum(s["preview"] for s in shown), k, shown_size(page))

    return served(scene_file, work, SIZE)


def measure_first_images(scene_file, field, repeats, rest):
    def work(page):
        page.evaluate(FIRST_IMAGE, [field, [0.5, 0.6], PAUSE_S, rest])        # settle: the time per path is known
        values = [round(0.3 + 0.4 * (i % 7) / 6 + 0.001 * i, 3) for i in range(repeats)]
        return page.evaluate(FIRST_IMAGE, [field, values, PAUSE_S, rest])

    return served(scene_file, work, SIZE)


def first_image_rows(folder, repeats):
    """The refining renderers' rows: edit -> first picture, edit -> first full-size picture (the
    path tracer), edit -> converged (radiosity, on the form factors kept from the first)."""
    rows = []
    cornell = shadelab.load_scene(Path(__file__).resolve().parent.parent / "examples" / "cornell_box.toml")
    path = folder / "scene.toml"
    path.write_text(shadelab.dump_scene(radiosity(cornell)))
    measured = measure_first_images(path, "materials.red.kd", 4, True)
    rows.append(("Cornell box (10,230 patches), radiosity", "change of a material -> first picture",
                 [r["first"] for r in measured], "the form factors kept"))
    rows.append(("Cornell box (10,230 patches), radiosity", "change of a material -> converged",
                 [r["done"] for r in measured], ""))
    cases = (("Cornell box (max_depth 8)", cornell, "materials.white.kd", 64, 4),
             ("default scene (3 spheres, max_depth 5)", path_traced(default_at(SIZE), 256), "materials.left.kd", 8, 8))
    for name, scene, field, rest_samples, rest_repeats in cases:
        for rest in (False, True):
            path = folder / "scene.toml"
            path.write_text(shadelab.dump_scene(path_traced(scene, rest_samples) if rest else scene))
            measured = measure_first_images(path, field, rest_repeats if rest else repeats, rest)
            when = "at rest" if rest else "while refining"
            previews = [row["width"] for row in measured if row["preview"]]
            note = (f"{len(previews)} of {len(measured)} first pictures smaller ({min(previews)} to {max(previews)} "
                    "pixels wide)" if previews else "every first picture full size")
            rows.append((f"{name}, pathtrace", f"change {when} -> first picture", [r["first"] for r in measured],
                         note))
            rows.append((f"{name}, pathtrace", f"change {when} -> first full-size picture",
                         [r["full"] for r in measured], ""))
    return rows


def raster_rows(folder, repeats, seconds):
    """The rasterizer's rows: step, drag and probe on the spheres; step, drag and orbit on the mesh."""
    rows = []
    cases = (("default scene (3 spheres)", default_at(SIZE), "materials.center.ks"),     # square: the centre one shows
             ("200,000-triangle mesh", mesh_scene(folder), "materials.torus.ks"))
    for name, scene, field in cases:
        path = folder / "scene.toml"
        path.write_text(shadelab.dump_scene(scene))
        load = os.getloadavg()[0]
        steps, light, drag, probed, size = measure(path, field, repeats, seconds)
        where = f"{name}, {size[0]} x {size[1]}"
        for what, times in (("step (ks): change -> full image", steps), ("step (a light's IL)", light)):
            rows.append((where, what, [t for t, _, _ in times], load,
                         f"medians: the server's render {statistics.median(ms for _, ms, _ in times):.0f} ms, the "
                         f"frame received {statistics.median(r for _, _, r in times):.0f} ms after the change"))
        rows.append((where, "drag at 60 Hz: change -> image", drag["latencies"], load,
                     f"{drag['frames'] / drag['seconds']:.0f} images/s shown for {drag['sent'] / drag['seconds']:.0f} "
                     f"changes/s, {drag['previews']} of {drag['frames']} at half resolution"))
        if scene is cases[0][1]:
            rows.append((where, "probe: click -> panel with diagram", probed, load, ""))
        else:
            load = os.getloadavg()[0]
            rate, latencies, previews, sent, size = measure_orbit(path, seconds)
            rows.append((f"{name}, {size[0]} x {size[1]}", "orbit drag at 60 Hz: event -> image", latencies, load,
                         f"{rate:.0f} images/s shown for {sent / seconds:.0f} mouse events/s, {previews} of "
                         f"{len(latencies)} at half resolution"))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--only", choices=("raster", "refining"))
    parser.add_argument("--runs", type=int, default=1, help="measure everything this many times, one table each")
    args = parser.parse_args()
    for run in range(args.runs):
        rows = []
        with tempfile.TemporaryDirectory() as folder:
            folder = Path(folder)
            if args.only != "refining":
                rows += raster_rows(folder, args.repeats, args.seconds)
            if args.only != "raster":
                load = os.getloadavg()[0]
                rows += [(*row[:3], load, row[3]) for row in first_image_rows(folder, args.repeats)]
        print(f"\nexplorer latency{f', run {run + 1} of {args.runs}' if args.runs > 1 else ''}, the picture "
              f"{SIZE} device pixels high, Chromium headless, {os.cpu_count()} cores (milliseconds; raster rows in "
              "Phong shading)\n")
        print("| scene | measure | median | 90th percentile | n | load | note |")
        print("|---|---|---:|---:|---:|---:|---|")
        for name, what, times, load, note in rows:
            ordered = sorted(times)
            p90 = ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))]
            print(f"| {name} | {what} | {statistics.median(times):.0f} | {p90:.0f} | {len(times)} | {load:.1f} | {note} |")


if __name__ == "__main__":
    main()
