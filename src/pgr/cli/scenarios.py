"""``pgr scenarios``: list, show or locate the shipped scenarios, or print every scenario key."""

from __future__ import annotations

import argparse

from ..errors import PgrError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr scenarios``."""
    s = subparsers.add_parser(
        "scenarios",
        help="list, show or locate the shipped scenarios, or list the scenario keys",
        description="Shipped scenarios reproduce the dissertation's figures. "
        "'list' names them, 'show NAME' prints one, 'path NAME' prints its file path, "
        "'keys' prints every scenario key with its type, range and meaning.",
    )
    s.add_argument("action", choices=("list", "show", "path", "keys"))
    s.add_argument("name", nargs="?", help="scenario name for show/path (e.g. fig2-4)")
    s.set_defaults(func=_cmd_scenarios)


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from ..config.scenario import builtin_scenario_path, builtin_scenarios, schema_table

    if args.action == "list":
        for name in builtin_scenarios():
            print(name)
    elif args.action == "keys":
        print(schema_table())
    else:
        if not args.name:
            raise PgrError(f"'pgr scenarios {args.action}' needs a scenario name")
        p = builtin_scenario_path(args.name)
        print(p if args.action == "path" else p.read_text(encoding="utf-8"), end="\n" if args.action == "path" else "")
    return 0
