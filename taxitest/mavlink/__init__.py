"""MAVLink at the edges: telemetry to ground stations, tlog recording, and a HIL-style plant link.

Entry points for the rest of the package:
  make_sinks(urls, tlog_path, ...) -> list[Sink]     stream a run and/or record it (telemetry.py)
  add_stream_arguments(parser), streams_from_args(args) -> (sinks, pacer)   CLI wiring (cli_options.py)
  Pacer(factor).wait_until(t_sim)                     real-time pacing (pacing.py)
  HilServer / HilClient                               plant and controller over MAVLink (hil_server.py, hil_client.py)
  open_peer_link(url, ...)                            the server's link to several peers (peers.py)
  check_link(url, allow_remote)                       link strings: the allow-list and loopback guard (urls.py)
pymavlink is imported lazily (link.py), so importing this package costs nothing.
"""

from taxitest.mavlink.cli_options import add_stream_arguments, pacer_from_args, sinks_from_args, streams_from_args
from taxitest.mavlink.pacing import Pacer
from taxitest.mavlink.telemetry import DEFAULT_RATES, make_sinks

__all__ = [
    "DEFAULT_RATES",
    "Pacer",
    "add_stream_arguments",
    "make_sinks",
    "pacer_from_args",
    "sinks_from_args",
    "streams_from_args",
]
