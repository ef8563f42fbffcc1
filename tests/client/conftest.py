"""Fixtures of the device-client tests: a scripted device on a pty and clients connected to it."""

import pytest
import serial
from client_support import ScriptedDevice

import spinrig.protocol as P
from spinrig.host.device.client import Client


@pytest.fixture
def device():
    dev = ScriptedDevice()
    yield dev
    dev.close()


@pytest.fixture
def open_client():
    """open_client(device, **client_options) -> Client on a pyserial port of the device's pty."""
    made = []

    def make(dev, **options):
        port = serial.Serial(dev.path, baudrate=P.BAUD, timeout=0.05)
        client = Client(port, **options)
        made.append((client, port))
        return client

    yield make
    for client, port in made:
        client.close()
        port.close()
