"""``pgr bench``: robot-steps per second of the batch engine, its limit, plain NumPy and the single-run simulator."""

from __future__ import annotations

import argparse

from pgr.app.cli._common import declared
from pgr.library.resources import BENCH_HORIZON, BENCH_REPEATS, BENCH_STARTS, THREADS


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``pgr bench``."""
    be = subparsers.add_parser(
        "bench",
        help="robot-steps per second of the batch engine, its limit, plain NumPy and the single-run simulator",
        description="Measure, in one run on the same starts, the robot-steps per second of the batch engine (full "
        "hybrid behaviour), a plain NumPy-vectorised car-like PGR-O step with saturation (one thread, no events) "
        "and the single-run simulator, and the limit: the C kernel's bare vectorised car step (the same law, "
        "saturation and exact arc, every lane active, no hybrid logic) on the same starts and threads.",
    )
    be.add_argument("--json", action="store_true", help="print one JSON object")
    be.add_argument("--starts", type=declared(BENCH_STARTS), default=200_000, help=BENCH_STARTS.allowed)
    be.add_argument(
        "--horizon",
        type=declared(BENCH_HORIZON),
        default=20.0,
        help=f"seconds simulated per start ({BENCH_HORIZON.allowed})",
    )
    be.add_argument("--threads", type=declared(THREADS), default=None, help=f"{THREADS.allowed}; default: all cores")
    be.add_argument(
        "--repeats",
        type=declared(BENCH_REPEATS),
        default=BENCH_REPEATS.default,
        help=f"runs of the engine, each between two measurements of the limit ({BENCH_REPEATS.allowed}; "
        f"default {BENCH_REPEATS.default})",
    )
    be.set_defaults(func=_cmd_bench)


def _cmd_bench(args: argparse.Namespace) -> int:
    import json

    from pgr.studies.bench import run_bench

    res = run_bench(starts=args.starts, horizon=args.horizon, threads=args.threads, repeats=args.repeats)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"machine: {res['machine']}")
        for k in ("engine", "limit", "numpy", "single"):
            if res[k] is not None:
                print(f"{k:>8}: {res[k] / 1e6:10.2f} M robot-steps/s")
        print(f"engine / numpy: {res['ratio_engine_numpy']:.1f}x; engine / single: {res['ratio_engine_single']:.0f}x")
        if res["limit"]:
            print(
                f"engine / limit (the bare vectorised step): {res['ratio_engine_limit']:.2f} "
                f"(per CPU second: {res['ratio_engine_limit_cpu']:.2f}; "
                + (f"the median of {res['repeats']} engine runs, each" if res["repeats"] > 1 else "one engine run")
                + " against the limit measured just before and after it)"
            )
    return 0
