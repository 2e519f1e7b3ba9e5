"""The command line: ``shadelab render``, ``shadelab figures``, ``shadelab explore``. A thin
layer over the API.

Bad input never ends in a traceback: the one-line SceneError goes to stderr and the exit
status is 2.
"""

import argparse
import os
import sys
import warnings
from pathlib import Path

# NumPy's BLAS threads would spin on the other core for a tenth of a second after each matrix
# product; shadelab's work is in its own kernels. Read when NumPy loads, so set before it does.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from . import __version__  # noqa: E402 (after the environment it reads)
from .scene.fields import SceneError  # noqa: E402
from .scene.scene import MAX_SIZE, RENDERERS, SHADING_MODES  # noqa: E402

AOV_HELP = ("comma-separated terms to write beside the image as OUT_NAME.SUFFIX (their float values in .exr "
            "or .npy, else pictures): intrinsic, ambient, "
            "diffuse, specular, diffuse_J, specular_J, n_dot_l_J, r_dot_v_J, fatt_J, spot_J "
            "(J = light index), normal, depth, coverage, clipped, reflected and transmitted (ray and path "
            "tracers), indirect, variance, albedo and noisy (path tracer; noisy with --denoise), or all")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="shadelab", description="Render the classical lighting "
                                     "and shading models of computer graphics.")
    parser.add_argument("--version", action="version", version=f"shadelab {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    render = commands.add_parser("render", help="render a scene file to an image")
    render.add_argument("scene", help="the scene file (TOML)")
    render.add_argument("-o", "--output", default=None, help="the image to write (default: the scene file's name "
                        "with .png, in the current folder)")
    render.add_argument("--shading", choices=SHADING_MODES, help="override [render] shading")
    render.add_argument("--width", type=int, help="override [render] width")
    render.add_argument("--height", type=int, help="override [render] height")
    render.add_argument("--renderer", choices=RENDERERS, help="override [render] renderer")
    render.add_argument("--samples", type=int, help="override [render] samples (rays or paths per pixel)")
    render.add_argument("--max-depth", type=int, help="override [render] max_depth (bounces)")
    render.add_argument("--shadows", action=argparse.BooleanOptionalAction, default=None,
                        help="cast shadows or not (default: [render] shadows, else on when ray tracing)")
    render.add_argument("--denoise", action=argparse.BooleanOptionalAction, default=None,
                        help="denoise a path-traced image with Intel Open Image Denoise (default: [render] denoise)")
    render.add_argument("--max-memory", type=_bytes, default=None, metavar="SIZE",
                        help="allow a render this much memory, e.g. 8G or 512M (default: what the machine has free)")
    render.add_argument("--aov", default="", help=AOV_HELP)
    render.add_argument("-q", "--quiet", action="store_true", help="print nothing (no progress, paths or "
                        "warnings), only an error that stops the command")
    render.set_defaults(run=_render)

    figures = commands.add_parser("figures", help="regenerate every figure of the lecture",
                                  listing=_figure_listing)
    figures.add_argument("-o", "--output", default="figures", help="the folder to write (default: figures)")
    figures.add_argument("--only", default="", help="comma-separated figure names (default: all)")
    figures.add_argument("-q", "--quiet", action="store_true", help="print nothing (no progress, paths or "
                         "warnings), only an error that stops the command")
    figures.set_defaults(run=_figures)

    explore = commands.add_parser("explore", help="change every parameter of the model live, in a web browser")
    explore.add_argument("scene", nargs="?", help="the scene file (TOML; default: the lecture's slide-14 spheres)")
    explore.add_argument("--host", default="127.0.0.1", help="the address to listen on (default: 127.0.0.1, "
                         "this machine only)")
    explore.add_argument("--port", type=int, default=0, help="the port (default: a free one)")
    explore.add_argument("--no-browser", action="store_true", help="print the address, do not open a browser")
    explore.set_defaults(run=_explore)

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
    only when help is asked for, so that a command's start imports nothing it does not use)."""

    def __init__(self, *args, listing=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.listing = listing

    def format_help(self):
        text = super().format_help()
        return text + "\n" + self.listing() if self.listing else text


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


def _warning_line(message, category, filename, lineno, file=None, line=None):
    """A warning as one line on stderr (not Python's two, with the source line)."""
    print(f"shadelab: warning: {message}", file=sys.stderr if file is None else file)


def _bytes(text):
    """A size as a person writes it, 512M, 8G, 1.5T or a number of bytes, in bytes."""
    units = {"K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}
    text = text.strip().upper().removesuffix("B").removesuffix("I")
    scale = units.get(text[-1:], 1)
    try:
        value = float(text[:-1] if text[-1:] in units else text) * scale
    except ValueError:
        raise argparse.ArgumentTypeError("expected a size such as 512M or 8G") from None
    if not value > 0 or value != value or value == float("inf"):
        raise argparse.ArgumentTypeError("expected a size greater than 0, such as 512M or 8G")
    return int(value)


def _tune_process():
    """Settings for a shadelab process, made before any kernel runs.

    glibc keeps the memory a render frees instead of handing it back to the kernel: the ray
    tracer allocates and frees the arrays of each tile and bounce, and the rasterizer those of
    each frame, and by default each freed block is unmapped or trimmed and the next tile or
    frame faults the same pages in again (some 10^5 page faults, a quarter of a 1920x1080 ray
    trace on a 2-core machine, a fifth of a rasterized frame). (The package itself has the
    kernels' OpenMP workers sleep between loops.)"""
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return
    m_trim_threshold, m_mmap_threshold = -1, -3
    libc.mallopt(m_mmap_threshold, 32 << 20)
    libc.mallopt(m_trim_threshold, 1 << 30)


def _render(args):
    _tune_process()
    from .image import check_output, save_aov, save_image
    from .rendering import render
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
    names = [n.strip() for n in args.aov.split(",") if n.strip()]
    for name in [] if names == ["all"] else names:     # the files beside too, before any work
        check_output(_beside(output, name))
    options = dict(shading=args.shading, width=args.width, height=args.height, renderer=args.renderer,
                   samples=args.samples, max_depth=args.max_depth, shadows=args.shadows, denoise=args.denoise,
                   max_memory=args.max_memory, progress=not args.quiet)

    def rendered(**more):
        try:
            return render(scene, **options, **more)
        except SceneError as error:      # a scene that cannot be rendered: its file named
            raise (error if error.source else error.in_file(args.scene)) from None

    if not names:
        save_image(rendered(), output)
        written = [output]
    else:
        image, aovs = rendered(aovs=True)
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
