"""Wall-clock times as the host writes them: ISO 8601 UTC in records, local clock time on screen."""

import time
from datetime import datetime, timezone

from spinrig.host.base.units import MS_PER_S


def iso_utc(epoch_s: float | None = None) -> str:
    """`2026-12-17T19:41:56.123Z`: UTC to the millisecond (now when `epoch_s` is None)."""
    moment = datetime.now(timezone.utc) if epoch_s is None else datetime.fromtimestamp(epoch_s, timezone.utc)
    return moment.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def local_clock(epoch_s: float) -> str:
    """`12:47:45.171`: the local time of day to the millisecond."""
    return time.strftime("%H:%M:%S", time.localtime(epoch_s)) + f".{int(epoch_s * MS_PER_S) % MS_PER_S:03d}"
