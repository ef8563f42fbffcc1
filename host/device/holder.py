"""Who holds a port: a lock file naming the `rig` process, and its loopback line for the E-stop.

A `rig` that holds the rig's port writes `<runtime dir>/spinrig-<user>/<port>.holder` (JSON:
pid, port, a loopback TCP port and a random token, readable by the user only) and listens on
127.0.0.1 there. `rig stop --emergency` from another terminal, which may not be able to open
the port (or must not share it), connects, sends the token and the holder sends the E-stop byte
at once from its listening thread, whatever its main thread is doing. A loopback socket works
on every OS (no POSIX-only signal); a lock file left by a killed holder names nobody who answers.

The file also carries what the holder must put back in the rig's running config when it ends
(`rig tune` raises the telemetry rate): a holder killed -9 cannot, so the next `rig` on that
port finds the note in the file it takes over and restores the value. That note is kept for a
network port too (socket://, rfc2217://: the board behind it is not reset when it is opened
again), whose file is named after the URL; only emu:// has none (each opening starts a new
emulated rig from its EEPROM).
"""

import getpass
import hashlib
import json
import os
import secrets
import socket
import tempfile
import threading
from pathlib import Path

REQUEST = b"ESTOP "
ANSWER_SENT = b"SENT\n"
CONNECT_TIMEOUT_S = 0.5


def holders_dir() -> Path:
    base = os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir()
    try:
        user = getpass.getuser()
    except Exception:  # no user name (a container without passwd entry)
        user = "user"
    return Path(base) / f"spinrig-{user}"


def holder_file(device: str) -> Path:
    """The lock file of one port: named after the port's real path (a symlink names the same),
    or after the URL itself (a URL is no path: the folder it is given in changes nothing)."""
    real = device if "://" in device else os.path.realpath(device)
    stem = "".join(c if c.isalnum() else "_" for c in real).strip("_")[-40:]
    digest = hashlib.sha1(real.encode()).hexdigest()[:8]
    return holders_dir() / f"{stem}-{digest}.holder"


def shareable(url: str) -> bool:
    """A port another process could open: a device path, not a URL (emu:// owns its own rig)."""
    return "://" not in url


def keeps_running_config(url: str) -> bool:
    """Whether the rig behind `url` may keep its running config until the next `rig` opens it:
    every port but emu://, whose opening starts a new emulated rig (reset, config from EEPROM),
    and pyserial's loop:// (no rig behind it)."""
    return not url.lower().startswith(("emu://", "loop://"))


class PortHolder:
    """This process holds `device`: the lock file and the listener that E-stops on request."""

    def __init__(self, device: str, estop):
        self.path = holder_file(device)
        self.device = device
        self._estop = estop
        self._token = secrets.token_hex(16)
        self._server = None
        self._thread = None
        self.restore = {}  # running-config values to put back when this process lets go
        self.inherited = {}  # those a holder that died left behind: the connection restores them

    def start(self) -> "PortHolder":
        found = holder_of(self.device)
        if found is not None and not _answers(found[1]):
            self.inherited = dict(found[1].get("restore") or {})
        self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._server.bind(("127.0.0.1", 0))
        self._server.listen(4)
        self._write()
        self._thread = threading.Thread(target=self._serve, daemon=True, name="rig-estop-listener")
        self._thread.start()
        return self

    def _write(self):
        record = {
            "pid": os.getpid(),
            "device": self.device,
            "port": self._server.getsockname()[1],
            "token": self._token,
            "restore": {**self.inherited, **self.restore},
        }
        self.path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        temporary = self.path.with_name(f"{self.path.name}.{os.getpid()}.tmp")
        descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(descriptor, "w") as handle:
            json.dump(record, handle)
        os.replace(temporary, self.path)

    def must_restore(self, key, value):
        """Note a running-config value to put back (kept in the file until forget_restore)."""
        self.restore[key] = value
        self._write()

    def forget_restore(self, *keys):
        """The values were put back (or the inherited ones restored): drop their notes."""
        for key in keys:
            self.restore.pop(key, None)
            self.inherited.pop(key, None)
        self._write()

    def _serve(self):
        while True:
            try:
                connection, _ = self._server.accept()
            except OSError:  # closed: this process let go of the port
                return
            with connection:
                try:
                    connection.settimeout(1.0)
                    request = connection.recv(64)
                    if request.strip() == REQUEST + self._token.encode():
                        self._estop()
                        connection.sendall(ANSWER_SENT)
                except Exception:
                    pass  # a bad or broken request changes nothing

    def stop(self):
        if self._server is not None:
            self._server.close()
            self._server = None
        try:
            if json.loads(self.path.read_text()).get("pid") == os.getpid():
                self.path.unlink()
        except (OSError, ValueError):
            pass


def _answers(record) -> bool:
    """Whether the holder a record names still listens (portable: no signal to a pid)."""
    try:
        with socket.create_connection(("127.0.0.1", int(record["port"])), timeout=CONNECT_TIMEOUT_S):
            return True
    except (OSError, ValueError, KeyError, TypeError):
        return False


def holder_of(device: str):
    """(pid, record) of the process the lock file names for `device`, or None."""
    try:
        record = json.loads(holder_file(device).read_text())
        return int(record["pid"]), record
    except (OSError, ValueError, KeyError, TypeError):
        return None


def ask_holder_to_estop(device: str):
    """The pid of the holder that sent the E-stop byte at our request, or None (no holder answered)."""
    found = holder_of(device)
    if found is None:
        return None
    pid, record = found
    if pid == os.getpid():
        return None
    try:
        with socket.create_connection(("127.0.0.1", int(record["port"])), timeout=CONNECT_TIMEOUT_S) as line:
            line.sendall(REQUEST + str(record["token"]).encode() + b"\n")
            answer = line.recv(16)
    except (OSError, ValueError, KeyError):
        return None  # a holder killed -9 left its file: nobody listens
    return pid if answer == ANSWER_SENT else None
