"""Command line: one subcommand = one library call.

Each subcommand has an ``_add_<name>(subparsers)`` function that registers it and a
``_cmd_<name>(args) -> int`` that runs it. Heavy modules are imported inside the command
so that ``autocomplete3d --help`` starts fast.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from autocomplete3d import __version__


def _add_dataset(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("dataset", help="generate or inspect datasets of simulated flights")
    dsub = p.add_subparsers(dest="dataset_cmd", required=True)
    g = dsub.add_parser("generate", help="generate simulated motions with their full truth")
    g.add_argument("--n", type=int, required=True, help="number of motions")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--out", required=True, help="output directory")
    g.add_argument(
        "--balance",
        choices=["balanced", "thesis"],
        default="balanced",
        help="class balance: equal, or the thesis's 295 cylinder / 217 cone / 279 box",
    )
    g.add_argument("--workers", type=int, default=1)
    g.set_defaults(func=_cmd_dataset_generate)


def _cmd_dataset_generate(args: argparse.Namespace) -> int:
    from autocomplete3d.dataset.generate import generate_dataset

    generate_dataset(
        n=args.n, seed=args.seed, out=args.out, balance=args.balance, workers=args.workers
    )
    return 0


#: Registration functions, in the order shown by ``--help``.
_COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [_add_dataset]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="autocomplete3d",
        description="Assisted drone teleoperation: recognise, fit and complete 3D orbits.",
    )
    parser.add_argument("--version", action="version", version=f"autocomplete3d {__version__}")
    sub = parser.add_subparsers(dest="command")
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except ValueError as exc:  # bad user input: one line, no traceback
        print(f"autocomplete3d: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
