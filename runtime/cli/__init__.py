"""The ``formation`` command line: the one composition point of the derivation
(:mod:`derive`, SymPy) and the runtime, one module per sub-command.

Sub-commands import their modules only when they run, so ``formation simulate``
never loads SymPy (the runtime stays light; see docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import argparse
import difflib
import sys
from collections.abc import Callable
from types import ModuleType

import runtime
from runtime.base.errors import FormationError


def _check() -> ModuleType:
    from runtime.cli import check

    return check


def _generate() -> ModuleType:
    from runtime.cli import generate

    return generate


def _simulate() -> ModuleType:
    from runtime.cli import simulate

    return simulate


def _reproduce() -> ModuleType:
    from runtime.cli import reproduce

    return reproduce


def _animate() -> ModuleType:
    from runtime.cli import animate

    return animate


def _campaign() -> ModuleType:
    from runtime.cli import campaign

    return campaign


def _export_mjcf() -> ModuleType:
    from runtime.cli import export_mjcf

    return export_mjcf


def _export_c() -> ModuleType:
    from runtime.cli import export_c

    return export_c


def _export_fmu() -> ModuleType:
    from runtime.cli import export_fmu

    return export_fmu


def _bag() -> ModuleType:
    from runtime.cli import bag

    return bag


def _export_py() -> ModuleType:
    from runtime.cli import export_py

    return export_py


def _export_robotarium() -> ModuleType:
    from runtime.cli import export_robotarium

    return export_robotarium


def _compare_run() -> ModuleType:
    from runtime.cli import compare_run

    return compare_run


#: sub-command -> (its module, imported only when that command runs; one-line help).
#: Each module defines ``add_arguments(parser)`` and ``run(args) -> int``.
COMMANDS: dict[str, tuple[Callable[[], ModuleType], str]] = {
    "check": (_check, "re-derive the formation dynamics and audit the paper"),
    "generate": (_generate, "generate CasADi functions and C sources"),
    "simulate": (_simulate, "simulate a scenario with one or all controllers"),
    "reproduce": (_reproduce, "audit + the paper's four scenarios + report"),
    "export-c": (_export_c, "export the follower controller as embedded C"),
    "export-mjcf": (_export_mjcf, "write a scenario's team as MuJoCo MJCF"),
    "export-fmu": (_export_fmu, "export the controller or a plant as an FMI co-simulation FMU"),
    "bag": (_bag, "write a ROS 2 bag (MCAP) and a Foxglove layout of runs written"),
    "export-py": (_export_py, "export the follower controller as a NumPy-only Python module"),
    "export-robotarium": (
        _export_robotarium,
        "export a scenario as an experiment for the Robotarium testbed",
    ),
    "compare-run": (_compare_run, "compare a Robotarium run's record with our simulation"),
    "animate": (_animate, "an MP4 or GIF of a run: the formation moving"),
    "campaign": (_campaign, "Monte Carlo robustness campaign on Dask (local or a cluster)"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; only ``command``'s module is imported (the others stay unloaded)."""
    parser = argparse.ArgumentParser(
        prog="formation",
        description="Robust leader-follower formations: derivation, code generation, "
        "simulation (Qian, Tong, Xu: SMC with fuzzy compensator).",
    )
    parser.add_argument(
        "--version", action="version", version=f"formation {version()}", help="print the version"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (load, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name != command:
            continue
        mod = load()
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run, _parser=p)
    return parser


def version() -> str:
    """The distribution's version (``runtime.__version__``)."""
    return runtime.__version__


def _unknown_options(parser: argparse.ArgumentParser, extras: list[str]) -> str:
    """``unrecognized arguments: ...`` with a "did you mean" for each misspelt option."""
    options = [o for a in parser._actions for o in a.option_strings if o.startswith("--")]
    words = []
    for word in extras:
        flag = word.split("=", 1)[0]
        close = difflib.get_close_matches(flag, options, n=1, cutoff=0.6)
        hint = f" (did you mean {close[0]}?)" if flag.startswith("-") and close else ""
        words.append(word + hint)
    return "unrecognized arguments: " + " ".join(words)


def _command_of(argv: list[str]) -> str | None:
    """The sub-command named in ``argv`` (the first word that is one), if any."""
    for word in argv:
        if word in COMMANDS:
            return word
        if not word.startswith("-"):
            return None
    return None


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; user mistakes print one line on stderr and exit non-zero."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command_of(argv))
    args, extras = parser.parse_known_args(argv)
    if args.command is None:
        if extras:
            parser.error(_unknown_options(parser, extras))
        parser.print_help()
        return 2
    if extras:  # the sub-command's usage, not the top level's
        args._parser.error(_unknown_options(args._parser, extras))
    try:
        return int(args._run(args) or 0)
    except FormationError as exc:
        print(f"formation {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"formation {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
