"""Reference renderers that the benchmarks time beside shadelab, as anchors for its speed.

``llvmpipe_frame`` draws a packed scene's triangles with OpenGL on Mesa's llvmpipe (a
multi-threaded, LLVM-compiled software rasterizer) and a per-fragment shader of the lecture's
model; ``povray_scene`` writes a ray-tracer scene as POV-Ray 3.7 source (shadelab's own export)
and ``povray_command`` the command line that renders it; ``interleaved`` and ``process`` time them beside shadelab in
the same run. Neither renderer is a dependency of shadelab; install them with

    pip install moderngl                                     # into the project's venv
    apt-get install libegl1 libgl1-mesa-dri libegl-mesa0     # EGL and llvmpipe, no display needed
    apt-get install povray                                   # POV-Ray 3.7

llvmpipe runs ``LP_NUM_THREADS`` rendering threads (default: one per core), set before the first
context is made. shadelab is imported on first use only, so the timing helpers also serve
benchmarks that run shadelab as separate processes.
"""

import statistics
import subprocess
import time
from pathlib import Path

import numpy as np


def interleaved(cases, runs):
    """Time each callable of ``cases`` {name: f} once as a warm-up, then ``runs`` times each,
    the cases taking turns within every run so that all see the same load on a shared machine;
    returns {name: (median, fastest)} seconds."""
    for f in cases.values():
        f()
    times = {name: [] for name in cases}
    for _ in range(runs):
        for name, f in cases.items():
            start = time.perf_counter()
            f()
            times[name].append(time.perf_counter() - start)
    return {name: (statistics.median(t), min(t)) for name, t in times.items()}


def process(command, cwd=None):
    """A callable that runs ``command`` (an argument list) as a whole process, its output
    discarded; it raises with the end of the process's error output if the process fails."""
    def run():
        done = subprocess.run(command, check=False, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
        if done.returncode:
            raise RuntimeError(f"{' '.join(map(str, command))} failed:\n{done.stderr[-2000:]}")
    return run


def print_table(rows):
    """Rows {case, shadelab: (median, fastest), reference: (median, fastest)} as a table."""
    width = max(len(r["case"]) for r in rows)
    print(f"{'case':<{width}} {'shadelab':>17} {'reference':>17} {'ratio':>13}")
    for r in rows:
        (ours, our_best), (theirs, their_best) = r["shadelab"], r["reference"]
        print(f"{r['case']:<{width}} {ours:>8.3f} ({our_best:>6.3f}) {theirs:>8.3f} ({their_best:>6.3f}) "
              f"{ours / theirs:>6.2f} ({our_best / their_best:>4.2f})")


# each material as three vec4 rows (Od, ki), (Os, ka), (kd, ks, n, model), read per vertex
_VERTEX_SHADER = """
#version 430
uniform mat4 world_to_clip;
layout(std430, binding = 0) readonly buffer Materials { vec4 material_row[]; };
in vec3 in_position;
in vec3 in_normal;
in int in_material;
out vec3 position;
out vec3 normal;
flat out vec4 od_ki;
flat out vec4 os_ka;
flat out vec4 coefficients;
void main() {
    position = in_position;
    normal = in_normal;
    od_ki = material_row[3 * in_material];
    os_ka = material_row[3 * in_material + 1];
    coefficients = material_row[3 * in_material + 2];
    gl_Position = world_to_clip * vec4(in_position, 1.0);
}
"""

# I = ki Od + Ia ka Od + sum E (kd Od max(N.L, 0) + ks Os max(R.V, 0)^n), E = fatt spot IL,
# per fragment; one block per light row, the code of that row's kind
_FRAGMENT_SHADER = """
#version 430
uniform vec3 light_pos[{count}];
uniform vec3 light_dir[{count}];
uniform vec3 light_il[{count}];
uniform vec3 light_att[{count}];
uniform vec2 light_spot[{count}];
uniform vec3 eye;
uniform vec3 forward;
uniform bool ortho;
uniform bool two_sided;
uniform vec3 Ia;
in vec3 position;
in vec3 normal;
flat in vec4 od_ki;
flat in vec4 os_ka;
flat in vec4 coefficients;
out vec4 color;
vec3 arriving(vec3 N, vec3 L, vec3 V, vec3 E) {{
    float n_dot_l = dot(N, L);
    float ks = coefficients.y, n = coefficients.z;
    float cosine = coefficients.w != 0.0 ? dot(N, normalize(L + V)) : dot(2.0 * n_dot_l * N - L, V);
    float specular = cosine > 0.0 ? ks * pow(cosine, n) : (n == 0.0 ? ks : 0.0);
    return n_dot_l > 0.0 ? E * (coefficients.x * n_dot_l * od_ki.xyz + specular * os_ka.xyz) : vec3(0.0);
}}
void main() {{
    vec3 N = normalize(normal);
    vec3 V = ortho ? -forward : normalize(eye - position);
    if (two_sided && !gl_FrontFacing) N = -N;
    vec3 I = (od_ki.w + Ia * os_ka.w) * od_ki.xyz;
    vec3 L, E;
    float d, denominator, cos_angle;
{blocks}
    color = vec4(I, 1.0);
}}
"""

_POINT = ("L = light_pos[{i}] - position; d = length(L); L /= d; "
          "denominator = dot(light_att[{i}], vec3(1.0, d, d * d)); "
          "E = light_il[{i}] * (denominator <= 1.0 ? 1.0 : 1.0 / denominator);")
_SPOT = (" cos_angle = -dot(L, light_dir[{i}]); "
         "E *= cos_angle >= light_spot[{i}].x && cos_angle > 0.0 ? pow(cos_angle, light_spot[{i}].y) : 0.0;")
_DIRECTIONAL = "L = -light_dir[{i}]; E = light_il[{i}];"


def _light_blocks(kinds):
    """The fragment shader's code for light rows of these kinds, one block each."""
    from shadelab import packed as pk

    code = {pk.POINT: _POINT, pk.SPOT: _POINT + _SPOT, pk.DIRECTIONAL: _DIRECTIONAL}
    return "\n".join(f"    {{ {code[kind].format(i=i)} I += arriving(N, L, V, E); }}" for i, kind in enumerate(kinds))


_CONTEXT = None


def gl_context():
    """The process's headless OpenGL 4.3 context on EGL (made on first use)."""
    global _CONTEXT
    if _CONTEXT is None:
        import moderngl

        _CONTEXT = moderngl.create_standalone_context(backend="egl", require=430)
    return _CONTEXT


def gl_renderer():
    """The GL_RENDERER string of the context, e.g. 'llvmpipe (LLVM 15.0.6, 256 bits)'."""
    return gl_context().info["GL_RENDERER"]


def llvmpipe_frame(packed, width, height, lights=None, background=(0.0, 0.0, 0.0), dtype="f4"):
    """A callable that draws ``packed``'s triangles into a width x height framebuffer, finishes,
    and returns the frame as an (H, W, 3) array, row 0 at the top: float32 for ``dtype`` "f4",
    uint8 for "f1" (an RGBA8 framebuffer read back as 8-bit pixels, as an OpenGL program would).

    Everything that is not per frame is done here, once: the vertex buffer, the material table,
    the light rows' values as uniforms, and a fragment shader compiled for the rows' kinds (one
    block of code per row, no branch on the kind). A frame is a clear, one draw of the closed triangles with back faces
    culled, one of the two-sided triangles without culling, depth-tested, and the read-back.
    ``lights`` (K, LIGHT_COLUMNS) defaults to packed.lights; ``background`` fills what no
    triangle covers. Camera and fragment shading are shadelab's (packed.camera, per-fragment
    interpolated normals, the lecture's model), in float32.
    """
    import moderngl

    from shadelab import packed as pk

    ctx = gl_context()
    lights = np.asarray(packed.lights if lights is None else lights, dtype=np.float64).reshape(-1, pk.LIGHT_COLUMNS)
    kinds = lights[:, pk.KIND].astype(int)
    program = ctx.program(vertex_shader=_VERTEX_SHADER, fragment_shader=_FRAGMENT_SHADER.format(
        count=max(len(lights), 1), blocks=_light_blocks(kinds)))
    camera = packed.camera
    uniforms = {"world_to_clip": camera.world_to_clip(width, height).T, "eye": camera.eye,
                "forward": camera.forward, "Ia": packed.ambient}
    columns = {"light_pos": slice(pk.POS, pk.POS + 3), "light_dir": slice(pk.DIR, pk.DIR + 3),
               "light_il": slice(pk.IL, pk.IL + 3), "light_att": slice(pk.ATT, pk.ATT + 3),
               "light_spot": [pk.COS_CUTOFF, pk.SPOT_EXP]}
    for name in columns:
        if name in program:       # the compiler drops the light arrays' unread tails
            uniforms[name] = lights[:program[name].array_length, columns[name]]
    for name, value in uniforms.items():
        if name in program:
            program[name].write(np.ascontiguousarray(value, dtype="f4"))
    if "ortho" in program:
        program["ortho"].value = camera.orthographic
    table = packed.materials
    rows = np.zeros((len(table), 3, 4), dtype="f4")
    rows[:, 0, :3], rows[:, 0, 3] = table[:, pk.OD:pk.OD + 3], table[:, pk.KI]
    rows[:, 1, :3], rows[:, 1, 3] = table[:, pk.OS:pk.OS + 3], table[:, pk.KA]
    rows[:, 2] = table[:, [pk.KD, pk.KS, pk.N_EXP, pk.MODEL]]
    material_buffer = ctx.buffer(rows.tobytes())

    # closed triangles first, then the two-sided ones; three vertices each, no sharing
    order = np.argsort(packed.two_sided, kind="stable")
    closed = int(np.count_nonzero(~packed.two_sided))
    vertices = np.empty((len(order), 3), dtype=[("p", "f4", 3), ("n", "f4", 3), ("m", "i4")])
    vertices["p"] = packed.triangles[order]
    vertices["n"] = packed.vertex_normals[order]
    vertices["m"] = packed.material_ids[order, None]
    vertex_buffer = ctx.buffer(vertices.tobytes())
    vao = ctx.vertex_array(program, [(vertex_buffer, "3f 3f 1i", "in_position", "in_normal", "in_material")])
    fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer((width, height), components=4, dtype=dtype)],
                          depth_attachment=ctx.depth_renderbuffer((width, height)))
    clear = tuple(float(c) for c in background)
    pixels = np.empty((height, width, 3), dtype=np.uint8 if dtype == "f1" else np.float32)

    def frame():
        fbo.use()
        ctx.viewport = (0, 0, width, height)
        ctx.enable(moderngl.DEPTH_TEST)
        fbo.clear(*clear, 1.0, depth=1.0)
        material_buffer.bind_to_storage_buffer(0)
        ctx.front_face = "ccw"
        if closed:
            ctx.enable(moderngl.CULL_FACE)
            _set(program, "two_sided", False)
            vao.render(moderngl.TRIANGLES, vertices=3 * closed)
        if closed < len(order):
            ctx.disable(moderngl.CULL_FACE)
            _set(program, "two_sided", True)
            vao.render(moderngl.TRIANGLES, first=3 * closed, vertices=3 * (len(order) - closed))
        ctx.finish()
        fbo.read_into(pixels, components=3, dtype=dtype)
        return pixels[::-1]

    frame.resources = (program, material_buffer, vertex_buffer, vao, fbo)
    return frame


def _set(program, name, value):
    if name in program:
        program[name].value = value


def povray_scene(scene_or_path, width=None, height=None, path=None):
    """POV-Ray 3.7 source of a ray-traced shadelab scene (``shadelab.convention.pov``, which says
    how each term maps) at width x height (default: the scene's); written to ``path`` if given.
    ``scene_or_path`` is a Scene or a scene file."""
    import dataclasses

    import shadelab
    from shadelab.convention import pov

    scene = scene_or_path if isinstance(scene_or_path, shadelab.Scene) else shadelab.load_scene(scene_or_path)
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width or scene.render.width,
                                                                  height=height or scene.render.height))
    text = pov.convert(scene, "scene.pov")[0]["scene.pov"]
    if path is not None:
        Path(path).write_bytes(text)
    return text.decode()


def povray_command(pov_file, out_png, width, height, threads=None):
    """``shadelab.convention.pov.povray_command``: POV-Ray's arguments, one ray per pixel."""
    from shadelab.convention import pov

    return pov.povray_command(pov_file, out_png, width, height, threads)
