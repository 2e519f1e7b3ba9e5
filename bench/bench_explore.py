"""The explorer's latency, measured in the real browser: from a control's change to the new image
on screen (decoded, at the next animation frame), for two scenes at 512 x 512 in Phong shading,
and for the path tracer's refining picture of two scenes at 512 x 512.

    python bench/bench_explore.py [--repeats 30] [--seconds 3] [--only raster|refining]

"step" is one change of ks (as a click on the slider or a key press gives), timed to the full
image; "drag" moves ks at 60 events a second, as a hand does, and times each image shown to the
change it shows (a half-resolution one where a full frame would be slow). For the path tracer,
kd changes every PAUSE_S (so that the picture is refining when the change comes, as it is while
a student works) and each change is timed to the first picture of it on screen (one pass, at a
smaller size where a full pass would be slow) and to the first full-size one; "at rest" does
the same after the refinement has ended. Radiosity's rows time a change of a material, after the
form factors are computed once, to its first picture and to the converged one. The server runs as ``shadelab explore --no-browser`` in
its own process; the browser is Debian's Chromium.
"""

import argparse
import dataclasses
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import shadelab
from shadelab.explore.state import default_scene

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SIZE = 512
PAUSE_S = 0.7       # between the path tracer's changes: each comes while the one before refines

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
        await new Promise((done) => setTimeout(done, 30));
    }
    return times;
}"""

DRAG = """async ([field, seconds]) => {
    const range = document.querySelector(`[data-field="${field}"] input[type=range]`);
    const first = window.explorer.seq + 1;
    const start = performance.now();
    let k = 0;
    while (performance.now() - start < seconds * 1000) {
        range.value = 0.2 + 0.6 * (0.5 + 0.5 * Math.sin(k++ / 10));
        range.dispatchEvent(new Event("input"));
        await new Promise((done) => setTimeout(done, 1000 / 60));
    }
    range.dispatchEvent(new Event("change"));
    await new Promise((done) => setTimeout(done, 500));
    const shown = window.explorer.shown.filter((s) => s.slot === "main" && s.seq >= first);
    return {latencies: shown.map((s) => s.at - window.explorer.sent[s.seq]), sent: k,
            previews: shown.filter((s) => s.preview).length, frames: shown.length};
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


def served(scene_file, work):
    """``work(page)`` on a page of ``shadelab explore scene_file`` in Chromium; its result."""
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
            result = work(page)
            browser.close()
    finally:
        server.terminate()
        server.wait(10)
    return result


def measure(scene_file, field, repeats, seconds):
    def work(page):
        page.evaluate(STEPS, [field, [0.5, 0.6]])       # settle
        values = [round(0.3 + 0.4 * (i % 7) / 6 + 0.001 * i, 3) for i in range(repeats)]
        return page.evaluate(STEPS, [field, values]), page.evaluate(DRAG, [field, seconds])

    return served(scene_file, work)


def measure_first_images(scene_file, field, repeats, rest):
    def work(page):
        page.evaluate(FIRST_IMAGE, [field, [0.5, 0.6], PAUSE_S, rest])        # settle: the time per path is known
        values = [round(0.3 + 0.4 * (i % 7) / 6 + 0.001 * i, 3) for i in range(repeats)]
        return page.evaluate(FIRST_IMAGE, [field, values, PAUSE_S, rest])

    return served(scene_file, work)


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


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--only", choices=("raster", "refining"))
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        if args.only != "raster":
            rows += first_image_rows(folder, args.repeats)
        cases = (("default scene (3 spheres, 61,440 triangles)", default_at(SIZE), "materials.left.ks"),
                 ("200,000-triangle mesh", mesh_scene(folder), "materials.torus.ks"))
        for name, scene, field in cases if args.only != "refining" else ():
            path = folder / "scene.toml"
            path.write_text(shadelab.dump_scene(scene))
            steps, drag = measure(path, field, args.repeats, args.seconds)
            rows.append((name, "step: change -> full image", [t for t, _, _ in steps],
                         f"server render + PNG: median {statistics.median(ms for _, ms, _ in steps):.0f} ms"))
            rows.append((name, "drag at 60 Hz: change -> image", drag["latencies"],
                         f"{drag['frames']} images for {drag['sent']} changes, {drag['previews']} at half resolution"))
    print(f"\nexplorer latency, {SIZE} x {SIZE}, Chromium headless (milliseconds; raster rows in Phong shading)\n")
    print("| scene | measure | median | 90th percentile | n | note |")
    print("|---|---|---:|---:|---:|---|")
    for name, what, times, note in rows:
        ordered = sorted(times)
        p90 = ordered[min(len(ordered) - 1, int(0.9 * len(ordered)))]
        print(f"| {name} | {what} | {statistics.median(times):.0f} | {p90:.0f} | {len(times)} | {note} |")


if __name__ == "__main__":
    main()
