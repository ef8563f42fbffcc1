"""`rig ports`, `rig status`, `rig stop`, `rig clear`: find the rig, look at it, make it safe."""

import click

import spinrig.host.device.ports as portlib
from spinrig.host.cli.main import json_option, pass_options
from spinrig.host.cli.output import emit_json, table


@click.command()
@json_option
@pass_options
def ports(options):
    """Serial ports, the likely rigs marked with *.

    \b
    Examples:
      rig ports
      rig --json ports
    """
    found = portlib.all_ports()
    rows = [
        {
            "device": p.device,
            "description": p.description,
            "hwid": p.hwid,
            "vid": p.vid,
            "pid": p.pid,
            "serial_number": p.serial_number,
            "rig": portlib.board_name(p),
        }
        for p in found
    ]
    if options.json:
        emit_json(rows)
        return
    if not rows:
        click.echo("no serial ports found: plug in the Uno, or use the emulated rig with --port emu://")
        return
    click.echo(
        table(
            [["*" if r["rig"] else "", r["device"], r["rig"] or r["description"], r["hwid"]] for r in rows],
            ["", "device", "what", "hardware id"],
            align=["<", "<", "<", "<"],
        )
    )
    likely = [r for r in rows if r["rig"]]
    if len(likely) == 1:
        click.echo(f"\n* {likely[0]['device']} is used when no --port is given")
    elif len(likely) > 1:
        click.echo("\nseveral possible rigs: choose one with --port or RIG_PORT")
    else:
        click.echo("\nno Uno/CH340 found by USB id: give --port, or try --port emu://")


def _hello_dict(hello):
    return {
        "protocol": hello.protocol_text,
        "schema_hash": hello.schema_hash,
        "firmware": hello.firmware_text,
        "caps": list(hello.caps),
        "motors": hello.motors,
        "boot_count": hello.boot_count,
        "reset_cause": list(hello.reset_cause),
        "config_status": hello.config_status,
    }


UNKNOWN_RESET = "unknown (the bootloader hides it)"  # MCUSR cleared, nothing handed over


def _describe_rig(url, hello):
    fitted = ", ".join(
        ["encoders" if hello.encoders else "no encoders (open loop)", "valve" if hello.valve else "manual valve"]
    )
    return (
        f"rig on {url}: firmware {hello.firmware_text}, protocol {hello.protocol_text} "
        f"(schema 0x{hello.schema_hash:04X}), {hello.motors} motors, {fitted}\n"
        f"boot #{hello.boot_count}, last reset: {', '.join(hello.reset_cause) or UNKNOWN_RESET}, "
        f"config {_config_status(hello.config_status)}"
    )


def _config_status(name):
    from spinrig.protocol import CONFIG_STATUS

    entry = CONFIG_STATUS.by_name.get(name)
    return name if entry is None or name == "OK" else f"{name} ({entry.doc.rstrip('.')})"


@click.command()
@json_option
@pass_options
def status(options):
    """Who the rig is (HELLO), its state, speeds, faults and link counters.

    Exits 5 when a fault or the emergency stop is latched (after showing everything). Without
    encoders (OPEN_LOOP) the speeds are feed-forward estimates, and it says so (--json:
    "open_loop": true).

    \b
    Examples:
      rig status
      rig --port emu:// status
      rig --json status | jq .state
    """
    from spinrig.host.device.spinning import latched_problem, status_dict

    with options.connect() as rig:
        now = rig.status()
        counters = rig.counters()
        hello, url = rig.hello, rig.url
    if options.json:
        emit_json({"port": url, "hello": _hello_dict(hello), **status_dict(now), "counters": counters})
    else:
        click.echo(_describe_rig(url, hello))
        flags = f" ({', '.join(now.flags)})" if now.flags else ""
        click.echo(f"state    {now.state}{flags}")
        click.echo(f"target   {now.target_hz:+7.3f} Hz")
        for name, hz, duty in zip("AB", now.measured_hz, now.duty_pm):
            click.echo(f"motor {name}  {hz:+7.3f} Hz   duty {duty:+5d} ‰")
        if now.open_loop:
            click.echo("speeds   feed-forward estimates, unverified (no encoders: open loop)")
        click.echo(f"faults   {', '.join(now.faults) or 'none'}")
        click.echo("counters " + "  ".join(f"{k} {v}" for k, v in counters.items()))
    problem = latched_problem(now)
    if problem:
        raise problem


ESTOP_CONFIRM_S = 1.0


@click.command()
@click.option(
    "--emergency", is_flag=True, help="Emergency stop: motors off at once (no slew limit), latched until `rig clear`."
)
@json_option
@pass_options
def stop(options, emergency):
    """Stop both motors (through the slew limit) and disarm.

    With --emergency the firmware's E-stop byte cuts both motors at once and latches ESTOP:
    nothing moves again until `rig clear`. (In the `rig spin` console the key e does the same.)
    The byte goes out before any handshake; when another `rig` holds the port, that process
    is asked to send it at once (its lock file names it) and the port is left to it.

    \b
    Examples:
      rig stop
      rig stop --emergency
    """
    if emergency:
        _emergency(options)
        return
    with options.connect() as rig:
        state = rig.stop()
    if options.json:
        emit_json({"state": state})
    else:
        click.echo(f"motors stopped: {state}")


def _emergency(options):
    """The E-stop through the process holding the port if there is one, else on the port itself."""
    import time

    from spinrig.host.device.holder import ask_holder_to_estop, shareable

    url = portlib.resolve(options.port)
    asked = time.monotonic()
    holder = ask_holder_to_estop(url) if shareable(url) else None
    if holder is not None:
        relay_ms = round((time.monotonic() - asked) * 1000, 1)  # until the holder said it sent the byte
        if options.json:
            emit_json({"state": "ESTOP", "sent_by_pid": holder, "relay_ms": relay_ms})
        else:
            click.echo(f"emergency stop sent by pid {holder}, which holds {url}: `rig clear` releases it")
        return
    from spinrig.host.device.connection import PortInUse, send_estop_unlocked

    try:
        with options.connect(estop_first=True) as rig:
            state = _emergency_stop(rig)
    except PortInUse as exc:
        if not shareable(url):
            raise
        _estop_past_the_lock(url, options, exc, send_estop_unlocked)
    if options.json:
        emit_json({"state": state, "sent_by_pid": None, "relay_ms": None})
    else:
        click.echo("emergency stop latched: motors off; `rig clear` releases it")


def _estop_past_the_lock(url, options, in_use, send_estop_unlocked):
    """The port is held by a process that did not answer the E-stop request (hung, or not a
    `rig`): the byte goes out past its advisory lock, unconfirmed (exit 4 says so)."""
    from spinrig.host.base.errors import Unreachable

    send_estop_unlocked(url, options.baud)
    by = f"pid {', '.join(map(str, in_use.pids))}" if in_use.pids else "another program"
    raise Unreachable(
        f"sent the emergency stop byte on {url} past the lock of {by}, which did not answer: the latch "
        "cannot be confirmed; check that the motors stopped, else switch off the motor supply"
    )


def _emergency_stop(rig):
    """Send the E-stop byte and confirm the latch (Unreachable if the rig does not report ESTOP)."""
    import time

    from spinrig.host.base.errors import Unreachable

    rig.estop()
    deadline = time.monotonic() + ESTOP_CONFIRM_S
    while (state := rig.status().state) != "ESTOP":
        if time.monotonic() > deadline:
            raise Unreachable(f"sent the emergency stop but the rig reports {state}: switch off the motor supply")
        time.sleep(0.02)
    return state


@click.command()
@json_option
@pass_options
def clear(options):
    """Clear a latched fault or emergency stop, saying which (the motors stay off).

    \b
    Examples:
      rig clear
    """
    from spinrig.host.device.spinning import describe_faults

    with options.connect() as rig:
        cleared = rig.clear()
        now = rig.status()  # CLEAR's `was` says only whether something was latched
    if options.json:
        emit_json({"was": cleared.was, "faults": list(cleared.faults), "state": now.state})
    elif cleared.was == "FAULT":
        click.echo(f"cleared FAULT: {describe_faults(cleared.faults) or 'no fault bits'}; the rig is {now.state}")
    elif cleared.was == "ESTOP":
        click.echo(f"cleared the emergency stop; the rig is {now.state}")
    else:
        a, b = now.measured_hz
        moving = f", motors at A {a:+.2f} Hz, B {b:+.2f} Hz" if now.state not in ("IDLE", "BOOT") else ""
        click.echo(f"nothing was latched: the rig is {now.state}{moving}")
