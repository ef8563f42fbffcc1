"""Host units against wire units: Hz and seconds on the host, integer mHz and ms in the protocol."""

MHZ_PER_HZ = 1000
MS_PER_S = 1000


def hz_to_mhz(hz: float) -> int:
    """Spin on the wire: integer mHz, rounded to the nearest (10.0004 Hz -> 10000 mHz)."""
    return int(round(hz * MHZ_PER_HZ))


def mhz_to_hz(mhz: int) -> float:
    return mhz / MHZ_PER_HZ


def s_to_ms(seconds: float) -> int:
    """A duration on the wire: integer ms, rounded to the nearest."""
    return int(round(seconds * MS_PER_S))


def ms_to_s(ms: int) -> float:
    return ms / MS_PER_S
