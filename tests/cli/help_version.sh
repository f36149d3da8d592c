#!/usr/bin/env bash
# --help and --version exit 0; --version prints "stalkdem <project version>" with the version
# read here from the top-level CMakeLists.txt; subcommand help lists the documented options;
# a missing or unknown subcommand is a usage error (non-zero).
# Usage: help_version.sh STALKDEM SOURCE_DIR
set -u
exe="$1"
src="$2"
failures=0
fail()
{
    echo "FAIL: $*"
    failures=$((failures + 1))
}
want_version=$(sed -nE 's/^project\(stalkdem VERSION ([0-9.]+).*/\1/p' "$src/CMakeLists.txt")
[ -n "$want_version" ] || fail "cannot read the project version from $src/CMakeLists.txt"

out=$("$exe" --version 2>&1)
rc=$?
[ "$rc" -eq 0 ] || fail "--version exited $rc"
[ "$out" = "stalkdem $want_version" ] || fail "--version printed '$out', want 'stalkdem $want_version'"
echo "--version: $out (exit $rc)"

out=$("$exe" --help 2>&1)
rc=$?
[ "$rc" -eq 0 ] || fail "--help exited $rc"
for word in run check --version; do
    grep -qF -- "$word" <<<"$out" || fail "--help does not mention '$word'"
done

out=$("$exe" run --help 2>&1)
rc=$?
[ "$rc" -eq 0 ] || fail "run --help exited $rc"
for word in --out --set --allow-unsafe-dt --quiet; do
    grep -qF -- "$word" <<<"$out" || fail "run --help does not mention '$word'"
done
out=$("$exe" check --help 2>&1)
rc=$?
[ "$rc" -eq 0 ] || fail "check --help exited $rc"
for word in --set --allow-unsafe-dt; do
    grep -qF -- "$word" <<<"$out" || fail "check --help does not mention '$word'"
done

"$exe" >/dev/null 2>&1 && fail "no subcommand exited 0"
"$exe" frobnicate >/dev/null 2>&1 && fail "unknown subcommand exited 0"
"$exe" check >/dev/null 2>&1 && fail "check without a deck exited 0"
"$exe" check "$src/runs/demo/beam_impact.toml" --no-such-option >/dev/null 2>&1 &&
    fail "unknown option exited 0"

if [ "$failures" -ne 0 ]; then
    echo "$failures failure(s)"
    exit 1
fi
echo "help and version ok"
