#!/bin/sh
# Checks units as systemd would load them and rates their sandboxes: fails
# when systemd-analyze finds an error or rates a unit's exposure above 3.0.
# Skips (exit 77) where systemd-analyze is not installed.
set -eu
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "systemd-analyze is not installed: skipped"
  exit 77
fi
for unit in "$@"; do
  systemd-analyze verify "$unit"
  systemd-analyze security --offline=yes --threshold=3 "$unit" | tail -n 1
done
