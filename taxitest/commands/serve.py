"""`taxitest serve SCENARIO.toml`: run the scenario's plant as a MAVLink simulator (HIL style).

An external controller or autopilot connects over --link (default tcpin:127.0.0.1:4560, the
PX4 simulator port) and drives the plant with HIL_ACTUATOR_CONTROLS (channel maps in
taxitest/mavlink/channels.py) or MANUAL_CONTROL. `python -m taxitest.mavlink.hil_client
SCENARIO.toml` is such a client running the scenario's own controller; give both the same
--set overrides. With --mode actuators the JSBSim plant takes throttle, brakes and steering as
sent (bypassing its force/torque adapter); the unicycle plant takes their force/torque equivalent.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from taxitest.errors import EXIT_OK, EXIT_RUN_FAILED, InputError


def add_parser(sub):
    p = sub.add_parser("serve", help="serve a scenario's plant over MAVLink to an external controller (HIL style)")
    p.add_argument("scenario", help="scenario file (TOML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value, e.g. --set duration=20 (repeatable; give the client the same)")
    p.add_argument("--link", default="tcpin:127.0.0.1:4560", help="pymavlink URL to serve on (default %(default)s)")
    p.add_argument("--allow-remote", action="store_true", help="allow a link that is not on 127.0.0.1")
    p.add_argument("--lockstep", action="store_true", help="step the plant once per HIL_ACTUATOR_CONTROLS")
    p.add_argument("--mode", choices=("force_torque", "actuators"), default="force_torque",
                   help="HIL_ACTUATOR_CONTROLS channel map (default %(default)s)")
    p.add_argument("--timeout", type=float, default=0.5, metavar="S",
                   help="link-loss timeout [s of wall time]: then idle thrust and full brakes (default 0.5)")
    p.add_argument("--wait", type=float, default=60.0, metavar="S",
                   help="how long to wait for the first command [s] (default 60)")
    p.add_argument("--signing-key", metavar="FILE", type=Path, help="MAVLink 2 signing key (32 bytes or 64 hex)")
    p.add_argument("--sysid", type=int, default=1, help="the simulator's MAVLink system id (default 1)")
    p.add_argument("--log", metavar="FILE", type=Path,
                   help="write the served steps as CSV (state, command, failsafe flag, plant values)")
    p.set_defaults(func=main)


def build_plant_and_run(scenario_path: str, overrides: list[str] = ()):
    """(plant, RunParts) for the scenario: the same plant `taxitest run` would drive."""
    from taxitest.scenario import load_scenario
    from taxitest.scenario.build import build_parts, build_plant

    parts = build_parts(load_scenario(scenario_path, overrides))
    return build_plant(parts), parts


def main(args) -> int:
    from taxitest.mavlink import link
    from taxitest.mavlink.channels import ChannelMap
    from taxitest.mavlink.hil_server import HilServer
    from taxitest.mavlink.signing import SigningGuard, read_key

    if not args.timeout > 0:
        raise InputError(f"--timeout {args.timeout}: expected a positive number of seconds")
    if not args.wait > 0:
        raise InputError(f"--wait {args.wait}: expected a positive number of seconds")
    if not 1 <= args.sysid <= 255:
        raise InputError(f"--sysid {args.sysid}: expected 1..255")
    link.check_loopback(args.link, args.allow_remote)
    signing = SigningGuard(read_key(args.signing_key)) if args.signing_key else None
    plant, parts = build_plant_and_run(args.scenario, args.overrides)
    try:
        conn = link.open_link(args.link, args.sysid, 1)
    except InputError:
        _close(plant)
        raise
    server = HilServer(
        plant, conn, frame=parts.info.frame, elevation_m=parts.info.elevation_m, start=parts.start,
        channels=ChannelMap(parts.aircraft.model, plant.dt, args.mode), duration=parts.duration,
        lockstep=args.lockstep, timeout=args.timeout, wait_first=args.wait, signing=signing,
    )
    print(f"taxitest serve: {parts.scenario.name} on {args.link} ({'lockstep' if args.lockstep else 'free run'}, "
          f"{args.mode}); waiting for commands", file=sys.stderr, flush=True)
    try:
        result = server.run()
    finally:
        conn.close()
        _close(plant)
    c = result.counters
    print(f"taxitest serve: {result.status} after {len(result.records)} steps; commands {c.commands}, "
          f"failsafe events {c.failsafe_events}, rejected signatures {c.rejected_signature}, "
          f"malformed {c.malformed}, stale {c.stale}", file=sys.stderr)
    if args.log is not None:
        write_log(args.log, result.records)
    return EXIT_OK if result.status == "finished" else EXIT_RUN_FAILED


def _close(plant) -> None:
    close = getattr(plant, "close", None)
    if close is not None:
        close()


ACTUATOR_COLUMNS = ("throttle", "brake_left", "brake_right", "steering")


def write_log(path: Path, records) -> None:
    """One CSV row per plant step: t, x, the command held, the failsafe flag (1 = link lost), the actuator
    positions held (empty for force/torque commands) and the plant's own values as raw_<name>."""
    raw_names = sorted(records[0].raw) if records else []
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", "px", "py", "vx", "vy", "theta", "omega", "u_F", "u_tau", "failsafe",
                        *(f"cmd_{n}" for n in ACTUATOR_COLUMNS), *(f"raw_{n}" for n in raw_names)])
            for r in records:
                a = r.actuators
                positions = [f"{getattr(a, n):.6g}" for n in ACTUATOR_COLUMNS] if a is not None else [""] * 4
                w.writerow([f"{r.t:.6f}", *(f"{v:.6f}" for v in r.x[:6]), f"{r.u[0]:.6f}", f"{r.u[1]:.6f}",
                            int(r.failsafe), *positions,
                            *(f"{float(r.raw.get(n, float('nan'))):.9g}" for n in raw_names)])
    except OSError as exc:
        raise InputError(f"--log {path}: cannot write the file ({exc.strerror})") from None
