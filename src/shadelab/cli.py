"""The command line: ``shadelab render``, ``shadelab figures``, ``shadelab explore``,
``shadelab sweep``, ``shadelab animate``, ``shadelab export``, ``shadelab fit``. A thin layer
over the API.

Bad input never ends in a traceback: the one-line SceneError goes to stderr and the exit
status is 2.
"""

import argparse
import os
import re
import sys
import warnings
from pathlib import Path

# NumPy's BLAS threads would spin on the other core for a tenth of a second after each matrix
# product; shadelab's work is in its own kernels. Read when NumPy loads, so set before it does.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from . import __version__  # noqa: E402 (after the environment it reads)
from .process import tune_process as _tune_process  # noqa: E402
from .scene.fields import SceneError, quoted  # noqa: E402
from .scale.params import MAX_FRAMES  # noqa: E402
from .scene.scene import MAX_SIZE, RENDERERS, SHADING_MODES  # noqa: E402

AOV_HELP = ("comma-separated terms to write beside the image as OUT_NAME.SUFFIX (their float values in .exr "
            "or .npy, else pictures): intrinsic, ambient, "
            "diffuse, specular, diffuse_J, specular_J, n_dot_l_J, r_dot_v_J, fatt_J, spot_J "
            "(J = light index), normal, depth, coverage, clipped, reflected and transmitted (ray and path "
            "tracers), indirect, variance, albedo and noisy (path tracer; noisy with --denoise), or all; "
            "and the rasterizer's signed derivatives dI/dp d_ka, d_kd, d_ks, d_n, d_Ia, d_Od, d_Os, d_IL_J, "
            "d_c1_J, d_c2_J, d_c3_J, d_exponent_J, d_position_x_J (_y_J, _z_J) "
            "(pictures in a diverging colour map)")
SET_HELP = ("KEY=VALUES: a field by its path (materials.NAME.ks, lights[0].intensity, camera.position, "
            "render.shading, ...) and its values: a,b,c, or a:b:k for k evenly spaced values from a to b (vectors "
            "component by component); each value as a scene file writes it, or a bare word; repeat for more keys "
            f"(at most {MAX_FRAMES:,} frames in all)")
QUIET_HELP = "print nothing (no progress, paths or warnings), only an error that stops the command"
CLUSTER_FIELDS = ("workers", "scheduler")      # errors of where the work runs, not of the scene file


def main(argv=None):
    parser = _Parser(prog="shadelab", description="Render the classical lighting and shading models of computer "
                     "graphics.")
    parser.add_argument("--version", action="version", version=f"shadelab {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    render = commands.add_parser("render", help="render a scene file to an image")
    render.add_argument("scene", help="the scene file (TOML)")
    render.add_argument("-o", "--output", default=None, help="the image to write (default: the scene file's name "
                        "with .png, in the current folder)")
    render.add_argument("--shading", choices=SHADING_MODES, help="override [render] shading")
    render.add_argument("--width", type=_whole, help="override [render] width")
    render.add_argument("--height", type=_whole, help="override [render] height")
    render.add_argument("--renderer", choices=RENDERERS, help="override [render] renderer")
    render.add_argument("--samples", type=_whole, help="override [render] samples (rays or paths per pixel)")
    render.add_argument("--max-depth", type=_whole, help="override [render] max_depth (bounces)")
    render.add_argument("--shadows", action=argparse.BooleanOptionalAction, default=None,
                        help="cast shadows or not (default: [render] shadows, else on when ray tracing)")
    render.add_argument("--denoise", action=argparse.BooleanOptionalAction, default=None,
                        help="denoise a path-traced image with Intel Open Image Denoise (default: [render] denoise)")
    render.add_argument("--max-memory", type=_bytes, default=None, metavar="SIZE",
                        help="allow a render this much memory, e.g. 8G or 512M (default: what the machine has free)")
    render.add_argument("--aov", default="", help=AOV_HELP)
    render.add_argument("--tiles", type=_whole, default=None, metavar="N", help="render the image as N bands of rows "
                        "at once and put them together (the same image, bit for bit)")
    _cluster_arguments(render, "the tiles")
    render.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    render.set_defaults(run=_render)

    figures = commands.add_parser("figures", help="regenerate every figure of the lecture",
                                  listing=_figure_listing)
    figures.add_argument("-o", "--output", default="figures", help="the folder to write (default: figures)")
    figures.add_argument("--only", default="", help="comma-separated figure names (default: all)")
    figures.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    figures.set_defaults(run=_figures)

    explore = commands.add_parser("explore", help="change every parameter of the model live, in a web browser")
    explore.add_argument("scene", nargs="?", help="the scene file (TOML; default: the lecture's slide-14 spheres)")
    explore.add_argument("--host", default="127.0.0.1", help="the address to listen on (default: 127.0.0.1, "
                         "this machine only)")
    explore.add_argument("--port", type=_whole, default=0, help="the port (default: a free one)")
    explore.add_argument("--no-browser", action="store_true", help="print the address, do not open a browser")
    explore.set_defaults(run=_explore)

    sweep = commands.add_parser("sweep", help="render a scene for every combination of --set values: the frames, "
                                "sweep.csv and a labelled contact sheet")
    sweep.add_argument("scene", help="the scene file (TOML)")
    sweep.add_argument("--set", action="append", default=[], dest="settings", metavar="KEY=VALUES", help=SET_HELP)
    sweep.add_argument("-o", "--output", default=None, help="the folder to write (default: the scene file's name "
                       "with _sweep, in the current folder)")
    sweep.add_argument("--force", action="store_true", help="render every frame again, also those the folder "
                       "holds already for the same scene and values")
    _cluster_arguments(sweep, "the frames")
    sweep.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    sweep.set_defaults(run=_sweep)

    animate = commands.add_parser("animate", help="render frames of a scene whose --set fields go from a to b, "
                                  "the camera turning by --orbit, to a video or a folder of frames")
    animate.add_argument("scene", help="the scene file (TOML)")
    animate.add_argument("--frames", type=_whole, default=60, help="how many frames (default: 60)")
    animate.add_argument("--set", action="append", default=[], dest="settings", metavar="KEY=VALUE",
                         help="KEY=a..b: the field goes from a at the first frame to b at the last, linearly "
                         "(vectors component by component); KEY=VALUE: every frame has it")
    animate.add_argument("--orbit", type=_real, default=0.0, metavar="DEG", help="turn the camera DEG degrees about "
                         "its look_at around its up over the animation (360: a turntable that loops)")
    animate.add_argument("--fps", type=_real, default=30.0, help="frames a second of the video (default: 30)")
    animate.add_argument("-o", "--output", default=None, help="a .mp4, .webm or .gif file, or a folder (a name "
                         "without a suffix) of PNG frames (default: the scene file's name with .mp4, in the "
                         "current folder)")
    animate.add_argument("--force", action="store_true", help="render every frame of a folder again")
    _cluster_arguments(animate, "the frames")
    animate.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    animate.set_defaults(run=_animate)

    export = commands.add_parser("export", help="write a scene in another renderer's convention: .pov (POV-Ray "
                                 "3.7), .xml (Mitsuba 3), .obj (Wavefront OBJ with its MTL), .gltf or .glb (glTF 2.0), .html (a three.js "
                                 "page), .gl.json (OpenGL's fixed-function glLight and glMaterial values)")
    export.add_argument("scene", help="the scene file (TOML), or a glTF (.gltf, .glb) or OBJ file whose lights, "
                        "camera and materials are read into a scene")
    export.add_argument("-o", "--output", required=True, help="the file to write; its suffix names the target")
    export.add_argument("--explain", action="store_true", help="print each term of each material and light, how "
                        "it maps, and whether exactly, approximately (its largest difference on a reference "
                        "sphere, in 8-bit levels) or not at all")
    export.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    export.set_defaults(run=_export)

    fitting = commands.add_parser("fit", help="fit named fields of a scene so that its rendering reproduces a "
                                  "target image: the fitted scene file, a report and a target | fit | difference figure")
    fitting.add_argument("scene", help="the scene file (TOML): geometry, camera and lights known")
    fitting.add_argument("target", help="the target image: .exr (linear) or a picture (decoded through "
                         "[render] gamma)")
    fitting.add_argument("--fit", default=None, metavar="FIELDS", help="comma-separated fields to fit: "
                         "materials.NAME.ka, kd, ks, ki, n, color, specular_color; ambient.intensity; "
                         "lights[J].intensity, attenuation, exponent, cutoff (default: ka, kd, ks and n of every "
                         "material)")
    fitting.add_argument("-o", "--output", default=None, help="the fitted scene file to write (default: the scene "
                         "file's name with _fitted.toml, in the current folder); the figure goes beside it as .png")
    fitting.add_argument("-q", "--quiet", action="store_true", help=QUIET_HELP)
    fitting.set_defaults(run=_fit)

    args = parser.parse_args(argv)
    warnings.showwarning = _warning_line
    if getattr(args, "quiet", False):
        warnings.simplefilter("ignore")
    try:
        args.run(args)
    except SceneError as error:
        print(f"shadelab: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("shadelab: interrupted", file=sys.stderr)
        return 130
    return 0


class _Parser(argparse.ArgumentParser):
    """A command's parser; ``listing``, if given, returns text that its --help ends with (made
    only when help is asked for, so that a command's start imports nothing it does not use).
    An argument it cannot read is one line, as a scene error (``shadelab: --frames: expected a
    whole number, got '1e9'``), and a word that starts like a negative number (``-1G``,
    ``-inf``) is a value, not an option."""

    def __init__(self, *args, listing=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.listing = listing
        self._negative_number_matcher = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

    def format_help(self):
        text = super().format_help()
        return text + "\n" + self.listing() if self.listing else text

    def error(self, message):
        """``shadelab: --option: reason`` (argparse's ``argument -o/--option: reason``), exit 2."""
        where, colon, reason = message.partition(": ")
        text = (where.removeprefix("argument ").split("/")[-1] + ": " + reason if where.startswith("argument ") and
                colon else message)
        self.exit(2, f"shadelab: {SceneError(text)}\n")


def _whole(text):
    """A whole number as an option gives it."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def _real(text):
    """A number as an option gives it (inf and nan too: the command's checks bound it)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _figure_listing():
    """The figures: each name and its title, wrapped to the terminal."""
    import shutil
    import textwrap

    from .figures import FIGURES

    titles = {name: make().title for name, make in FIGURES.items()}
    indent = 2 + max(map(len, titles)) + 2
    columns = max(shutil.get_terminal_size().columns - 2, indent + 30)
    return "figures:\n" + "".join(
        textwrap.fill(title, columns, initial_indent=f"  {name:<{indent - 4}}  ", subsequent_indent=" " * indent) + "\n"
        for name, title in titles.items())


def _cluster_arguments(parser, work):
    parser.add_argument("--workers", type=_whole, default=None, metavar="K", help=f"render {work} on a Dask cluster of "
                        "K worker processes of this machine (default, and 1: in this process, on all the cores)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS", help=f"render {work} on the workers of the "
                        "Dask cluster at ADDRESS, as tcp://host:8786 (default: $DASK_SCHEDULER_ADDRESS, if set)")


def _warning_line(message, category, filename, lineno, file=None, line=None):
    """A warning as one line on stderr (not Python's two, with the source line)."""
    print(f"shadelab: warning: {message}", file=sys.stderr if file is None else file)


def _bytes(text):
    """A size as a person writes it, 512M, 8G, 1.5T or a number of bytes, in bytes."""
    units = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}
    size = text.strip().upper().removesuffix("B").removesuffix("I")
    scale = units.get(size[-1:], 1)
    try:
        value = float(size[:-1] if size[-1:] in units else size) * scale
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a size such as 512M or 8G, got {text!r}") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a size greater than 0, such as 512M or 8G, got {text!r}")
    return int(value)


def _render(args):
    _tune_process()
    from .rendering.budget import out_of_memory
    from .image import check_output, save_aov, save_image
    from .model import deriv_names
    from .rendering import DIFFERENTIATED, render
    from .scene.fields import integer
    from .scene.file import load_scene
    from .scene.scene import MAX_DEPTH, MAX_SAMPLES

    scene = load_scene(args.scene)
    output = check_output(args.output or Path(Path(args.scene).stem + ".png"))
    for name, value in (("--width", args.width), ("--height", args.height)):
        if value is not None:
            integer(value, name, 1, MAX_SIZE)
    for name, value, high in (("--samples", args.samples, MAX_SAMPLES), ("--max-depth", args.max_depth, MAX_DEPTH)):
        if value is not None:
            integer(value, name, 1 if name == "--samples" else 0, high)
    if args.tiles is None and (args.workers, args.scheduler) != (None, None):
        raise SceneError("render the image in --tiles to render it on workers", "--workers" if args.workers else
                         "--scheduler")
    _check_cluster(args)
    if args.denoise or args.denoise is None and scene.render.denoise:     # before a path trace of minutes
        from .trace.denoise import denoiser

        denoiser()
    names = [n.strip() for n in args.aov.split(",") if n.strip()]
    for name in [] if names == ["all"] else names:     # the files beside too, before any work
        if not re.fullmatch(r"\w+", name):
            raise SceneError(f"unknown term {quoted(name)} (a term is a word such as diffuse or fatt_0)", "--aov")
        check_output(_beside(output, name))
    derivs = [name for name in names if name.startswith("d_")]
    known = deriv_names(len(scene.lights))
    for name in derivs:
        if name not in known:
            raise SceneError(f"unknown derivative {name!r} (this scene has: {', '.join(known)})", "--aov")
    if derivs and args.tiles is not None:
        raise SceneError("derivative AOVs are not rendered in --tiles", "--aov")
    if derivs and (args.renderer or scene.render.renderer) not in DIFFERENTIATED:
        raise SceneError(f'derivative AOVs come from the rasterizer and the ray tracer only (the renderer is '
                         f'"{args.renderer or scene.render.renderer}")', "--aov")
    options = dict(shading=args.shading, width=args.width, height=args.height, renderer=args.renderer,
                   samples=args.samples, max_depth=args.max_depth, shadows=args.shadows, denoise=args.denoise,
                   max_memory=args.max_memory, progress=not args.quiet)

    def rendered(**more):
        try:
            if args.tiles is None:
                return render(scene, **options, **more)
            from .scale.tiles import render_tiled

            return render_tiled(scene, args.tiles, workers=args.workers, scheduler=args.scheduler, **options, **more)
        except SceneError as error:      # a scene that cannot be rendered: its file named
            raise (error if error.source or error.field in CLUSTER_FIELDS else error.in_file(args.scene)) from None
        except MemoryError:
            settings = scene.render
            raise out_of_memory(scene, args.renderer or settings.renderer, args.width or settings.width,
                                args.height or settings.height, bool(more) or bool(args.denoise)).in_file(
                                    args.scene) from None

    if not names:
        save_image(rendered(), output)
        written = [output]
    else:
        image, aovs = rendered(aovs=True, **({"derivs": derivs} if derivs else {}))
        if names == ["all"]:
            names = list(aovs)
        unknown = [n for n in names if n not in aovs]
        if unknown:
            raise SceneError(f"unknown term {unknown[0]!r} (this scene has: {', '.join(aovs)})", "--aov")
        save_image(image, output)
        written = [output] + [save_aov(aovs[n], n, _beside(output, n)) for n in names]
    if not args.quiet:
        for path in written:
            print(path)


def _beside(output, name):
    return output.with_name(f"{output.stem}_{name}{output.suffix}")


def _check_cluster(args):
    from .scene.fields import integer

    if getattr(args, "tiles", None) is not None:
        integer(args.tiles, "--tiles", 1, MAX_SIZE)
    elif hasattr(args, "tiles"):        # a render in one piece, in this process
        return
    from .scale.cluster import check

    check(None, args.workers, args.scheduler, option="--")


def _set_values(args, read):
    """The --set arguments as ``read`` (params.sweep_values or animation_values) gives them; a
    bad one is an error naming the scene file."""
    from .scale.params import parse_setting

    try:
        return read([parse_setting(text) for text in args.settings])
    except SceneError as error:
        raise error.in_file(args.scene) from None


def _sweep(args):
    _tune_process()
    from .scale.params import sweep_values
    from .scale.sweep import sweep

    _check_cluster(args)
    result = sweep(args.scene, _set_values(args, sweep_values), workers=args.workers, scheduler=args.scheduler,
                   output=args.output or Path(Path(args.scene).stem + "_sweep"), force=args.force,
                   progress=not args.quiet)
    if not args.quiet:
        for path in result.files:
            print(path)


def _animate(args):
    _tune_process()
    from .scale.animate import MAX_FPS, MAX_ORBIT, MIN_FPS, animate
    from .scale.params import animation_values
    from .scene.fields import integer, number

    _check_cluster(args)
    integer(args.frames, "--frames", 1, MAX_FRAMES)
    number(args.orbit, "--orbit", -MAX_ORBIT, MAX_ORBIT)
    number(args.fps, "--fps", MIN_FPS, MAX_FPS)
    output = args.output or Path(Path(args.scene).stem + ".mp4")
    animate(args.scene, _set_values(args, animation_values), frames=args.frames, orbit=args.orbit, fps=args.fps,
            output=output, workers=args.workers, scheduler=args.scheduler, force=args.force, progress=not args.quiet)
    if not args.quiet:
        print(output)


def _figures(args):
    _tune_process()
    from contextlib import nullcontext

    from .figures import FIGURES, write_figures
    from .image import output_folder
    from .progress import silenced

    only = [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = [n for n in only if n not in FIGURES]
    if unknown:
        raise SceneError(f"unknown figure {unknown[0]!r} (known: {', '.join(FIGURES)})", "--only")
    with silenced() if args.quiet else nullcontext():
        for path in write_figures(output_folder(args.output), only or None):
            if not args.quiet:
                print(path)


def _export(args):
    from .convention import export
    from .convention.terms import explanation

    written = export(args.scene, args.output)
    if args.explain:
        print(explanation(written.terms, written.target))
    if not args.quiet:
        for path in written.files:
            print(path)

def _fit(args):
    _tune_process()
    from .fitting import fit, fit_figure, read_target
    from .image import replace_file
    from .rendering import render
    from .scene.file import dump_scene, load_scene

    scene = load_scene(args.scene)
    if args.fit is None:
        fields = [f"materials.{name}.{key}" for name in scene.materials for key in ("ka", "kd", "ks", "n")]
    else:
        fields = [f.strip() for f in args.fit.split(",") if f.strip()]
        if not fields:
            raise SceneError("expected comma-separated field paths, as materials.NAME.ks", "--fit")
    output = Path(args.output or Path(args.scene).stem + "_fitted.toml")
    figure = output.with_suffix(".png")
    target = read_target(args.target, scene.render.gamma)
    try:
        fitted, report = fit(scene, target, fields, source=args.target)
    except SceneError as error:       # a field's error names the scene file; the target's names itself
        raise (error if error.source else error.in_file(args.scene)) from None
    text = dump_scene(fitted)
    image = render(fitted, renderer="raster", shadows=scene.render.casts_shadows(), progress=False)
    sheet = fit_figure(target, image, scene.render.gamma)
    replace_file(output, lambda stream: stream.write(text.encode("utf-8")))
    replace_file(figure, lambda stream: sheet.save(stream, format="PNG"))
    if not args.quiet:
        print(report)
        print(output)
        print(figure)


def _explore(args):
    _tune_process()
    try:
        from .explore.server import serve
    except ImportError as error:
        missing = (error.name or "a package").split(".")[0]
        raise SceneError(f'needs the web server packages ({missing} is missing): pip install "shadelab[explore]"',
                         "explore") from None

    if not 0 <= args.port <= 65535:
        raise SceneError(f"must be between 0 and 65535, got {args.port}", "--port")
    serve(args.scene, host=args.host, port=args.port, open_browser=not args.no_browser)


if __name__ == "__main__":
    sys.exit(main())
