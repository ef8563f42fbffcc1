"""The control console of `rig emulator`: harness commands typed on stdin (inject a fault, clear it, status).

While `rig emulator` runs, each line typed on its stdin goes to the harness's control channel
(firmware/emulator/README.md), e.g. `inject stall a`, `inject unplug`, `clear all`, `status`,
`help`; its one-line JSON reply is printed. So a user can watch `rig spin` in another terminal
meet a stalled motor or a pulled cable without a test harness. `quit` ends `rig emulator` as
Ctrl-C does. A stdin that is closed or at its end (a script, `< /dev/null`) is simply no
longer read: the emulator keeps running until Ctrl-C or SIGTERM.
"""

import json
import os
import select

import click

from spinrig.host.emulator.harness import EmulatorError

QUIT_WORDS = ("quit", "exit")
HINT = "type emulator commands here: help, inject stall a, inject encoder b, inject unplug, clear all, status"


class ControlConsole:
    """Lines from `stream` (stdin) to the running `emu`, replies on stdout (errors on stderr)."""

    def __init__(self, emu, stream, as_json=False):
        self.emu, self.as_json = emu, as_json
        self.fd = _fileno(stream)
        self._partial = b""

    def poll(self, timeout_s):
        """Handle the lines typed within `timeout_s`; False once the user typed quit."""
        if self.fd is None:
            select.select([], [], [], timeout_s)
            return True
        ready, _, _ = select.select([self.fd], [], [], timeout_s)
        if not ready:
            return True
        chunk = os.read(self.fd, 4096)
        if not chunk:  # end of input: stop reading, keep the emulator
            self.fd = None
            return True
        *lines, self._partial = (self._partial + chunk).split(b"\n")
        for raw in lines:
            line = raw.decode("utf-8", "replace").strip()
            if line.lower() in QUIT_WORDS:
                return False
            if line:
                self.run(line)
        return True

    def run(self, line):
        try:
            reply = self.emu.command(line)
        except EmulatorError as exc:
            click.echo(f"emulator: {' '.join(str(exc).split())}", err=True)
            return
        if reply.get("pty") and reply["pty"] != self.emu.info.get("pty"):
            self.emu.info["pty"] = reply["pty"]  # `clear unplug`: the cable is back on a new pty
            click.echo(f"the rig is now on {reply['pty']}", err=True)
        if not self.as_json and reply.get("cmd") == "help":
            click.echo("\n".join(reply.get("commands", [])))
        else:
            click.echo(json.dumps(reply, separators=(",", ":")))


def _fileno(stream):
    try:
        return stream.fileno()
    except (AttributeError, OSError, ValueError):
        return None
