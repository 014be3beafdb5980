"""`taxitest hil-client SCENARIO.toml`: drive a running `taxitest serve` with the scenario's own controller.

The client builds the scenario's controller, connects to the server's --link, rebuilds the state from
what the server sends every plant step and answers each with HIL_ACTUATOR_CONTROLS (force_torque
channel map, lockstep flag set); see taxitest/mavlink/hil_client.py. Give it the scenario file and the
--set overrides the server was given. It ends when the server powers off or is silent for --idle-timeout.
"""

from __future__ import annotations

import math
import sys

from taxitest.errors import EXIT_OK, InputError

IDLE_TIMEOUT_MAX_S = 3600.0


def add_parser(sub):
    p = sub.add_parser("hil-client", help="drive a running `taxitest serve` with the scenario's controller",
                       description=__doc__.splitlines()[0].split(": ", 1)[1])
    p.add_argument("scenario", help="the scenario file the server runs (TOML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value, as given to the server (repeatable)")
    p.add_argument("--link", default="tcp:127.0.0.1:4560", help="the server's pymavlink URL (default %(default)s)")
    p.add_argument("--allow-remote", action="store_true", help="allow a server that is not on this machine")
    p.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key (32 bytes or 64 hex), as the server's")
    p.add_argument("--sysid", type=int, default=245, help="this client's MAVLink system id (default 245)")
    p.add_argument("--idle-timeout", type=float, default=5.0, metavar="S",
                   help="stop when the server is silent this long [s] (default 5)")
    p.set_defaults(func=main)


def main(args) -> int:
    from taxitest.commands.serve import refuse_sensors
    from taxitest.mavlink import link
    from taxitest.mavlink.channels import ChannelMap
    from taxitest.mavlink.hil_client import HilClient
    from taxitest.mavlink.signing import SigningGuard, read_key
    from taxitest.mavlink.urls import check_link
    from taxitest.scenario import load_scenario
    from taxitest.scenario.build import build_controller, build_parts

    if not 1 <= args.sysid <= 255:
        raise InputError(f"--sysid {args.sysid}: expected 1..255")
    if not (math.isfinite(args.idle_timeout) and 0 < args.idle_timeout <= IDLE_TIMEOUT_MAX_S):
        raise InputError(f"--idle-timeout {args.idle_timeout}: expected 0..{IDLE_TIMEOUT_MAX_S:g} s")
    check_link(args.link, args.allow_remote)
    signing = SigningGuard(read_key(args.signing_key), link_id=1) if args.signing_key else None
    from taxitest.traffic.schema import without_traffic

    scenario = without_traffic(load_scenario(args.scenario, args.overrides), "hil-client")
    refuse_sensors(scenario)
    parts = build_parts(scenario)
    controller = build_controller(parts)
    conn = link.open_link(args.link, args.sysid, 1, allow_remote=args.allow_remote)
    channels = ChannelMap(parts.aircraft.model, dt=1.0 / parts.scenario.plant.rate_hz)
    client = HilClient(controller, conn, frame=parts.info.frame, channels=channels,
                       start_theta=parts.start.theta, signing=signing, idle_timeout=args.idle_timeout)
    try:
        records = client.run()
    finally:
        conn.close()
    print(f"taxitest hil-client: {len(records)} steps answered", file=sys.stderr)
    return EXIT_OK
