#!/usr/bin/env bash
# Formats the C++ sources with the repository's .clang-format (clang-format 14, Debian 12's;
# another version may lay lines out differently).
#   tools/format.sh           rewrite the files in place
#   tools/format.sh --check   list the files that differ and exit 1 if any (CI runs this)
set -euo pipefail
cd "$(dirname "$0")/.."

check=0
for arg in "$@"; do
  case "$arg" in
    --check) check=1 ;;
    *) echo "tools/format.sh: unknown option '$arg' (use --check or nothing)" >&2; exit 2 ;;
  esac
done

cf=""
for c in clang-format-14 clang-format; do command -v "$c" >/dev/null && { cf=$c; break; }; done
[ -n "$cf" ] || { echo "tools/format.sh: clang-format not found; install Debian's clang-format (tools/setup.sh does)" >&2; exit 2; }

mapfile -t files < <(git ls-files '*.h' '*.cpp')
if ((check)); then
  # --dry-run -Werror: one warning per line that would change, and exit 1 if any.
  log=$(mktemp)
  trap 'rm -f "$log"' EXIT
  if ! "$cf" --style=file --dry-run -Werror "${files[@]}" 2>"$log"; then
    sed -n 's/^\([^: ]*\):[0-9]*:[0-9]*: .*/not formatted: \1/p' "$log" | sort -u >&2
    echo "tools/format.sh: some files differ from .clang-format; run bash tools/format.sh" >&2
    exit 1
  fi
  echo "format: ${#files[@]} files match .clang-format"
else
  "$cf" --style=file -i "${files[@]}"
fi
