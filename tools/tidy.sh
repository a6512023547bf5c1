#!/usr/bin/env bash
# clang-tidy with the repository's .clang-tidy on our sources, from a build's
# compile_commands.json. Any finding fails (WarningsAsErrors).
#   tools/tidy.sh [--build DIR] [--jobs N]          the suite's set: the component libraries
#                                                   of the vehicle (onboard), gateway, shared
#   tools/tidy.sh [--build DIR] [--jobs N] --all    every source outside tests/
#   tools/tidy.sh [--build DIR] [--jobs N] FILE...  these files
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
build="$ROOT/build"
jobs="$(nproc)"
all=0
files=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --all) all=1; shift ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    -*) echo "tidy: unknown option $1" >&2; exit 2 ;;
    *) files+=("$1"); shift ;;
  esac
done
command -v run-clang-tidy >/dev/null || { echo "tidy: run-clang-tidy not found (apt-get install clang-tidy)" >&2; exit 2; }
[[ -f "$build/compile_commands.json" ]] || { echo "tidy: no $build/compile_commands.json (configure first: ./triton build)" >&2; exit 2; }
if [[ ${#files[@]} -eq 0 ]]; then
  if [[ $all -eq 1 ]]; then
    mapfile -t files < <(find vehicle gateway ground shared tools -name '*.cpp' | sort)
  else
    # The components: onboard autonomy, the gateway's and the shared libraries (no node shells,
    # tools or the simulator; --all takes those too).
    mapfile -t files < <(ls vehicle/{nav,control,docking,mission,health,arm,link,perception,autonomy}/src/*.cpp \
      gateway/src/*.cpp shared/src/*.cpp shared/acoustic/src/*.cpp shared/mcap/src/*.cpp | sort)
  fi
fi
regex="^($(printf '%s|' "${files[@]/#/$ROOT/}" | sed 's/|$//; s/[.+]/\\&/g'))\$"
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
start=$(date +%s)
status=0
# run-clang-tidy always asks for colour: take it out of the log.
run-clang-tidy -p "$build" -j "$jobs" -quiet "$regex" 2>&1 | sed -E 's/\x1b\[[0-9;]*m//g' >"$log" ||
  status=$?
findings=$(grep -cE '^[^ ].*:[0-9]+:[0-9]+: (warning|error): ' "$log" || true)
if [[ $status -ne 0 || $findings -ne 0 ]]; then
  grep -E -A3 '^[^ ].*:[0-9]+:[0-9]+: (warning|error): ' "$log" | sed "s|$ROOT/||" >&2 || tail -40 "$log" >&2
  echo "tidy: ${#files[@]} files, $findings finding(s) ($(($(date +%s) - start)) s)" >&2
  exit 1
fi
echo "tidy: ${#files[@]} files clean ($(($(date +%s) - start)) s)"
