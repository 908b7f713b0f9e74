#!/usr/bin/env bash
# Checks that every C++ file of the tree is formatted by the root
# .clang-format (clang-format --dry-run -Werror); lists the files that are
# not and exits 1. Fix with `clang-format -i FILE`. CI runs it first.
set -euo pipefail
cd "$(dirname "$0")/.."
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files --cached --others --exclude-standard \
    '*.cpp' '*.cc' '*.h' '*.hpp')
else
  mapfile -t files < <(find . -path ./build -prune -o -path './build-*' -prune -o \
    \( -name '*.cpp' -o -name '*.cc' -o -name '*.h' -o -name '*.hpp' \) -print)
fi
# One clang-format call per batch of files; its diagnostics name the files.
out=$(printf '%s\0' "${files[@]}" | xargs -0 -n 64 clang-format --dry-run -Werror 2>&1 || true)
mapfile -t bad < <(printf '%s\n' "$out" | grep -E '^[^ ]+:[0-9]+:[0-9]+: error:' | cut -d: -f1 | sort -u)
if [ "${#bad[@]}" -gt 0 ]; then
  echo "clang-format: ${#bad[@]} of ${#files[@]} C++ files are not formatted:" >&2
  printf '  %s\n' "${bad[@]}" >&2
  echo "fix: clang-format -i <file> (clang-format $(clang-format --version | grep -o '[0-9][0-9.]*' | head -1))" >&2
  exit 1
fi
echo "clang-format: ${#files[@]} C++ files formatted"
