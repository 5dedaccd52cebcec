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


def _add_command(commands, name: str, module, help_text: str, raw: bool = False) -> None:
    """The subcommand ``name`` run by ``module``: its docstring the description (kept as written
    when ``raw``), its ``configure(parser)`` the options, its ``run(args)`` the command."""
    parser = commands.add_parser(
        name,
        help=help_text,
        description=module.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter if raw else argparse.HelpFormatter,
    )
    module.configure(parser)
    parser.set_defaults(run=module.run)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not _have_rich():
        return 2

    parser = argparse.ArgumentParser(
        prog="napose", description="napose: camera pose from 2D-3D correspondences (PnP)."
    )
    parser.add_argument("--version", action="version", version=f"napose {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    from napose.tools import demo, realdata

    _add_command(
        commands, "demo", demo, "solve a few random scenes with every method and print the errors"
    )
    _add_command(
        commands,
        "realdata",
        realdata,
        "napose on OpenCV's chessboard views and a COLMAP scene, against their reference poses",
    )

    from napose.tools import bench
    from napose.tools.bench import ml, overhead, planar, robust, speed

    bench_parser = commands.add_parser(
        "bench", help="benchmarks against OpenCV and PoseLib", description=bench.__doc__
    )
    benches = bench_parser.add_subparsers(dest="bench", required=True, metavar="BENCH")
    _add_command(
        benches,
        "planar",
        planar,
        "planar targets: napose vs cv2 IPPE, IPPE_SQUARE and SQPnP",
        raw=True,
    )
    _add_command(benches, "speed", speed, "time and accuracy against OpenCV and PoseLib")
    _add_command(
        benches,
        "overhead",
        overhead,
        "the cost of a call through Python on top of the C++ solve; solve_batch",
    )
    _add_command(
        benches,
        "robust",
        robust,
        "outliers: napose.estimate vs cv2.solvePnPRansac and PoseLib",
        raw=True,
    )
    _add_command(
        benches,
        "ml",
        ml,
        "maximum-likelihood refinement vs cv2 ITERATIVE, refineLM and PoseLib; NEES study",
        raw=True,
    )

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
