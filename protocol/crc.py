"""CRC-16/CCITT-FALSE, the checksum of every spinrig frame and of the schema hash."""

from binascii import crc_hqx

CRC_NAME = "CRC-16/CCITT-FALSE"
CRC_POLY = 0x1021
CRC_INIT = 0xFFFF
CRC_CHECK = 0x29B1  # crc16(b"123456789"), the catalogue's check value


def crc16(data: bytes, crc: int = CRC_INIT) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor.

    binascii.crc_hqx is this CRC (CRC-CCITT, MSB first, no final xor) given the 0xFFFF start, in C.
    firmware/core/frame.c computes the same without a table:
    x = (crc >> 8) ^ byte;  x ^= x >> 4;  crc = (crc << 8) ^ (x << 12) ^ (x << 5) ^ x.
    """
    return crc_hqx(data, crc)
