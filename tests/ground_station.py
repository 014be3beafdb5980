"""MAVProxy, a real ground station, as a test peer: headless, listening on a loopback UDP port, logging what
it receives to its own mav.tlog in a private state folder."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

from prerequisites import program


class MavProxy:
    """`with MavProxy(tmp_path, port) as gcs:` ... gcs.tlog; gcs.output() after the block (its console)."""

    def __init__(self, folder: Path, port: int):
        self.state = Path(folder) / "state"
        self.state.mkdir()
        self.tlog = self.state / "mav.tlog"
        self._folder, self._port = Path(folder), port
        self._out = ""

    def __enter__(self) -> MavProxy:
        mavproxy = program("mavproxy.py")  # the test extra installs it; skips without it, fails under CI
        self.proc = subprocess.Popen(
            [str(mavproxy), f"--master=udpin:127.0.0.1:{self._port}", "--daemon", f"--state-basedir={self.state}",
             "--non-interactive"],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            env=dict(os.environ, HOME=str(self._folder)), cwd=self._folder,
        )
        return self

    def running(self) -> bool:
        return self.proc.poll() is None

    def __exit__(self, *exc) -> None:
        self.proc.terminate()
        try:
            out = self.proc.communicate(timeout=10)[0]
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out = self.proc.communicate()[0]
        self._out = out.decode(errors="replace")

    def output(self) -> str:
        """What MAVProxy printed (after the block)."""
        return self._out
