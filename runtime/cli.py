"""The ``formation`` command line: one entry point, one module per sub-command.

Sub-commands import their modules lazily, so ``formation simulate`` never
loads SymPy or Jinja2 (the runtime stays light; see ARCHITECTURE.md).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from runtime.errors import FormationError

# sub-command -> (module, one-line help). Each module defines
# ``add_arguments(parser)`` and ``run(args) -> int``.
COMMANDS: dict[str, tuple[str, str]] = {
    "check": ("derive.check_cmd", "re-derive the formation dynamics and audit the paper"),
    "generate": ("derive.generate_cmd", "generate CasADi functions and C sources"),
    "simulate": ("runtime.simulate_cmd", "simulate a scenario with one or all controllers"),
    "reproduce": ("runtime.reproduce_cmd", "audit + the paper's four scenarios + report"),
    "export-c": ("derive.export_cmd", "export the follower controller as embedded C"),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; only ``command``'s module is imported (the others stay unloaded)."""
    parser = argparse.ArgumentParser(
        prog="formation",
        description="Robust leader-follower formations: derivation, code generation, "
        "simulation (Qian, Tong, Xu: SMC with fuzzy compensator).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name != command:
            continue
        mod = importlib.import_module(module)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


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
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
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
