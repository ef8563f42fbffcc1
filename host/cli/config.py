"""`rig config list|get|set|save|reset`: the device's EEPROM config, with units and ranges from the spec."""

import difflib

import click

from spinrig.host.base.errors import BadInput
from spinrig.host.cli.main import json_option, pass_options
from spinrig.host.cli.output import emit_json, table
from spinrig.host.cli.params import SignedArgsCommand


def _keys():
    from spinrig.protocol import CONFIG

    return CONFIG


class ConfigKeyType(click.ParamType):
    """A config key by name (case-insensitive) or wire id, as listed by `rig config list`."""

    name = "KEY"

    def convert(self, value, param, ctx):
        from spinrig.protocol import CONFIG_BY_ID

        if not isinstance(value, str):
            return value
        text = value.strip().lower()
        if text.isdigit() and int(text) in CONFIG_BY_ID:
            return CONFIG_BY_ID[int(text)]
        keys = _keys()
        if text in keys:
            return keys[text]
        close = difflib.get_close_matches(text, list(keys), n=3)
        hint = f"did you mean {' or '.join(close)}?" if close else "`rig config list` shows them"
        self.fail(f"no config key {value!r}: {hint}", param, ctx)


CONFIG_KEY = ConfigKeyType()


def checked_value(key, text):
    """The integer `text` for config `key`, within its range; BadInput (exit 2) naming the range."""
    try:
        value = int(str(text).strip(), 0)
    except ValueError:
        raise BadInput(f"{key.name}: {text!r} is not an integer ({key.unit}, {key.describe_values()})") from None
    if not key.allows(value):
        which = "one of " if key.values else "" if key.min_nonzero else "within "
        raise BadInput(f"{key.name} must be {which}{key.describe_range()}, got {value}")
    return value


def describe(key, value):
    """A JSON-ready view of one key with its value."""
    return {
        "name": key.name,
        "id": key.id,
        "value": value,
        "unit": key.unit,
        "min": key.min,
        "max": key.max,
        "values": list(key.values) or None,
        "min_nonzero": key.min_nonzero or None,  # 0 or min_nonzero..max (tel_ms)
        "default": key.default,
        "doc": key.doc,
    }


def read_all(rig):
    """(ConfigKey, value) for every key the device has that this host knows, in the device's order."""
    from spinrig.protocol import CONFIG

    return [(CONFIG[name], value) for name, value in rig.config_list().items() if name in CONFIG]


@click.group()
def config():
    """Device config (EEPROM): list, get, set, save, reset.

    Values are integers in each key's unit; ranges and defaults come from the protocol spec.
    `set` and `reset` change the running config only: `save` (or their --save) makes it survive
    a reset. Note that every `--port emu://` run starts a fresh emulated rig, whose config is
    what its EEPROM holds: use --save there, or `rig emulator` and its pty for several steps.

    \b
    Examples:
      rig config list
      rig config get lease_ms
      rig config set valve_pin 8
      rig config save
      rig config reset --save
    """


@config.command("list")
@json_option
@pass_options
def config_list(options):
    """Every key with its value, unit, range and default (* = changed from the default).

    \b
    Examples:
      rig config list
      rig --json config list
    """
    with options.connect() as rig:
        values = read_all(rig)
    if options.json:
        emit_json([describe(key, value) for key, value in values])
        return
    rows = [
        [
            key.name,
            f"{value}{'*' if value != key.default else ''}",
            key.unit,
            key.describe_values(),
            key.default,
            key.doc,
        ]
        for key, value in values
    ]
    click.echo(
        table(rows, ["key", "value", "unit", "range", "default", "meaning"], align=["<", ">", "<", ">", ">", "<"])
    )


@config.command("get")
@click.argument("key", type=CONFIG_KEY)
@json_option
@pass_options
def config_get(options, key):
    """The value of one KEY (name or id).

    \b
    Examples:
      rig config get kp
      rig --json config get tol_pm
    """
    with options.connect() as rig:
        value = rig.config_get(key.name)
    if options.json:
        emit_json(describe(key, value))
    else:
        click.echo(f"{key.name} = {value} {key.unit}  (range {key.describe_values()}, default {key.default})")


save_option = click.option("--save", is_flag=True, help="Also write the config to EEPROM (as `rig config save`).")


def _waiting():
    click.echo("waiting for the motors to stop…", err=True)


def _save(rig, save):
    return rig.config_save() if save else None


@config.command("set", cls=SignedArgsCommand)  # `set KEY -1` is a value, not an option
@click.argument("key", type=CONFIG_KEY)
@click.argument("value")
@save_option
@json_option
@pass_options
def config_set(options, key, value, save):
    """Set KEY to VALUE in the running config; --save keeps it.

    The rig takes a change only at rest: right after a stop it waits until the motors have
    ramped down (up to the slew limit's time, saying so on stderr).

    \b
    Examples:
      rig config set kp 45
      rig config set enc_ppr 0 --save   open loop: no encoders fitted
      rig config set valve_pin 8 && rig config save
    """
    from spinrig.host.base.errors import NakError

    value = checked_value(key, value)
    with options.connect() as rig:
        before = rig.config_get(key.name)
        try:
            stored = rig.config_set(key.name, value, on_wait=_waiting)
        except NakError as exc:
            if exc.name not in ("OUT_OF_RANGE", "BAD_ARGUMENT"):
                raise
            # within min..max but not a value the firmware takes (e.g. valve_pin 13): its doc says which
            raise BadInput(f"the rig refused {key.name} = {value} ({exc.name}): {key.doc}") from None
        written = _save(rig, save)
    if options.json:
        emit_json({**describe(key, stored), "previous": before, "saved": save})
    elif save:
        click.echo(f"{key.name} = {stored} {key.unit} (was {before}); saved to EEPROM ({written} bytes)")
    else:
        click.echo(
            f"{key.name} = {stored} {key.unit} (was {before}); in RAM only: `rig config save` keeps it across resets"
        )


@config.command("save")
@json_option
@pass_options
def config_save(options):
    """Write the running config to EEPROM (verified by the device).

    \b
    Examples:
      rig config save
    """
    with options.connect() as rig:
        written = _save(rig, True)
    if options.json:
        emit_json({"saved": True, "bytes": written})
    else:
        click.echo(f"config saved to EEPROM ({written} bytes)")


@config.command("reset")
@save_option
@json_option
@pass_options
def config_reset(options, save):
    """Load the defaults into the running config; --save keeps them.

    As `set`, it waits for the motors to stop first (saying so on stderr).

    \b
    Examples:
      rig config reset
      rig config reset --save
    """
    with options.connect() as rig:
        count = rig.config_reset(on_wait=_waiting)
        _save(rig, save)
    if options.json:
        emit_json({"reset": count, "saved": save})
    elif save:
        click.echo(f"{count} keys back to their defaults, saved to EEPROM")
    else:
        click.echo(f"{count} keys back to their defaults, in RAM only: `rig config save` keeps them")
