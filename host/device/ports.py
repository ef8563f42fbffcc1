"""Which serial port is the rig: an explicit port/URL, RIG_PORT, or exactly one Uno by USB VID:PID."""

import os
import sys

from serial.tools import list_ports

from spinrig.host.base.errors import BadInput

# USB VID:PID of the boards the rig is built on (pyserial's list_ports reports them).
RIG_USB_IDS = {
    (0x2341, 0x0043): "Arduino Uno",
    (0x2341, 0x0001): "Arduino Uno",
    (0x2341, 0x0243): "Arduino Uno R3",
    (0x2A03, 0x0043): "Arduino Uno (arduino.org)",
    (0x1A86, 0x7523): "CH340 serial (Uno clone)",
}

CHOOSE_HINT = (
    "choose one with --port PORT or RIG_PORT=PORT (`rig ports` lists them; `--port emu://` is the emulated rig)"
)


def board_name(port):
    """The rig board a list_ports entry looks like, or None."""
    if port.vid is None:
        return None
    return RIG_USB_IDS.get((port.vid, port.pid))


def lock_holders(path) -> list[int]:
    """Pids holding an flock on the device file `path` (Linux /proc/locks); [] where not known."""
    try:
        st = os.stat(path)
        inode = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
        with open("/proc/locks", encoding="ascii") as locks:
            rows = [line.split() for line in locks]
    except (OSError, AttributeError, ValueError):  # not Linux, not a file, no /proc
        return []
    # "1: FLOCK  ADVISORY  WRITE 1234 00:05:87 0 EOF": pid, then device:inode of the file
    return sorted({int(row[4]) for row in rows if len(row) > 5 and row[1] == "FLOCK" and row[5] == inode})


def all_ports():
    """Every serial port the OS reports, sorted by device name."""
    return sorted(list_ports.comports(), key=lambda p: p.device)


def candidates(ports=None):
    """The ports that look like a rig (known VID:PID)."""
    return [p for p in (all_ports() if ports is None else ports) if board_name(p)]


def describe_port(port):
    """`/dev/ttyACM0 (Arduino Uno 2341:0043)` — enough to tell two ports apart."""
    if port.vid is None:
        return f"{port.device} ({port.description})" if port.description not in (None, "n/a") else port.device
    ids = f"{port.vid:04X}:{port.pid:04X}"
    serial_number = f" SN {port.serial_number}" if port.serial_number else ""
    return f"{port.device} ({board_name(port) or port.description} {ids}{serial_number})"


def autodetect():
    """The one port that looks like a rig; BadInput (exit 2) listing what was found otherwise."""
    ports = all_ports()
    found = candidates(ports)
    if len(found) == 1:
        return found[0].device
    if not found:
        others = ", ".join(describe_port(p) for p in ports) or "no serial ports at all"
        raise BadInput(
            f"no rig found (looked for Uno/CH340 USB ids; found: {others}): plug the Uno in, or {CHOOSE_HINT}"
        )
    listed = ", ".join(describe_port(p) for p in found)
    raise BadInput(f"{len(found)} possible rigs found: {listed}: {CHOOSE_HINT}")


def resolve(port=None):
    """The port to open: `port` as given (device path or pyserial URL), else the autodetected one."""
    return port if port else autodetect()


def main(argv=None):
    """`python -m spinrig.host.device.ports --uno-port`: print the single Uno's device (used by `make flash`)."""
    args = sys.argv[1:] if argv is None else argv
    if args != ["--uno-port"]:
        print("usage: python -m spinrig.host.device.ports --uno-port", file=sys.stderr)
        return 2
    try:
        print(autodetect())
    except BadInput as exc:
        print(f"ports: {exc}", file=sys.stderr)
        return 2  # a usage error, as `rig` exits for the same choice
    return 0


if __name__ == "__main__":
    sys.exit(main())
