#!/usr/bin/env bash
# Checks that every C++ file the project tracks (and every new one) is formatted as .clang-format
# says (clang-format-14, from Debian); names each file that is not and exits 1.
# Fix with:  scripts/check-format.sh --fix
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
PIVOTAL_EXTRA_PACKAGES="clang-format-14 ${PIVOTAL_EXTRA_PACKAGES:-}" PIVOTAL_NO_TEST_PACKAGES=1 bash scripts/install-deps.sh
mapfile -t files < <(git ls-files --cached --others --exclude-standard '*.cpp' '*.h')
if [ "${1:-}" = "--fix" ]; then
  clang-format-14 -i "${files[@]}"
  exit 0
fi
# One clang-format run over every file; its first diagnostic per file names it.
mapfile -t bad < <(clang-format-14 --dry-run --Werror "${files[@]}" 2>&1 |
  sed -n -E 's/^(.+):[0-9]+:[0-9]+: (error|warning): code should be clang-formatted.*/\1/p' | sort -u)
if [ "${#bad[@]}" -gt 0 ]; then
  echo "format: ${#bad[@]} file(s) differ from .clang-format (scripts/check-format.sh --fix):" >&2
  printf '  %s\n' "${bad[@]}" >&2
  exit 1
fi
echo "format: ${#files[@]} files as .clang-format says"
