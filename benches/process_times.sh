#!/usr/bin/env bash
# Whole-process wall times of the jobs a user runs (start-up, design, output), median of
# N runs (default 7) of the release binary. Run from the repository root:
#   cargo build --release && bash benches/process_times.sh
set -euo pipefail
n="${1:-7}"
bin="$PWD/target/release/resetshape"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$bin" example p621-tuned > "$work/tuned.toml"
median() {
  local label="$1"; shift
  local t=()
  for _ in $(seq "$n"); do
    local s e
    s=$(date +%s.%N)
    "$@" > /dev/null
    e=$(date +%s.%N)
    t+=("$(awk -v a="$s" -v b="$e" 'BEGIN { print b - a }')")
  done
  printf '%-40s %s s\n' "$label" "$(printf '%s\n' "${t[@]}" | sort -g | sed -n "$(( (n + 1) / 2 ))p" | xargs printf '%.3f')"
}
cd "$work"
median "design (default, with the report)" "$bin" design --quiet
median "design p621-tuned (optimize)" "$bin" design "$work/tuned.toml" --quiet
median "design noisy FRF (optimize)" "$bin" design "$OLDPWD/configs/p621_frf_noisy.toml" --quiet
median "simulate (default)" "$bin" simulate
median "analyze --csv (default)" "$bin" analyze --csv "$work/curves"
