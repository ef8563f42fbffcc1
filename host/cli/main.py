"""The `rig` command line: one click group whose subcommands load lazily (fast start-up)."""

import importlib
import logging
import os
import signal
import sys
from dataclasses import dataclass

import click

import spinrig.host.base.errors as errors
import spinrig.host.cli.exitcodes as exitcodes
from spinrig.host.cli.params import BAUD, PORT

# name -> "module:attribute"; modules are imported only when their command runs or --help lists it.
COMMANDS = {
    "ports": "spinrig.host.cli.device:ports",
    "status": "spinrig.host.cli.device:status",
    "stop": "spinrig.host.cli.device:stop",
    "clear": "spinrig.host.cli.device:clear",
    "monitor": "spinrig.host.cli.monitor:monitor",
    "spin": "spinrig.host.cli.spin:spin",
    "config": "spinrig.host.cli.config:config",
    "tune": "spinrig.host.cli.tune:tune",
    "check": "spinrig.host.cli.check:check",
    "flash": "spinrig.host.cli.flash:flash",
    "emulator": "spinrig.host.cli.flash:emulator",
    "predict": "spinrig.host.cli.simulation:predict",
    "table": "spinrig.host.cli.simulation:table",
    "aim": "spinrig.host.cli.simulation:aim",
    "session": "spinrig.host.cli.session:session",
    "report": "spinrig.host.cli.session:report",
    "calibrate": "spinrig.host.cli.session:calibrate",
    "measure": "spinrig.host.cli.session:measure",
    "view": "spinrig.host.cli.session:view",
}


class LazyGroup(click.Group):
    """A group that imports a subcommand's module only when that subcommand is needed."""

    def __init__(self, *args, lazy_commands=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy_commands = dict(lazy_commands or {})

    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(self.lazy_commands))

    def get_command(self, ctx, name):
        if name in self.lazy_commands:
            module, attr = self.lazy_commands[name].split(":")
            return accept_global_options(getattr(importlib.import_module(module), attr))
        return super().get_command(ctx, name)

    def format_commands(self, ctx, formatter):
        """List every command; one whose module fails to import is listed with the reason."""
        rows = []
        for name in self.list_commands(ctx):
            try:
                command = self.get_command(ctx, name)
            except ImportError as exc:
                rows.append((name, f"(unavailable: {exc})"))
                continue
            if command is not None and not command.hidden:
                rows.append((name, command.get_short_help_str(formatter.width - 6 - len(name))))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


class RigGroup(LazyGroup):
    """The `rig` group: every error leaves as one line on stderr and a documented exit code."""

    def main(self, args=None, prog_name=None, standalone_mode=True, **extra):
        argv = list(sys.argv[1:] if args is None else args)
        verbose = (
            any(a in ("-v", "--verbose") or (a.startswith("-v") and set(a[1:]) == {"v"}) for a in argv)
            or _verbose_env()
        )
        _route_library_logs(verbose)
        try:
            if any("\x00" in str(a) for a in argv):  # no shell passes one; a path with it cannot exist
                raise errors.BadInput("an argument holds a NUL byte: no name or value may contain one")
            try:
                result = super().main(argv, prog_name or "rig", standalone_mode=False, **extra)
                code = result if isinstance(result, int) else exitcodes.OK
            finally:
                sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's last flush
        except click.exceptions.Exit as exc:
            code = exc.exit_code
        except BrokenPipeError:
            code = _reader_gone()
        except SystemExit:
            # click answers EPIPE by wrapping the streams and exiting 1 itself
            if not isinstance(sys.stdout, click.utils.PacifyFlushWrapper):
                raise
            code = _reader_gone()
        except (Exception, KeyboardInterrupt, errors.Terminated) as exc:
            cause = exc.__cause__ if isinstance(exc, click.Abort) and exc.__cause__ else exc
            code = exitcodes.report(cause, verbose=verbose)
        if standalone_mode:
            sys.exit(code)
        return code

    def __call__(self, argv=None):
        """`main(argv)`: run like the `rig` command and return its exit code (never exits)."""
        return self.main(argv, prog_name="rig", standalone_mode=False)

    def parse_args(self, ctx, args):
        given = list(args)  # click's parser consumes the list it is handed
        try:
            return super().parse_args(ctx, args)
        except click.NoSuchOption as exc:
            hint = misplaced_option_hint(self, ctx, exc.option_name, given)
            if hint is None:
                raise
            raise MisplacedOption(hint) from None


class MisplacedOption(click.ClickException):
    """A command's option put before the command (`rig --db FILE session list`): one line saying
    where it goes, exit 2 like every usage error."""

    exit_code = exitcodes.USAGE


def misplaced_option_hint(group, ctx, name, args):
    """For an option `rig` does not have but the command named later in `args` has: where it goes
    and the command line with it there (the reverse of the global options taken after a command)."""
    import shlex

    if name not in args and not any(a.startswith(name + "=") for a in args):
        return None
    at = next(i for i, a in enumerate(args) if a == name or a.startswith(name + "="))
    path, command, rest, option = [], group, args[:at], None
    for word in args[at + 1 :]:  # the command (and subcommand) named after it, its value skipped
        sub = command.get_command(ctx, word) if isinstance(command, click.Group) else None
        if sub is None:
            continue
        path.append(word)
        command = sub
        found = next((p for p in command.params if isinstance(p, click.Option) and name in p.opts), None)
        if found is not None:
            option, owner = found, " ".join(["rig", *path])
        if not isinstance(command, click.Group):
            break
    where = " ".join(["rig", *path])
    if option is None and path and isinstance(command, click.Group):  # `rig --db X session`
        under = [command.get_command(ctx, n) for n in command.list_commands(ctx)]
        options = [p for c in under if c is not None for p in c.params if isinstance(p, click.Option)]
        option = next((p for p in options if name in p.opts), None)
        if option is not None:
            return f"{name} is an option of the `{where}` commands: `{where} COMMAND {name} ...`"
    if option is None:
        return None
    moved, tail = [args[at]], args[at + 1 :]
    if "=" not in args[at] and not option.is_flag and not option.count and tail:
        moved.append(tail[0])  # the option's value
        tail = tail[1:]
    fixed = " ".join(["rig", *map(shlex.quote, [*rest, *tail, *moved])])
    return f"{name} is an option of `{owner}`: put it after the command, `{fixed}`"


def _reader_gone():
    """stdout's reader left (`rig table | head -1`): stop quietly with 128 + SIGPIPE, as other tools do."""
    if not isinstance(sys.stdout, click.utils.PacifyFlushWrapper):
        sys.stdout = click.utils.PacifyFlushWrapper(sys.stdout)  # the interpreter's last flush stays quiet
    return 128 + getattr(signal, "SIGPIPE", 13)


def _verbose_env():
    return os.environ.get("RIG_VERBOSE", "") not in ("", "0")


def _route_library_logs(verbose):
    """Library log records (link warnings, retransmits) on stderr with -v only; errors speak for themselves."""
    logger = logging.getLogger("spinrig")
    for handler in list(logger.handlers):
        if getattr(handler, "rig_cli", False):
            logger.removeHandler(handler)
    handler = logging.StreamHandler(sys.stderr) if verbose else logging.NullHandler()
    handler.rig_cli = True
    if verbose:
        handler.setFormatter(logging.Formatter("rig: %(name)s: %(message)s"))
        logger.setLevel(logging.INFO)
    logger.addHandler(handler)


def rig_connection(port, **kwargs):
    """A RigConnection on `port` (autodetected when None), with pyserial knowing `emu://`."""
    from spinrig.host.device.connection import RigConnection
    from spinrig.host.emulator.harness import register

    register()
    return RigConnection(port, **kwargs)


@dataclass
class RigOptions:
    """The group's global options, handed to every subcommand through click's context."""

    port: str | None = None
    baud: int = 115200
    json: bool = False
    verbose: int = 0

    def connect(self, **kwargs):
        """A connected RigConnection on the chosen port (autodetected when none was given)."""
        return rig_connection(self.port, baud=self.baud, verbose=self.verbose, **kwargs)


# ensure: a subcommand run on its own (tests, other tools) gets the defaults
pass_options = click.make_pass_decorator(RigOptions, ensure=True)


def _set_global(attr, counted=False):
    def callback(ctx, param, value):
        options = ctx.find_object(RigOptions)
        if options is None or value in (None, 0):
            return
        setattr(options, attr, getattr(options, attr) + value if counted else value)

    return callback


def _late_global_options():
    """`rig status --port emu://` as well as `rig --port emu:// status` (as PlatformIO takes them):
    the group's options, hidden, on every command that has no option of that name itself."""
    return [
        click.Option(["--port"], type=PORT, hidden=True, expose_value=False, callback=_set_global("port")),
        click.Option(["--baud"], type=BAUD, hidden=True, expose_value=False, callback=_set_global("baud")),
        click.Option(
            ["-v", "--verbose"],
            count=True,
            hidden=True,
            expose_value=False,
            callback=_set_global("verbose", counted=True),
        ),
    ]


def accept_global_options(command):
    """Add the late global options to `command` and, for a group, to every command under it (once)."""
    if command is None or getattr(command, "rig_global_options", False):
        return command
    taken = {name for param in command.params for name in getattr(param, "opts", ())}
    command.params += [o for o in _late_global_options() if not set(o.opts) & taken]
    command.rig_global_options = True
    for sub in getattr(command, "commands", {}).values():
        accept_global_options(sub)
    return command


def _json_after_command(ctx, param, value):
    if value:
        ctx.ensure_object(RigOptions).json = True


def json_flag(help="Same as `rig --json`: one JSON value on stdout, no progress."):
    """The one --json of every subcommand: it sets the group's --json, so `rig spin 10 --until-ready
    --json` reads as naturally as `rig --json spin 10 --until-ready`; commands read `options.json`."""
    return click.option("--json", "json_", is_flag=True, expose_value=False, callback=_json_after_command, help=help)


json_option = json_flag()

HELP = f"""spinrig: drive the spin-controlled ball launch rig.

\b
Examples:
  rig ports                            serial ports, likely rigs marked
  rig --port emu:// spin -10           emulated rig: predict, spin up, fire
  rig spin 12 --until-ready --json     scripted: wait for READY, print one object
  rig status                           state, speeds, faults, counters
  rig predict -10                      where will the ball land (no rig needed)

The port is --port, else $RIG_PORT, else the single Uno found by USB id.
{exitcodes.EXIT_CODES_HELP}
"""


@click.group(
    cls=RigGroup,
    lazy_commands=COMMANDS,
    invoke_without_command=True,
    help=HELP,
    context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
)
@click.option(
    "--port",
    envvar="RIG_PORT",
    type=PORT,
    show_envvar=True,
    help="Device path or pyserial URL (socket://, rfc2217://, loop://, emu://[?opts]).",
)
@click.option(
    "--baud", envvar="RIG_BAUD", type=BAUD, default=115200, show_default=True, show_envvar=True, help="Serial bit rate."
)
@click.option(
    "--json",
    "as_json",
    is_flag=True,
    envvar="RIG_JSON",
    show_envvar=True,
    help="Machine-readable output: one JSON value on stdout, no progress.",
)
@click.option(
    "-v",
    "--verbose",
    count=True,
    envvar="RIG_VERBOSE",
    help="Show protocol frames on stderr (and tracebacks on errors).",
)
@click.option("--version", is_flag=True, help="Host version; with a port, the firmware's and its protocol too.")
@click.pass_context
def cli(ctx, port, baud, as_json, verbose, version):
    ctx.obj = RigOptions(port=port, baud=baud, json=as_json, verbose=verbose)
    if version:
        from spinrig.host.cli.versions import show_versions

        show_versions(ctx.obj, port_given=port is not None)
        ctx.exit(exitcodes.OK)
    if ctx.invoked_subcommand is None:
        click.echo(ctx.get_help())
        ctx.exit(exitcodes.OK)


# `main(argv) -> exit code` for Python callers and the console script; still a click group for CliRunner.
main = cli


if __name__ == "__main__":
    # `python -m spinrig.host.cli.main`: run the importable module's group, not this __main__ copy,
    # so the subcommands' pass_options finds the same RigOptions class
    from spinrig.host.cli.main import main as imported_main

    sys.exit(imported_main())
