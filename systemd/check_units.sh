#!/bin/sh
# Checks a unit as systemd would load it and rates its sandbox: fails when
# systemd-analyze finds an error or rates the exposure above 3.0. Skips
# (exit 77) where systemd-analyze is not installed.
set -eu
unit="$1"
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "systemd-analyze is not installed: skipped"
  exit 77
fi
systemd-analyze verify "$unit"
systemd-analyze security --offline=yes --threshold=3 "$unit" | tail -n 1
