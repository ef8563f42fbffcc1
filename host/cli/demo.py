"""`make demo`: the emulated rig running the real firmware, driven by `rig spin -10` as a user would."""

import os
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# (keys typed into the console, rig arguments): spin up, fire once with the manual valve, quit
DEMO_COMMANDS = (("f\ny\n\nq\n", ["--port", "emu://", "spin", "-10"]),)


def _banner(text):
    bar = "─" * (len(text) + 2)
    print(f"┌{bar}┐\n│ {text} │\n└{bar}┘", flush=True)


def run_rig_demo():
    """Run each demo command through `rig` in a child process, as typed in a shell.

    On a terminal `rig` writes to it directly (live progress line); otherwise its stderr is
    merged into stdout unbuffered, so a log shows everything in order.
    """
    for keys, args in DEMO_COMMANDS:
        typed = f"printf '{keys.encode('unicode_escape').decode()}' | " if keys else ""
        _banner(f"$ {typed}rig " + " ".join(shlex.quote(a) for a in args))
        merged = {} if sys.stdout.isatty() else {"stderr": subprocess.STDOUT}
        sys.stdout.flush()
        code = subprocess.run(
            [sys.executable, "-m", "spinrig.host.cli", *args],
            cwd=ROOT,
            input=keys.encode(),
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
            **merged,
        ).returncode
        if code != 0:
            print(f"demo: `rig {' '.join(args)}` exited {code}", file=sys.stderr)
            return code
    return 0


def main():
    return run_rig_demo()


if __name__ == "__main__":
    sys.exit(main())
