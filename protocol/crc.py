"""CRC-16/CCITT-FALSE, the checksum of every spinrig frame and of the schema hash."""

CRC_NAME = "CRC-16/CCITT-FALSE"
CRC_POLY = 0x1021
CRC_INIT = 0xFFFF
CRC_CHECK = 0x29B1  # crc16(b"123456789"), the catalogue's check value


def crc16(data: bytes, crc: int = CRC_INIT) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor.

    Byte-wise form without a table (the same one firmware/core/frame.c uses):
    x = (crc >> 8) ^ byte;  x ^= x >> 4;  crc = (crc << 8) ^ (x << 12) ^ (x << 5) ^ x.
    It works because poly 0x1021 = x^12 + x^5 + 1 and the top nibble of x folds into itself once.
    """
    for byte in data:
        x = ((crc >> 8) ^ byte) & 0xFF
        x ^= x >> 4
        crc = ((crc << 8) ^ (x << 12) ^ (x << 5) ^ x) & 0xFFFF
    return crc
