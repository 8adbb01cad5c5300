"""``pgr reproduce``: every study pgr implements, regenerated into one folder with DIR/report.md."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr reproduce``."""
    rep = subparsers.add_parser(
        "reproduce",
        help="regenerate every study into a folder with one report",
        description="Run every study pgr implements (figures, tables of the dissertation's "
        "numbers beside ours with the deviation) and write DIR/report.md with its figures.",
    )
    rep.add_argument("out", metavar="DIR", help="output folder (created if needed)")
    rep.add_argument("--quick", action="store_true", help="smaller grids, for a fast look")
    rep.add_argument(
        "--data",
        metavar="DIR",
        default=None,
        help="folder of the real datasets (victoria_park/, mrclam/); default: $PGR_DATA_DIR or ../shared/data",
    )
    rep.set_defaults(func=_cmd_reproduce)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from pathlib import Path

    from pgr.app.cli._common import use_agg
    from pgr.app.report import reproduce
    from pgr.app.writers.atomic import output_folder

    use_agg()
    with output_folder(args.out) as out:
        path = reproduce(out, quick=args.quick, data_dir=args.data, shown_as=args.out)
    print(f"wrote {Path(args.out) / path.name}")
    return 0
