"""spinrig.protocol: the rig's serial protocol, generated from protocol/spec.toml.

encode(message) -> bytes and FrameDecoder().feed(data) -> [Message] are the wire; request(),
ack(), nak() and event() build spec-checked messages; the catalog gives the tables (errors,
states, faults, config keys) by name, code or id. PROTOCOL.md documents the protocol.
"""
from ._tables import BAUD, ESTOP_BYTE, MAX_FIELDS, MAX_FRAME_BYTES, PROTOCOL_VERSION, SCHEMA_HASH, SEQ_MAX
from .catalog import (BITS, CAPS, CONFIG, CONFIG_BY_ID, CONFIG_STATUS, ENUMS, ERRORS, ERRORS_BY_NAME, EVENTS,
                      FAULTS, FLAGS, REASONS, REQUESTS, RESET_CAUSES, STATES, ConfigKey, ErrorDef, EventDef, Field,
                      ProtocolError, RequestDef, config_key, error_by_code, error_by_name, fault_names, flag_names,
                      reason_name, state_name)
from .codec import DecoderCounters, FrameDecoder, encode
from .crc import crc16
from .message import Message, ack, event, from_dict, nak, request

ESTOP = bytes([ESTOP_BYTE])

__all__ = [
    "BAUD", "ESTOP", "ESTOP_BYTE", "MAX_FIELDS", "MAX_FRAME_BYTES", "PROTOCOL_VERSION", "SCHEMA_HASH", "SEQ_MAX",
    "BITS", "CAPS", "CONFIG", "CONFIG_BY_ID", "CONFIG_STATUS", "ENUMS", "ERRORS", "ERRORS_BY_NAME", "EVENTS",
    "FAULTS", "FLAGS", "REASONS", "REQUESTS", "RESET_CAUSES", "STATES", "ConfigKey", "ErrorDef", "EventDef",
    "Field", "ProtocolError", "RequestDef", "config_key", "error_by_code", "error_by_name", "fault_names",
    "flag_names", "reason_name", "state_name", "DecoderCounters", "FrameDecoder", "encode", "crc16", "Message",
    "ack", "event", "from_dict", "nak", "request",
]
