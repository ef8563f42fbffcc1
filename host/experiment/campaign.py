"""Campaign planning (shot order) and progress (which slot comes next, what is pending).

Order modes:
- `as-given`: the settings in the order listed, all trials of one setting back to back, as the
  essay's author shot (one spin-up per setting).
- `random`: randomised complete blocks: trial round k visits every setting once, in its own
  shuffled order. Slow drifts (a loosening clamp, a warming motor, a tiring operator) then
  spread over all settings instead of biasing one; the seed is stored, so the order is
  reproducible.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import random
import sys
from dataclasses import dataclass
from pathlib import Path

from spinrig.host.experiment.limits import ORDER_MODES
from spinrig.host.experiment.shotlog import Session, ShotLog, ShotLogError, ShotRecord, Slot


def plan_slots(spins: list[float], trials: int, order: str = "as-given", seed: int | None = None) -> list[Slot]:
    """The run order of a campaign as Slots (position, setting, trial)."""
    if order not in ORDER_MODES:
        raise ValueError(f"order must be one of {', '.join(ORDER_MODES)}, got {order!r}")
    if len(set(spins)) != len(spins):
        raise ValueError("each spin setting may be listed once (use --trials for repeats)")
    if order == "as-given":
        pairs = [(s, t) for s in spins for t in range(1, trials + 1)]
    else:
        rng = random.Random(seed)
        pairs = []
        for trial in range(1, trials + 1):
            block = list(spins)
            rng.shuffle(block)
            pairs += [(s, trial) for s in block]
    return [Slot(position, s, t) for position, (s, t) in enumerate(pairs)]


@dataclass(frozen=True)
class Progress:
    """Where a campaign stands: done/skipped slots, a fired-but-unmeasured shot, what is open."""

    plan: tuple[Slot, ...]
    done: dict[int, ShotRecord]  # position -> its measured shot
    skipped: dict[int, ShotRecord]  # position -> its skip record
    pending: dict[int, ShotRecord]  # position -> fired, not yet measured (the run was interrupted)
    firing: dict[int, ShotRecord]  # position -> FIRE may have gone out, no SHOT seen: the operator says

    def open_slots(self, include_skipped: bool = False) -> list[Slot]:
        """Slots still to shoot, in run order (unfinished firings first: their ball may have flown)."""
        closed = set(self.done) | (set() if include_skipped else set(self.skipped))
        unfinished = set(self.pending) | set(self.firing)
        todo = [s for s in self.plan if s.position not in closed - unfinished]
        return sorted(todo, key=lambda s: (s.position not in unfinished, s.position))

    @property
    def n_done(self) -> int:
        return len(self.done)

    @property
    def n_planned(self) -> int:
        return len(self.plan)


def progress(log: ShotLog, session: Session) -> Progress:
    done, skipped, pending, firing = {}, {}, {}, {}
    for shot in log.shots(session, statuses=("ok", "skipped", "pending", "firing")):
        table = {"ok": done, "skipped": skipped, "pending": pending, "firing": firing}[shot.status]
        table[shot.position] = shot  # the latest record of a slot wins
    # A slot measured after an earlier skip counts as done, not skipped.
    for position in done:
        skipped.pop(position, None)
        pending.pop(position, None)
    return Progress(tuple(log.plan(session)), done, skipped, pending, firing)


def done_line(name: str, prog: Progress) -> str:
    """What `session run` says when nothing is left to shoot."""
    shots = "the only shot" if prog.n_planned == 1 else f"all {prog.n_planned} shots"
    verb = "is" if prog.n_planned == 1 else "are"
    return f"{shots} of {name} {verb} done ({prog.n_done} measured, {len(prog.skipped)} skipped): rig report {name}"


@contextlib.contextmanager
def run_lock(db_path: Path, session_name: str):
    """One `session run` per session at a time (two would shoot the same slot twice).

    An OS lock on a file beside the log, named by the log file's identity (device and inode), so
    every name of the same log (a symlink, a hard link beside it, another letter case on a
    case-insensitive file system) takes the same lock: the kernel releases it when the holder
    exits, however it exits (kill -9 included), so a crashed run never blocks the next one.
    """
    path = _lock_path(Path(db_path), session_name)
    try:
        handle = open(path, "a+")
    except OSError as exc:
        raise ShotLogError(f"cannot take the run lock {path}: {exc.strerror or exc}") from None
    with handle:
        if not _try_lock(handle):
            handle.seek(0)
            try:
                holder = handle.read(20).strip() or "?"
            except OSError:
                holder = "?"
            raise ShotLogError(
                f"session {session_name!r} is being run by another process (pid {holder}): "
                "finish or quit that run first"
            ) from None
        try:
            handle.seek(0)
            handle.truncate()
            handle.write(str(os.getpid()))
            handle.flush()
            yield
        finally:
            _unlock(handle)


def _lock_path(db_path: Path, session_name: str) -> Path:
    """The lock file of one session of the log at db_path (which exists: the log is open)."""
    try:
        identity = db_path.stat()  # symlinks followed
    except OSError as exc:
        raise ShotLogError(f"cannot take the run lock for {db_path}: {exc.strerror or exc}") from None
    folder = db_path.resolve().parent
    if identity.st_ino:
        key = f"{identity.st_dev:x}-{identity.st_ino:x}"
    else:  # a file system without file ids (FAT on Windows): the path, in the OS's letter case
        key = hashlib.sha256(os.path.normcase(str(db_path.resolve())).encode()).hexdigest()[:16]
    # a hash of the name: a name an older spinrig allowed may hold what a file name cannot
    name = hashlib.sha256(session_name.encode("utf-8", "surrogatepass")).hexdigest()[:16]
    return folder / f".spinrig-{key}-{name}.run-lock"


# Windows locks byte ranges and a locked range cannot be read: lock one byte past the pid text.
_WINDOWS_LOCK_BYTE = 4096


def _try_lock(handle) -> bool:
    """An exclusive, non-blocking lock: flock on POSIX, msvcrt.locking on Windows."""
    if sys.platform == "win32":
        import msvcrt

        handle.seek(_WINDOWS_LOCK_BYTE)
        try:
            msvcrt.locking(handle.fileno(), msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    import fcntl

    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _unlock(handle) -> None:
    if sys.platform == "win32":
        import msvcrt

        handle.seek(_WINDOWS_LOCK_BYTE)
        msvcrt.locking(handle.fileno(), msvcrt.LK_UNLCK, 1)
    else:
        import fcntl

        fcntl.flock(handle, fcntl.LOCK_UN)


def _num(value, fmt):
    return "" if value is None else format(value, fmt)


def describe_session(session: Session, prog: Progress, shots: list[ShotRecord]) -> str:
    """`rig session show`: the header, then every record in the order it was made."""
    from spinrig.host.base.text import plural, shown, table, wrap

    seeded = f" (seed {session.seed})" if session.seed is not None else ""
    lines = [
        f"session {shown(session.name)}: {shown(session.source)}, created "
        f"{shown(session.created_at[:19].replace('T', ' '))} UTC",
        f"  plan: {plural(len(session.spins), 'setting')} x {plural(session.trials, 'trial')}, "
        f"order {session.order_mode}{seeded}: " + ", ".join(f"{s:g}" for s in session.spins) + " Hz",
        f"  progress: {prog.n_done} of {prog.n_planned} measured, {len(prog.skipped)} skipped, "
        f"{len(prog.pending)} fired but not measured"
        + (f", {len(prog.firing)} firing unresolved (`rig session run` asks)" if prog.firing else ""),
    ]
    if session.note:
        lines.append(f"  note: {shown(session.note)}")
    if not shots:
        return wrap("\n".join(lines + ["", f"no shots yet: rig session run {shown(session.name)}"]))
    rows = [
        [
            shot.position + 1,
            _num(shot.setting_hz, "g"),
            shot.trial,
            shot.status,
            _num(shot.spin_hz, ".2f"),
            shot.spin_source or "",
            _num(shot.distance_m, ".3f"),
            _num(shot.first_bounce_m, ".3f"),
            "" if shot.motor_a_hz is None else f"{shot.motor_a_hz:.2f}/{shot.motor_b_hz:.2f}",
            _num(shot.predicted_m, ".3f"),
            (shot.entered_at or shot.recorded_at)[11:19],
            shot.entry or shot.note,
        ]
        for shot in shots
    ]
    headers = [
        "#",
        "set Hz",
        "trial",
        "status",
        "spin Hz",
        "from",
        "dist m",
        "1st m",
        "motors A/B Hz",
        "pred m",
        "time",
        "entry / note",
    ]
    align = [">", ">", ">", "<", ">", "<", ">", ">", ">", ">", "<", "<"]
    # on a narrow terminal the motor speeds, the prediction and the time go first
    return "\n".join([wrap("\n".join(lines)), "", table(rows, headers, align=align, optional=(8, 9, 10))])
