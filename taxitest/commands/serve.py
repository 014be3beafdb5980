"""`taxitest serve SCENARIO.toml`: run the scenario's plant as a MAVLink simulator (HIL style).

An external controller or autopilot connects over --link (default tcpin:127.0.0.1:4560, the
PX4 simulator port) and drives the plant with HIL_ACTUATOR_CONTROLS (channel maps in
taxitest/mavlink/channels.py) or MANUAL_CONTROL. `taxitest hil-client SCENARIO.toml` is such a
client running the scenario's own controller; give both the same --set overrides. With --mode
actuators the JSBSim plant takes throttle, brakes and steering as sent (bypassing its force/torque
adapter); the unicycle plant takes their force/torque equivalent. Several clients may connect; the
newest to send a command is the controller (taxitest/mavlink/hil_server.py).
--log is opened before the link and written one whole row per plant step as the run goes, so
Ctrl-C (exit 1, status "interrupted") or a kill keeps every step served so far.
"""

from __future__ import annotations

import csv
import errno
import sys
from contextlib import ExitStack
from pathlib import Path

from taxitest.errors import EXIT_OK, EXIT_RUN_FAILED, InputError

TIMEOUT_RANGE_S = (0.01, 10.0)  # the link-loss failsafe: finite, and no longer than a taxiing aircraft may run blind
WAIT_MAX_S = 3600.0  # [s] the longest wait for a first command
ACTUATOR_COLUMNS = ("throttle", "brake_left", "brake_right", "steering")


def add_parser(sub):
    p = sub.add_parser("serve", help="serve a scenario's plant over MAVLink to an external controller (HIL style)")
    p.add_argument("scenario", help="scenario file (TOML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value, e.g. --set duration=20 (repeatable; give the client the same)")
    p.add_argument("--link", default="tcpin:127.0.0.1:4560", help="pymavlink URL to serve on (default %(default)s)")
    p.add_argument("--allow-remote", action="store_true",
                   help="allow a link beyond this machine (a bind other than 127.x.x.x, a remote target, multicast)")
    p.add_argument("--lockstep", action="store_true", help="step the plant once per HIL_ACTUATOR_CONTROLS")
    p.add_argument("--mode", choices=("force_torque", "actuators"), default="force_torque",
                   help="HIL_ACTUATOR_CONTROLS channel map (default %(default)s)")
    p.add_argument("--timeout", type=float, default=0.5, metavar="S",
                   help=f"link-loss timeout [s of wall time], {TIMEOUT_RANGE_S[0]:g}..{TIMEOUT_RANGE_S[1]:g}: "
                        "then idle thrust and full brakes (default 0.5)")
    p.add_argument("--wait", type=float, default=60.0, metavar="S",
                   help=f"how long to wait for the first command [s], at most {WAIT_MAX_S:g} (default 60)")
    p.add_argument("--signing-key", metavar="FILE", type=Path, help="MAVLink 2 signing key (32 bytes or 64 hex)")
    p.add_argument("--sysid", type=int, default=1, help="the simulator's MAVLink system id (default 1)")
    p.add_argument("--log", metavar="FILE", type=Path,
                   help="write the served steps as CSV as they happen (state, command, failsafe flag, plant values)")
    p.set_defaults(func=main)


def build_plant_and_run(scenario_path: str, overrides: list[str] = ()):
    """(plant, RunParts) for the scenario: the same plant `taxitest run` would drive."""
    from taxitest.scenario import load_scenario
    from taxitest.scenario.build import build_parts, build_plant
    from taxitest.traffic.schema import without_traffic

    scenario = without_traffic(load_scenario(scenario_path, overrides), "serve")
    refuse_sensors(scenario)
    parts = build_parts(scenario)
    return build_plant(parts), parts


def refuse_sensors(scenario) -> None:
    """The server sends the plant's true state (and the client steers on it): a [sensors] table other than
    "perfect" would silently not apply over HIL, so it is refused."""
    if not scenario.sensors.perfect:
        raise InputError(
            f"{scenario.where('sensors.type')}: key sensors.type: serve sends the plant's true state (HIL_STATE_"
            f"QUATERNION, HIL_GPS without noise), so [sensors] {scenario.sensors.kind!r} would not apply over HIL; "
            'expected type = "perfect" (`taxitest run` models the sensors and the estimator)'
        )


def check_args(args) -> None:
    """The numbers of the command line, before anything is opened."""
    low, high = TIMEOUT_RANGE_S
    if not low <= args.timeout <= high:  # NaN fails too
        raise InputError(f"--timeout {args.timeout:g}: expected {low:g}..{high:g} s (the link-loss failsafe)")
    if not 0 < args.wait <= WAIT_MAX_S:
        raise InputError(f"--wait {args.wait:g}: expected a number of seconds in (0, {WAIT_MAX_S:g}]")
    if not 1 <= args.sysid <= 255:
        raise InputError(f"--sysid {args.sysid}: expected 1..255")


def main(args) -> int:
    from taxitest.mavlink.channels import ChannelMap
    from taxitest.mavlink.hil_server import HilServer
    from taxitest.mavlink.peers import open_peer_link
    from taxitest.mavlink.signing import SigningGuard, read_key
    from taxitest.mavlink.urls import check_link

    check_args(args)
    check_link(args.link, args.allow_remote)
    signing = SigningGuard(read_key(args.signing_key)) if args.signing_key else None
    with ExitStack() as stack:
        plant, parts = build_plant_and_run(args.scenario, args.overrides)
        stack.callback(plant.close)
        log = stack.enter_context(ServedLog(args.log)) if args.log is not None else None
        peer_link = open_peer_link(args.link, args.sysid, 1, signing=signing, allow_remote=args.allow_remote)
        stack.callback(peer_link.close)
        server = HilServer(
            plant, peer_link, frame=parts.info.frame, elevation_m=parts.info.elevation_m, start=parts.start,
            channels=ChannelMap(parts.aircraft.model, plant.dt, args.mode), duration=parts.duration,
            lockstep=args.lockstep, timeout=args.timeout, wait_first=args.wait,
            on_record=log.write if log is not None else None,
        )
        print(f"taxitest serve: {parts.scenario.name} on {args.link} ({'lockstep' if args.lockstep else 'free run'}, "
              f"{args.mode}); waiting for commands", file=sys.stderr, flush=True)
        result = server.run()
    c = result.counters
    print(f"taxitest serve: {result.status} after {len(result.records)} steps; commands {c.commands}, "
          f"failsafe events {c.failsafe_events}, invalid {c.invalid}, rejected signatures {c.rejected_signature}, "
          f"malformed {c.malformed}, stale {c.stale}, superseded {c.superseded}, takeovers {c.takeovers}, "
          f"peers dropped {c.peers_dropped}" + (f"; log {args.log}" if args.log is not None else ""),
          file=sys.stderr)
    return EXIT_OK if result.status == "finished" else EXIT_RUN_FAILED


class ServedLog:
    """One CSV row per plant step, written as it happens: t, x, the command held, the failsafe flag
    (1 = link lost or a bad command), the actuator positions held (empty for force/torque commands)
    and the plant's own values as raw_<name> (their names from the first step). The file is opened
    (and so checked) at once; rows go out whole, line by line."""

    def __init__(self, path: Path):
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "w", newline="", buffering=1)
        except OSError as exc:
            raise InputError(f"--log {path}: cannot write the file ({exc.strerror})") from None
        self._csv = csv.writer(self._file)
        self._raw_names: list[str] | None = None
        self._failed = False

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def write(self, record) -> None:
        """One row; an OSError (a full disk) names the file, and the log takes no more rows."""
        if self._raw_names is None:
            self._header(sorted(record.raw))
        a = record.actuators
        positions = [f"{getattr(a, n):.6g}" for n in ACTUATOR_COLUMNS] if a is not None else [""] * 4
        self._row([f"{record.t:.6f}", *(f"{v:.6f}" for v in record.x[:6]), f"{record.u[0]:.6f}",
                   f"{record.u[1]:.6f}", int(record.failsafe), *positions,
                   *(f"{float(record.raw.get(n, float('nan'))):.9g}" for n in self._raw_names)])

    def close(self) -> None:
        if self._file.closed:
            return
        try:
            if self._raw_names is None and not self._failed:
                self._header([])
        except OSError:
            pass  # said by the run's status already, or nothing was served
        finally:
            try:
                self._file.close()
            except OSError:
                pass

    def _row(self, values: list) -> None:
        if self._failed:
            raise OSError(errno.EIO, "an earlier write failed", str(self.path))
        try:
            self._csv.writerow(values)
        except OSError as exc:
            self._failed = True
            raise OSError(exc.errno, exc.strerror, str(self.path)) from None

    def _header(self, raw_names: list[str]) -> None:
        self._raw_names = raw_names
        self._row(["t", "px", "py", "vx", "vy", "theta", "omega", "u_F", "u_tau", "failsafe",
                   *(f"cmd_{n}" for n in ACTUATOR_COLUMNS), *(f"raw_{n}" for n in raw_names)])
