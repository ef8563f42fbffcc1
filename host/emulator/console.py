"""The control console of `rig emulator`: harness commands typed on stdin (inject a fault, clear it, status).

While `rig emulator` runs, each line typed on its stdin goes to the harness's control channel
(firmware/emulator/README.md), e.g. `inject stall a`, `inject unplug`, `hand a 3 2` (turn half-sphere
A three times by hand in 2 s, for `rig check`'s ppr check), `clear all`, `status`,
`help`; its one-line JSON reply is printed. So a user can watch `rig spin` in another terminal
meet a stalled motor or a pulled cable without a test harness. `quit` ends `rig emulator` as
Ctrl-C does. A stdin that is closed or at its end (a script, `< /dev/null`) is simply no
longer read: the emulator keeps running until Ctrl-C or SIGTERM.
"""

import json
import sys
import time

from spinrig.host.base.errors import EmulatorError
from spinrig.host.base.lines import END, InputReader

QUIT_WORDS = ("quit", "exit")
HINT = (
    "type emulator commands here: help, inject stall a, inject encoder b, inject unplug, hand a 3 2, clear all, status"
)


def _show(text, err=False):
    stream = sys.stderr if err else sys.stdout
    stream.write(text + "\n")
    stream.flush()


class ControlConsole:
    """Lines from `stream` (stdin) to the running `emu`, replies on stdout (errors on stderr)."""

    def __init__(self, emu, stream, as_json=False):
        self.emu, self.as_json = emu, as_json
        fd = _fileno(stream)
        self.input = InputReader(fd) if fd is not None else None

    def poll(self, timeout_s):
        """Handle the lines typed within `timeout_s`; False once the user typed quit."""
        if self.input is None:
            time.sleep(timeout_s)
            return True
        line = self.input.read_line(timeout_s)
        while isinstance(line, str):
            line = line.strip()
            if line.lower() in QUIT_WORDS:
                return False
            if line:
                self.run(line)
            line = self.input.read_line(0)
        if line is END:  # end of input: stop reading, keep the emulator
            self.input = None
        return True

    def run(self, line):
        try:
            reply = self.emu.command(line)
        except EmulatorError as exc:
            _show(f"emulator: {' '.join(str(exc).split())}", err=True)
            return
        if reply.get("pty") and reply["pty"] != self.emu.info.get("pty"):
            self.emu.info["pty"] = reply["pty"]  # `clear unplug`: the cable is back on a new pty
            _show(f"the rig is now on {reply['pty']}", err=True)
        if not self.as_json and reply.get("cmd") == "help":
            _show("\n".join(reply.get("commands", [])))
        else:
            _show(json.dumps(reply, separators=(",", ":")))


def _fileno(stream):
    try:
        return stream.fileno()
    except (AttributeError, OSError, ValueError):
        return None
