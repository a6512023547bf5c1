#!/usr/bin/env bash
# Prints the code-shape figures the redesign is judged by: the largest source
# files, the longest functions (from Universal Ctags' end lines), and the
# data members and bool flags of the named classes.
#   tools/metrics/code_metrics.sh [N] [Class ...]
set -eu
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
n=${1:-10}
shift || true
dirs=(vehicle gateway ground shared tools proto)
echo "## largest source files (lines)"
find "${dirs[@]}" tests -name '*.cpp' -o -name '*.hpp' | xargs wc -l | grep -v ' total$' |
  sort -rn | head -n "$n"
echo
echo "## longest functions (lines, outside tests/)"
find "${dirs[@]}" -name '*.cpp' -o -name '*.hpp' |
  xargs ctags -x --_xformat='%N %F %n %{end}' --kinds-c++=f --languages=C++ --fields=+ne 2>/dev/null |
  awk '$4 != "" && $4 >= $3 { printf "%5d %s:%d %s\n", $4 - $3 + 1, $2, $3, $1 }' |
  sort -rn | head -n "$n"
for cls in "$@"; do
  hdr=$(grep -rlE "^class $cls\b" vehicle gateway ground shared | head -n 1)
  [[ -n "$hdr" ]] || { echo "class $cls: not found" >&2; exit 2; }
  # Members are the trailing-underscore declarations in the class's header.
  members=$(grep -cE '^\s+[A-Za-z_:<>, ]+[ *&]+[a-z0-9_]+_(\s*[{=;].*)?$' "$hdr" || true)
  bools=$(grep -cE '^\s+bool\s+[a-z0-9_]+_(\s*[{=;].*)?$' "$hdr" || true)
  echo
  echo "## $cls ($hdr): $members data members, $bools bool flags"
done
