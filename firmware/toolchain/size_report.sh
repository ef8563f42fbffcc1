#!/usr/bin/env bash
# Prints the firmware image's flash and static RAM use against the Uno and the project budget.
set -euo pipefail
elf=${1:?usage: size_report.sh firmware.elf}
read -r text data bss < <(avr-size -A -d "$elf" | awk '$1==".text"{t=$2} $1==".data"{d=$2} $1==".bss"{b=$2} END{print t+0, d+0, b+0}')
flash=$((text + data)); ram=$((data + bss))
printf 'firmware: %s\n  flash %6d bytes of 32256 (budget 16384)\n  RAM   %6d bytes of  2048 (budget  1024, static)\n' \
  "$elf" "$flash" "$ram"
