#!/usr/bin/env bash
# Fails when a C++ file under src/, tests/ (or, once they fill, mesh_io/, decomposition/) is
# not formatted with the repository's .clang-format.
set -u
cd "$1" || exit 1
command -v clang-format >/dev/null || { echo "clang-format not installed (runs/setup.sh installs it)"; exit 1; }
files=$(git ls-files '*.cpp' '*.hpp' 2>/dev/null || find src tests -name '*.[ch]pp')
[ -n "$files" ] || { echo "no C++ files found"; exit 1; }
bad=$(for f in $files; do clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || echo "$f"; done)
if [ -n "$bad" ]; then echo "not clang-formatted:"; echo "$bad"; exit 1; fi
echo "$(echo "$files" | wc -w) files formatted"
