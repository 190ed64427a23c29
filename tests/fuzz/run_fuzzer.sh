#!/bin/sh
# ctest's runner for one fuzz target:
#   run_fuzzer.sh EXE SEED_FOLDER WORK_FOLDER SECONDS [MORE_SEED_FOLDERS...]
# Fuzzes for SECONDS (or $SCANIMATE_FUZZ_SECONDS) starting from the seeds;
# new inputs go to WORK_FOLDER, crashes to WORK_FOLDER/crash-*. Exits non-zero
# on a crash, a leak, a sanitizer report or an input over 2 GiB of memory.
set -eu
exe="$1"; seeds="$2"; work="$3"; seconds="${SCANIMATE_FUZZ_SECONDS:-$4}"
shift 4
mkdir -p "$work/corpus"
exec "$exe" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
  -artifact_prefix="$work/" "$work/corpus" "$seeds" "$@"
