"""`--view [HOST:]PORT` on the commands that hold the rig: the live, read-only page for the class (`rig view` is in session.py)."""

import contextlib
import socket

import click


class ViewAddress(click.ParamType):
    """`[HOST:]PORT` of the live view: 8080, 0.0.0.0:8080, [::1]:8080; PORT 0 picks a free one."""

    name = "[HOST:]PORT"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        from spinrig.host.view.server import parse_address

        try:
            return parse_address(value)
        except ValueError as exc:
            self.fail(str(exc), param, ctx)


VIEW_ADDRESS = ViewAddress()


def view_option(command):
    return click.option(
        "--view",
        "view_address",
        type=VIEW_ADDRESS,
        envvar="RIG_VIEW",
        show_envvar=True,
        metavar="[HOST:]PORT",
        help="Also serve a read-only live view in a browser (host 127.0.0.1 unless given; "
        "0.0.0.0:8080 for a projector on the LAN).",
    )(command)


class _NoView:
    observer = None


def announce(url, host):
    where = f"live view: {url}  (read-only; it ends with this command)"
    if host in ("0.0.0.0", "::"):
        where += f"; from other computers: http://{socket.gethostname()}:{url.rsplit(':', 1)[1]}"
    click.echo(where, err=True)


@contextlib.contextmanager
def live_view(address, describe, session=None, predicts=True):
    """The LiveView at `address` (None: no view) with its URL printed on stderr."""
    if address is None:
        yield _NoView()
        return
    from spinrig.host.view.live import LiveView

    with LiveView(address, describe, session=session, predicts=predicts) as view:
        announce(view.url, address[0])
        yield view
