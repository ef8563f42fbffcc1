"""`rig --version`: this host's version and protocol; with a port, the firmware's and whether they match."""

import importlib.metadata

import click

from spinrig.host.cli.output import emit_json


def host_version():
    try:
        return importlib.metadata.version("spinrig")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def compatibility(hello):
    """How the firmware's protocol relates to this host's, in words."""
    from spinrig.protocol import PROTOCOL_VERSION, SCHEMA_HASH

    if hello.protocol[0] != PROTOCOL_VERSION[0]:
        return "incompatible: run `rig flash`"
    if hello.protocol != tuple(PROTOCOL_VERSION):
        return "compatible (different minor: the common subset is used)"
    if hello.schema_hash != SCHEMA_HASH:
        return "same version, different spec build: rebuild and `rig flash`"
    return "matches this host"


def show_versions(options, port_given):
    from spinrig.protocol import PROTOCOL_VERSION, SCHEMA_HASH

    host = {"host": host_version(), "protocol": "%d.%d" % tuple(PROTOCOL_VERSION), "schema_hash": SCHEMA_HASH}
    if not options.json:
        hint = "" if port_given else "; give --port to see the firmware's"
        click.echo(f"rig {host['host']} (spinrig host), protocol {host['protocol']} (schema 0x{SCHEMA_HASH:04X}){hint}")
    if not port_given:
        if options.json:
            emit_json(host)
        return
    with options.connect() as rig:  # a major mismatch ends here: exit 4 with the one-line fix
        hello, url = rig.hello, rig.url
    firmware = {
        "port": url,
        "firmware": hello.firmware_text,
        "protocol": hello.protocol_text,
        "schema_hash": hello.schema_hash,
        "compatibility": compatibility(hello),
    }
    if options.json:
        emit_json({**host, "device": firmware})
    else:
        click.echo(
            f"firmware {hello.firmware_text} on {url}, protocol {hello.protocol_text} "
            f"(schema 0x{hello.schema_hash:04X}): {firmware['compatibility']}"
        )
