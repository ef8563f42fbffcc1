"""`rig monitor`: live telemetry and events as text, JSON lines, raw frames, and optionally a CSV log."""

import contextlib
import csv
import json
import queue
import time

import click

import spinrig.host.base.errors as errors
from spinrig.host.base.units import mhz_to_hz, ms_to_s
from spinrig.host.cli.main import json_option, pass_options
from spinrig.host.cli.params import OutputFile, Seconds
from spinrig.host.cli.view import live_view, view_option
from spinrig.protocol import CONFIG

TEL_MS = CONFIG["tel_ms"]  # --rate takes its non-zero periods (0 = off is not a rate)

CSV_COLUMNS = ("t_s", "state", "target_hz", "meas_a_hz", "meas_b_hz", "duty_a_pm", "duty_b_pm", "flags", "faults")


def tel_row(t_s, status):
    return {
        "t_s": round(t_s, 3),
        "state": status.state,
        "target_hz": status.target_hz,
        "meas_a_hz": status.measured_hz[0],
        "meas_b_hz": status.measured_hz[1],
        "duty_a_pm": status.duty_pm[0],
        "duty_b_pm": status.duty_pm[1],
        "flags": "|".join(status.flags),
        "faults": "|".join(status.faults),
    }


def event_text(message):
    """One readable line per event (TEL lines are aligned for watching speeds settle)."""
    from spinrig.host.device.replies import Status
    from spinrig.protocol import fault_names, reason_name, state_name

    f = message.fields
    if message.name == "TEL":
        s = Status.from_fields(f)
        faults = f"  faults {','.join(s.faults)}" if s.faults else ""
        estimated = "  open loop: estimated speeds" if s.open_loop else ""
        return (
            f"{s.state:<7} target {s.target_hz:+7.3f} Hz  A {s.measured_hz[0]:+7.3f} Hz  "
            f"B {s.measured_hz[1]:+7.3f} Hz  duty A {s.duty_pm[0]:+5d} ‰  B {s.duty_pm[1]:+5d} ‰"
            f"{faults}{estimated}"
        )
    if message.name == "STATE":
        return f"state {state_name(f['prev'])} -> {state_name(f['state'])} ({reason_name(f['reason'])})"
    if message.name == "FAULT":
        motor = {0: "motor A", 1: "motor B"}.get(f["motor"], "both motors")
        return f"FAULT {','.join(fault_names(f['fault']))} on {motor} (value {f['value']})"
    if message.name == "SHOT":
        return (
            f"SHOT #{f['shot']} target {mhz_to_hz(f['spin_mhz']):+.3f} Hz  A {mhz_to_hz(f['meas_a_mhz']):+.3f} Hz  "
            f"B {mhz_to_hz(f['meas_b_mhz']):+.3f} Hz  valve {f['valve_ms']} ms"
        )
    return f"{message.name} " + " ".join(f"{k}={v}" for k, v in f.items())


@click.command()
@click.option("--raw", is_flag=True, help="Print every frame from the device exactly as received.")
@click.option(
    "--csv",
    "csv_path",
    type=OutputFile(),
    metavar="FILE",
    help="Also log every telemetry record to FILE (CSV).",
)
@click.option(
    "--rate",
    type=Seconds(ms_to_s(TEL_MS.min_nonzero), ms_to_s(TEL_MS.max)),
    help="Ask for telemetry every S seconds (restored on exit).",
)
@click.option(
    "--duration", type=Seconds(0, 7 * 86400), default=0.0, help="Stop after S seconds (default: until Ctrl-C)."
)
@view_option
@json_option
@pass_options
def monitor(options, raw, csv_path, rate, duration, view_address):
    """Live telemetry and events until Ctrl-C (which ends it normally, exit 0).

    Text by default, one JSON object per event with --json (the wire fields, plus state_name,
    flag_names, fault_names, prev_name, reason_name where they apply), wire frames with --raw. Without
    encoders the speeds are feed-forward estimates: TEL lines say "open loop: estimated speeds"
    (--json: "open_loop": true; the CSV's flags column has OPEN_LOOP).

    \b
    Examples:
      rig monitor
      rig monitor --rate 0.05 --csv spinup.csv
      rig monitor --raw --duration 5
      rig --json monitor | jq -c 'select(.event == "STATE")'
      rig --json monitor | jq -c 'select(.state_name == "READY")'
      rig monitor --view 8080                 and the speeds in a browser
    """
    start = time.monotonic()
    raw_lines = queue.Queue() if raw else None
    listener = (lambda direction, line: direction == "<" and raw_lines.put(line)) if raw else None
    with (
        live_view(view_address, "rig monitor", predicts=False) as live,
        options.connect(frame_listener=listener, observer=live.observer) as rig,
        _csv_writer(csv_path) as log,
    ):
        restore_ms = rig.config_get("tel_ms") if rate else None
        try:
            if rate:
                rig.tel_rate(rate)
            _follow(rig, options, raw_lines, log, start, duration)
        except KeyboardInterrupt:
            pass
        finally:
            if restore_ms is not None and rig.link_alive():
                rig.tel_rate(ms_to_s(restore_ms))


def _follow(rig, options, raw_lines, log, start, duration):
    """Print (and log) events until `duration` passes; raw frames come from the port tap's queue."""
    from spinrig.host.device.replies import Status

    while not duration or time.monotonic() - start < duration:
        rig.check_link()
        message = rig.events.get(0.2)
        while raw_lines is not None and not raw_lines.empty():
            click.echo(raw_lines.get_nowait())
        if message is None:
            continue
        t_s = time.monotonic() - start
        if log is not None and message.name == "TEL":
            log.writerow(tel_row(t_s, Status.from_fields(message.fields)))
        if raw_lines is not None:
            continue
        if options.json:
            click.echo(json.dumps({"t_s": round(t_s, 3), "event": message.name, **message.fields, **_decoded(message)}))
        else:
            click.echo(f"{t_s:8.3f}  {event_text(message)}")


def _decoded(message):
    """What a JSON reader should not have to decode from numbers and bit masks: the names of
    states, reasons, flags and faults (as `rig --json status` and the CSV give them), and
    TEL's open-loop flag. The wire fields stay as they are beside them."""
    from spinrig.protocol import fault_names, reason_name, state_name

    f = message.fields
    if message.name == "TEL":
        from spinrig.host.device.replies import Status

        status = Status.from_fields(f)
        return {
            "state_name": status.state,
            "flag_names": list(status.flags),
            "fault_names": list(status.faults),
            "open_loop": status.open_loop,
        }
    if message.name == "STATE":
        return {
            "state_name": state_name(f["state"]),
            "prev_name": state_name(f["prev"]),
            "reason_name": reason_name(f["reason"]),
        }
    if message.name == "FAULT":
        return {"fault_names": fault_names(f["fault"])}
    return {}


class _csv_writer:
    """A CSV DictWriter on `path` (flushed per row, so a Ctrl-C loses nothing), or None; a write
    the disk refuses (full, a device) stops the monitor with one line."""

    def __init__(self, path):
        self.path, self.file = path, None

    def __enter__(self):
        if not self.path:
            return None
        try:
            self.file = open(self.path, "w", newline="", encoding="utf-8")
        except OSError as exc:
            raise errors.BadInput(f"cannot write {self.path}: {exc.strerror or exc}") from None
        writer = csv.DictWriter(self.file, fieldnames=CSV_COLUMNS)
        file, path = self.file, self.path

        class Flushing:
            def writerow(self, row):
                try:
                    writer.writerow(row)
                    file.flush()
                except OSError as exc:
                    raise errors.BadInput(f"cannot write {path}: {exc.strerror or exc}") from None

        flushing = Flushing()
        flushing.writerow(dict(zip(CSV_COLUMNS, CSV_COLUMNS)))  # the header, checked like any row
        return flushing

    def __exit__(self, *exc):
        if self.file is not None:
            with contextlib.suppress(OSError):  # a full disk was already reported by the row that hit it
                self.file.close()
        return False
