"""MAVLink at the edges: telemetry to ground stations, tlog recording, and a HIL-style plant link.

Entry points for the rest of the package:
  make_sinks(urls, tlog_path, ...) -> list[Sink]     stream a run and/or record it (telemetry.py)
  add_stream_arguments(parser), streams_from_args(args) -> (sinks, pacer)   CLI wiring (cli_options.py)
  Pacer(factor).wait_until(t_sim)                     real-time pacing (pacing.py)
  HilServer / HilClient                               plant and controller over MAVLink (hil_server.py, hil_client.py)
  open_peer_link(url, ...)                            the server's link to several peers (peers.py)
  check_link(url, allow_remote)                       link strings: the allow-list and loopback guard (urls.py)
pymavlink is imported lazily (link.py), and so are these names (on first use), so importing the package, or
only its cli_options as every `taxitest run` does, costs next to nothing.
"""

import importlib

_HOMES = {  # name -> the module that defines it
    "DEFAULT_RATES": "telemetry",
    "Pacer": "pacing",
    "add_stream_arguments": "cli_options",
    "make_sinks": "telemetry",
    "pacer_from_args": "cli_options",
    "sinks_from_args": "cli_options",
    "streams_from_args": "cli_options",
}


def __getattr__(name: str):
    if name not in _HOMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_HOMES[name]}"), name)


__all__ = [
    "DEFAULT_RATES",
    "Pacer",
    "add_stream_arguments",
    "make_sinks",
    "pacer_from_args",
    "sinks_from_args",
    "streams_from_args",
]
