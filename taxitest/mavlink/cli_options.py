"""Command-line options for streaming, recording and pacing, shared by `taxitest run` and others."""

from __future__ import annotations

import argparse
from pathlib import Path

from taxitest.errors import InputError
from taxitest.mavlink.pacing import Pacer


def _rate(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        if not sep:
            raise ValueError
        return name.strip().upper(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected MESSAGE=HZ, e.g. ATTITUDE=20") from None


def add_stream_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --mavlink, --allow-remote, --tlog, --realtime, --mavlink-sysid, --mavlink-compid, --mavlink-rate."""
    group = parser.add_argument_group("MAVLink streaming")
    group.add_argument("--mavlink", metavar="URL", action="append", default=[],
                       help="stream the run to a pymavlink URL, e.g. udpout:127.0.0.1:14550 (repeatable)")
    group.add_argument("--allow-remote", action="store_true",
                       help="allow --mavlink links beyond this machine (a bind other than 127.x.x.x, a remote target, "
                            "multicast); without it they are refused")
    group.add_argument("--tlog", metavar="FILE", type=Path, help="record the MAVLink stream to a .tlog file")
    group.add_argument("--realtime", metavar="FACTOR", nargs="?", type=float, const=1.0, default=None,
                       help="pace simulated time to the wall clock (FACTOR x real time, default 1)")
    group.add_argument("--mavlink-sysid", metavar="ID", type=int, default=1, help="MAVLink system id (default 1)")
    group.add_argument("--mavlink-compid", metavar="ID", type=int, default=1,
                       help="MAVLink component id (default 1; ground stations expect 1)")
    group.add_argument("--mavlink-rate", metavar="MSG=HZ", type=_rate, action="append", default=[],
                       help="override a stream rate in simulated time, e.g. GLOBAL_POSITION_INT=5 (repeatable)")


REALTIME_RANGE = (0.01, 1000.0)  # --realtime FACTOR: 100x slower to 1000x faster than the wall clock


def check_stream_args(args: argparse.Namespace) -> None:
    """Every streaming option checked as a run would (ids, rates, the loopback guard of each link, --realtime),
    without opening anything: `run --check` says exit 2 exactly where the run would. Without any of them
    there is nothing to check (and telemetry, with numpy under it, is not imported for it)."""
    defaults = (args.mavlink_sysid, args.mavlink_compid) == (1, 1) and not args.mavlink_rate
    if args.mavlink or args.tlog is not None or not defaults:
        from taxitest.mavlink.telemetry import check_sink_options

        check_sink_options(args.mavlink, system_id=args.mavlink_sysid, component_id=args.mavlink_compid,
                           rates=dict(args.mavlink_rate), allow_remote=args.allow_remote)
    pacer_from_args(args)


def sinks_from_args(args: argparse.Namespace) -> list:
    """The sinks the options ask for (empty list when neither --mavlink nor --tlog is given)."""
    if not args.mavlink and args.tlog is None:
        return []
    from taxitest.mavlink.telemetry import make_sinks

    return make_sinks(args.mavlink, args.tlog, system_id=args.mavlink_sysid, component_id=args.mavlink_compid,
                      rates=dict(args.mavlink_rate), allow_remote=args.allow_remote, paced=args.realtime is not None)


def streams_from_args(args: argparse.Namespace) -> tuple[list, Pacer | None]:
    """(sinks, pacer) for `taxitest run`: what the runner streams to and how it paces (None = full speed)."""
    return sinks_from_args(args), pacer_from_args(args)


def pacer_from_args(args: argparse.Namespace) -> Pacer | None:
    """A Pacer for --realtime [FACTOR], or None for a headless run at full speed."""
    if args.realtime is None:
        return None
    low, high = REALTIME_RANGE
    if not low <= args.realtime <= high:  # NaN fails too
        raise InputError(f"--realtime {args.realtime:g}: expected a factor from {low:g} to {high:g} "
                         "(times real time)")
    return Pacer(args.realtime)
