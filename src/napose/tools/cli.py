"""The ``napose`` command line: ``napose demo``, ``napose realdata``, ``napose bench`` and
``napose reproduce``."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

_REPRODUCE_MODULE = "napose.tools.reproduce.cli"


def _version() -> str:
    from importlib.metadata import version

    return version("napose")


def _load_reproduce():
    """napose.tools.reproduce.cli, or None after printing why it cannot be imported."""
    try:
        return importlib.import_module(_REPRODUCE_MODULE)
    except ModuleNotFoundError as error:
        if error.name in ("napose.tools.reproduce", _REPRODUCE_MODULE):
            print(
                "napose reproduce: this installation of napose has no experiment module "
                f"({_REPRODUCE_MODULE} is missing).",
                file=sys.stderr,
            )
        else:
            print(
                f"napose reproduce: cannot import {_REPRODUCE_MODULE}: {error}. "
                "Install the experiment's extras: pip install 'napose[cli,peers,plot]'.",
                file=sys.stderr,
            )
        return None


def _have_rich() -> bool:
    """Whether rich, the command line's extra, is installed (else say how to install it)."""
    if importlib.util.find_spec("rich") is not None:
        return True
    print(
        "napose: the command line needs rich, the cli extra of napose: pip install 'napose[cli]' "
        "(from a source checkout: bash scripts/bootstrap.sh cli).",
        file=sys.stderr,
    )
    return False


def _command(argv: list[str]) -> str | None:
    """The subcommand named in argv (the first word that is not an option)."""
    return next((arg for arg in argv if not arg.startswith("-")), None)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not _have_rich():
        return 2

    parser = argparse.ArgumentParser(
        prog="napose", description="napose: camera pose from 2D-3D correspondences (PnP)."
    )
    parser.add_argument("--version", action="version", version=f"napose {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    from napose.tools import demo

    demo_parser = commands.add_parser(
        "demo",
        help="solve a few random scenes with every method and print the errors",
        description=demo.__doc__,
    )
    demo.configure(demo_parser)
    demo_parser.set_defaults(run=demo.run)

    from napose.tools import realdata

    realdata_parser = commands.add_parser(
        "realdata",
        help="napose on OpenCV's chessboard views and a COLMAP scene, against their reference poses",
        description=realdata.__doc__,
    )
    realdata.configure(realdata_parser)
    realdata_parser.set_defaults(run=realdata.run)

    from napose.tools import bench

    bench_parser = commands.add_parser(
        "bench", help="benchmarks against OpenCV and PoseLib", description=bench.__doc__
    )
    benches = bench_parser.add_subparsers(dest="bench", required=True, metavar="BENCH")

    from napose.tools.bench import planar

    planar_parser = benches.add_parser(
        "planar",
        help="planar targets: napose vs cv2 IPPE, IPPE_SQUARE and SQPnP",
        description=planar.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    planar.configure(planar_parser)
    planar_parser.set_defaults(run=planar.run)

    from napose.tools.bench import speed

    speed_parser = benches.add_parser(
        "speed", help="time and accuracy against OpenCV and PoseLib", description=speed.__doc__
    )
    speed.configure(speed_parser)
    speed_parser.set_defaults(run=speed.run)

    from napose.tools.bench import overhead

    overhead_parser = benches.add_parser(
        "overhead",
        help="the cost of a call through Python on top of the C++ solve; solve_batch",
        description=overhead.__doc__,
    )
    overhead.configure(overhead_parser)
    overhead_parser.set_defaults(run=overhead.run)

    from napose.tools.bench import robust

    robust_parser = benches.add_parser(
        "robust",
        help="outliers: napose.estimate vs cv2.solvePnPRansac and PoseLib",
        description=robust.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    robust.configure(robust_parser)
    robust_parser.set_defaults(run=robust.run)

    from napose.tools.bench import ml

    ml_parser = benches.add_parser(
        "ml",
        help="maximum-likelihood refinement vs cv2 ITERATIVE, refineLM and PoseLib; NEES study",
        description=ml.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ml.configure(ml_parser)
    ml_parser.set_defaults(run=ml.run)

    reproduce_parser = commands.add_parser(
        "reproduce", help="run the paper's experiment", add_help=False
    )
    if _command(argv) == "reproduce":
        reproduce = _load_reproduce()
        if reproduce is None:
            return 2
        reproduce_parser.add_argument(
            "-h", "--help", action="help", help="show this help message and exit"
        )
        reproduce.configure(reproduce_parser)
        reproduce_parser.set_defaults(run=reproduce.run)

    args = parser.parse_args(argv)
    code = args.run(args)
    return 0 if code is None else int(code)
