#!/usr/bin/env bash
# Provisions everything `make` needs, offline from PlatformIO's registry: Debian packages,
# the project's .venv, and a project-local PlatformIO core dir holding local stand-ins for
# the atmelavr platform and its packages. Each step is skipped when its stamp is current;
# a failed step prints one line naming what failed and how to fix it, and leaves nothing
# half-done behind (its stamp is written only on success, and a rerun redoes it from scratch).
#
# usage: provision.sh apt|venv|pio|all      (env: EXTRA_APT, EXTRA_PIP, PYTHON)
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
top=$(cd "$here/../.." && pwd)
state="$top/.provision"          # stamps and logs (git-ignored)
venv="$top/.venv"
core="$top/.pio-core"            # PLATFORMIO_CORE_DIR (git-ignored; its links are absolute)
stage="$core/stand-ins"          # the wrapped Debian files, installed as packages by symlink
mkdir -p "$state"

fail() { echo "provision: $1" >&2; exit 1; }
# run LOGNAME WHAT FIX CMD...: runs CMD with its output in a log; on failure one line.
run() {
  local log="$state/$1.log" what=$2 fix=$3; shift 3
  if ! "$@" >"$log" 2>&1; then
    local why; why=$(grep -E -m1 'E: |ERROR|Error|error:|No matching|Could not' "$log" | cut -c1-160 || true)
    fail "$what failed${why:+ ($why)}: $fix; full log: ${log#$top/}"
  fi
}
stamp_ok() { [ -f "$state/$1.stamp" ] && [ "$(cat "$state/$1.stamp")" = "$2" ]; }
hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -c1-16; }

step_apt() {
  mapfile -t pkgs < <(grep -Ev '^\s*(#|$)' "$here/apt-packages.txt")
  # shellcheck disable=SC2206
  pkgs+=(${EXTRA_APT:-})
  local key; key=$(echo "${pkgs[*]}" | sha256sum | cut -c1-16)
  stamp_ok apt "$key" && return 0
  rm -f "$state/apt.stamp"
  local missing=()
  for p in "${pkgs[@]}"; do dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'ok installed' || missing+=("$p"); done
  if [ ${#missing[@]} -gt 0 ]; then
    [ "$(id -u)" = 0 ] || fail "Debian packages missing (${missing[*]}): run 'sudo make setup' or install them with apt-get"
    command -v apt-get >/dev/null || fail "Debian packages missing (${missing[*]}) and no apt-get here: install them by hand"
    # One 'apt-get update' when the lists are absent or a package is not known yet.
    if [ -z "$(ls -A /var/lib/apt/lists 2>/dev/null | grep -v -e lock -e partial)" ] ||
       ! apt-cache show "${missing[@]}" >/dev/null 2>&1; then
      run apt-update "apt-get update" "check that Debian's package registry is reachable" apt-get update
    fi
    for p in "${missing[@]}"; do
      apt-cache show "$p" >/dev/null 2>&1 ||
        fail "Debian package '$p' not found in the registry: fix its name in firmware/toolchain/apt-packages.txt (or EXTRA_APT)"
    done
    run apt "apt-get install ${missing[*]}" "check that Debian's package registry is reachable" \
      env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
  fi
  echo "$key" >"$state/apt.stamp"
}

step_venv() {
  local py=${PYTHON:-python3}
  local key; key=$(cd "$top" && { hash_of pyproject.toml; echo "${EXTRA_PIP:-}"; } | sha256sum | cut -c1-16)
  stamp_ok venv "$key" && [ -x "$venv/bin/python" ] && return 0
  rm -f "$state/venv.stamp"
  "$py" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null ||
    fail "Python >= 3.11 is needed as '$py': install it or set PYTHON=/path/to/python3.11"
  if [ ! -x "$venv/bin/pip" ]; then
    rm -rf "$venv"
    run venv-create "creating .venv" "install the python3-venv package" "$py" -m venv "$venv"
  fi
  # shellcheck disable=SC2086
  run pip "pip install -e '.[dev,plot,video,firmware,view]'" "check that PyPI is reachable (log names the package)" \
    "$venv/bin/pip" install --disable-pip-version-check -e "$top[dev,plot,video,firmware,view]" ${EXTRA_PIP:-}
  echo "$key" >"$state/venv.stamp"
}

# Wraps Debian's files as PlatformIO packages and installs them, with the local platform,
# into the project-local core dir. See docs in firmware/toolchain/README.md.
step_pio() {
  local pio="$venv/bin/pio"
  [ -x "$pio" ] || fail "PlatformIO is not in .venv: run 'make setup'"
  export PLATFORMIO_CORE_DIR="$core" PLATFORMIO_DISABLE_UPGRADE_CHECK=true \
         PLATFORMIO_SETTING_ENABLE_TELEMETRY=No PLATFORMIO_SETTING_CHECK_PLATFORMIO_INTERVAL=3650
  local key; key=$({ hash_of "$here"/platform-atmelavr/*.json "$here"/platform-atmelavr/*.py \
                      "$here"/platform-atmelavr/*/*.py "$here"/platform-atmelavr/*/*/*.py \
                      "$here"/platform-atmelavr/boards/*.json "$here/provision.sh" "$here/pio_scons_spec.py";
                    "$pio" --version; echo "$core"; } | sha256sum | cut -c1-16)
  stamp_ok pio "$key" && [ -d "$core/platforms" ] && return 0
  rm -f "$state/pio.stamp"; rm -rf "$core"; mkdir -p "$stage"

  # tool-scons from PyPI's scons, at the exact version this PlatformIO core wants.
  local spec; spec=$("$venv/bin/python" "$here/pio_scons_spec.py") || fail "$spec"
  local pioversion=${spec%% *} scons_dir=${spec#* }
  mkdir -p "$stage/tool-scons"
  cp -r "$scons_dir" "$stage/tool-scons/SCons"
  printf '%s\n' '#!/usr/bin/env python' 'import sys, os' \
    'sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))' \
    'from SCons.Script import main' 'main()' >"$stage/tool-scons/scons.py"
  printf '{"name": "tool-scons", "version": "%s", "description": "SCons from PyPI"}\n' "$pioversion" \
    >"$stage/tool-scons/package.json"
  printf '{"type": "tool", "name": "tool-scons", "version": "%s", "spec": {"owner": "platformio", "id": null, "name": "tool-scons", "requirements": null, "uri": null}}\n' \
    "$pioversion" >"$stage/tool-scons/.piopm"

  # toolchain-atmelavr: Debian's avr-gcc, binutils-avr and avr-libc.
  mkdir -p "$stage/toolchain-atmelavr/bin"
  for t in /usr/bin/avr-*; do ln -sf "$t" "$stage/toolchain-atmelavr/bin/"; done
  local gccv; gccv=$(avr-gcc -dumpversion 2>/dev/null) || fail "avr-gcc not found: run 'make setup' (installs gcc-avr)"
  printf '{"name": "toolchain-atmelavr", "version": "1.%s.0", "description": "Debian gcc-avr %s, binutils-avr, avr-libc", "system": "*"}\n' \
    "$(echo "$gccv" | awk -F. '{printf "%d%02d%02d", $1, $2, $3}')" "$gccv" >"$stage/toolchain-atmelavr/package.json"

  # framework-arduino-avr: Debian's arduino-core-avr.
  local ard=/usr/share/arduino/hardware/arduino/avr
  [ -d "$ard/cores/arduino" ] || fail "Arduino AVR core not found at $ard: run 'make setup' (installs arduino-core-avr)"
  mkdir -p "$stage/framework-arduino-avr"
  for d in cores variants libraries bootloaders boards.txt platform.txt; do ln -sf "$ard/$d" "$stage/framework-arduino-avr/"; done
  printf '{"name": "framework-arduino-avr", "version": "5.1.0", "description": "Debian arduino-core-avr"}\n' \
    >"$stage/framework-arduino-avr/package.json"

  # tool-avrdude: Debian's avrdude.
  mkdir -p "$stage/tool-avrdude/bin"
  ln -sf "$(command -v avrdude || fail "avrdude not found: run 'make setup'")" "$stage/tool-avrdude/bin/avrdude"
  printf '{"name": "tool-avrdude", "version": "1.70100.0", "description": "Debian avrdude"}\n' \
    >"$stage/tool-avrdude/package.json"

  for p in tool-scons toolchain-atmelavr framework-arduino-avr tool-avrdude; do
    run "pio-$p" "installing the local $p package" "see firmware/toolchain/README.md" \
      "$pio" pkg install -g -t "symlink://$stage/$p"
  done
  run pio-platform "installing the local atmelavr platform" "see firmware/toolchain/README.md" \
    "$pio" pkg install -g -p "symlink://$here/platform-atmelavr"
  echo "$key" >"$state/pio.stamp"
}

case "${1:-all}" in
  apt) step_apt ;;
  venv) step_venv ;;
  pio) step_pio ;;
  all) step_apt; step_venv; step_pio ;;
  *) fail "unknown step '$1' (apt, venv, pio or all)" ;;
esac
