"""The `rig` command line: one click group whose subcommands load lazily (fast start-up)."""
import importlib

import click

# name -> "module:attribute"; modules are imported only when their command runs or --help lists it.
COMMANDS = {
    "predict": "spinrig.sim.cli:predict",
    "table": "spinrig.sim.cli:table",
    "aim": "spinrig.sim.cli:aim",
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
            return getattr(importlib.import_module(module), attr)
        return super().get_command(ctx, name)


@click.group(cls=LazyGroup, lazy_commands=COMMANDS)
def main():
    """spinrig: drive the spin-controlled ball launch rig."""


if __name__ == "__main__":
    main()
