"""The user-visible transcripts that a refactor must leave unchanged: `--help` of every command,
the simulation's outputs, a scripted spin on the emulated rig (fields, not times), a report.

`python tests/cli/transcripts.py --update` rewrites tests/cli/golden/ from the current code;
tests/cli/test_golden_transcripts.py compares against it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

GOLDEN = Path(__file__).resolve().parent / "golden"

SIM_TRANSCRIPTS = {
    "predict_-10": ["predict", "-10"],
    "table_model_essay": ["table", "--model", "essay"],
}
# Values that change from run to run in the emulated spin: kept as their type only.
TIMED_FIELDS = {"time_to_ready_s", "measured_hz", "predicted_distance_m", "predicted_first_bounce_m"}


def rig(args: list[str], env: dict[str, str] | None = None, width: int = 80) -> subprocess.CompletedProcess:
    full_env = {**os.environ, "COLUMNS": str(width), "NO_COLOR": "1", **(env or {})}
    full_env.pop("RIG_PORT", None)
    full_env.pop("RIG_JSON", None)
    return subprocess.run(
        [sys.executable, "-m", "spinrig.host.cli", *args], capture_output=True, text=True, env=full_env, timeout=120
    )


def command_names(help_text: str) -> list[str]:
    """The subcommands a --help text lists (none: not a group)."""
    names, in_commands = [], False
    for line in help_text.splitlines():
        if line.startswith("Commands:"):
            in_commands = True
        elif in_commands and line.startswith("  ") and not line.startswith("   "):
            names.append(line.split()[0])
    return names


def help_transcripts() -> dict[str, str]:
    texts = {"help_rig": rig(["--help"]).stdout}
    for name in command_names(texts["help_rig"]):
        texts[f"help_{name}"] = rig([name, "--help"]).stdout
        for sub in command_names(texts[f"help_{name}"]):  # every group's subcommands too
            texts[f"help_{name}_{sub}"] = rig([name, sub, "--help"]).stdout
    return texts


def sim_transcripts() -> dict[str, str]:
    return {key: rig(args).stdout for key, args in SIM_TRANSCRIPTS.items()}


def spin_fields() -> dict:
    """`rig --port emu:// spin -10 --until-ready --json`: every field, timed ones as their type."""
    proc = rig(["--port", "emu://", "spin", "-10", "--until-ready", "--json"])
    value = json.loads(proc.stdout)
    return {k: (type(v).__name__ if k in TIMED_FIELDS else v) for k, v in value.items()} | {"exit": proc.returncode}


def report_essay(db: Path) -> str:
    env = {"XDG_DATA_HOME": str(db)}
    rig(["session", "import", "--essay", "essay"], env=env)
    return rig(["report", "essay", "--json"], env=env).stdout


def update() -> None:
    import tempfile

    GOLDEN.mkdir(exist_ok=True)
    for old in GOLDEN.glob("*.txt"):
        old.unlink()
    for key, text in {**help_transcripts(), **sim_transcripts()}.items():
        (GOLDEN / f"{key}.txt").write_text(text)
    (GOLDEN / "spin_-10_until_ready.json").write_text(json.dumps(spin_fields(), indent=1, sort_keys=True) + "\n")
    with tempfile.TemporaryDirectory() as tmp:
        (GOLDEN / "report_essay.json").write_text(report_essay(Path(tmp)))


if __name__ == "__main__":
    if sys.argv[1:] != ["--update"]:
        sys.exit("usage: transcripts.py --update")
    update()
