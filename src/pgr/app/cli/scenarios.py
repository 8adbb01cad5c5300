"""``pgr scenarios``: list, show or locate the shipped scenarios and missions, print every scenario
key, or the JSON Schema of a scenario file."""

from __future__ import annotations

import argparse

from pgr.library.errors import PgrError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr scenarios``."""
    s = subparsers.add_parser(
        "scenarios",
        help="list, show or locate the shipped scenarios and missions, list the scenario keys, print the schema",
        description="Shipped scenarios reproduce the dissertation's figures; shipped missions are survey "
        "missions (pgr mission NAME). 'list' names them with a one-line description, 'show NAME' prints one, "
        "'path NAME' prints its file path, 'keys' prints every scenario key with its type, range and meaning, "
        "'schema' prints the JSON Schema (draft 2020-12) of a scenario file, for editors.",
    )
    s.add_argument("action", choices=("list", "show", "path", "keys", "schema"))
    s.add_argument("name", nargs="?", help="scenario or mission name for show/path (e.g. fig2-4, landfill_survey)")
    s.set_defaults(func=_cmd_scenarios)


def _listing() -> str:
    """``pgr scenarios list``: every shipped scenario, then every shipped mission, one line each."""
    from pgr.app.config import shipped

    lines = []
    for kind, title in (("scenario", "scenarios (pgr run NAME)"), ("mission", "missions (pgr mission NAME)")):
        names = shipped.names(kind)
        width = max(len(n) for n in names) if names else 0
        lines.append(f"{title}:")
        for n in names:
            desc = shipped.summary_line(shipped.describe(shipped.path_of(n, (kind,))), max(40, 96 - width))
            lines.append(f"  {n:<{width}}  {desc}".rstrip())
    return "\n".join(lines)


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from pgr.app.config import shipped
    from pgr.app.config.scenario import schema_table

    if args.action == "list":
        print(_listing())
    elif args.action == "keys":
        print(schema_table())
    elif args.action == "schema":
        import json

        from pgr.app.config.scenario import json_schema

        print(json.dumps(json_schema(), indent=2))
    else:
        if not args.name:
            raise PgrError(f"'pgr scenarios {args.action}' needs a scenario or mission name (pgr scenarios list)")
        p = shipped.path_of(args.name, ("scenario", "mission"))
        print(p if args.action == "path" else p.read_text(encoding="utf-8"), end="\n" if args.action == "path" else "")
    return 0
