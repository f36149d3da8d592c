#!/usr/bin/env bash
# The committed fixture STL files are exactly what the generator writes: `stalkdem geometry`
# regenerates runs/geometry/fixtures.toml into a temporary folder and every file is compared
# byte for byte (cmp) with runs/geometry/*.stl. Fails when a file differs, when a committed
# file is not generated, or when a generated file is not committed. Also: --only writes just
# that fixture's files, one "wrote" line per file, and a bad key is an input error (exit 2)
# naming the deck's file:line and the dotted key, with nothing written.
# Usage: geometry_regen.sh STALKDEM SOURCE_DIR
set -u
exe="$1"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
deck="$src/runs/geometry/fixtures.toml"
failures=0
fail()
{
    echo "FAIL: $*"
    failures=$((failures + 1))
}

if ! "$exe" geometry "$deck" --out-dir "$tmp/all" >"$tmp/stdout" 2>"$tmp/stderr"; then
    cat "$tmp/stderr"
    fail "stalkdem geometry exited non-zero"
fi
cat "$tmp/stdout"

committed=$(cd "$src/runs/geometry" && ls -1 ./*.stl 2>/dev/null | sed 's|^\./||' | sort)
generated=$(cd "$tmp/all" 2>/dev/null && ls -1 ./*.stl 2>/dev/null | sed 's|^\./||' | sort)
[ -n "$committed" ] || fail "no STL file committed under runs/geometry/"
for f in $committed; do
    if [ ! -f "$tmp/all/$f" ]; then
        fail "$f is committed but not generated"
    elif ! cmp -s "$src/runs/geometry/$f" "$tmp/all/$f"; then
        fail "$f differs from the regenerated file: $(cmp "$src/runs/geometry/$f" "$tmp/all/$f" 2>&1 | head -1)"
    else
        echo "ok   $f ($(wc -c <"$tmp/all/$f") bytes)"
    fi
done
for f in $generated; do
    [ -f "$src/runs/geometry/$f" ] || fail "$f is generated but not committed under runs/geometry/"
done
lines=$(grep -c '^wrote ' "$tmp/stdout")
[ "$lines" -eq "$(echo "$generated" | wc -w)" ] || fail "$lines 'wrote' lines for $(echo "$generated" | wc -w) files"

# --only: just the bending fixture's three files.
"$exe" geometry "$deck" --out-dir "$tmp/only" --only bending >"$tmp/stdout" 2>"$tmp/stderr" ||
    fail "--only bending exited non-zero: $(cat "$tmp/stderr")"
only=$(cd "$tmp/only" 2>/dev/null && ls -1 | tr '\n' ' ')
[ "$only" = "bending_press.stl bending_support_left.stl bending_support_right.stl " ] ||
    fail "--only bending wrote '$only'"

# A misspelt key: exit 2, "<file>:<line>: key 'bending.spn'", no output folder.
line=$(grep -n '^span = ' "$deck" | cut -d: -f1)
sed "${line}s/^span = /spn = /" "$deck" >"$tmp/bad.toml"
"$exe" geometry "$tmp/bad.toml" --out-dir "$tmp/bad_out" >/dev/null 2>"$tmp/stderr"
rc=$?
[ "$rc" -eq 2 ] || fail "bad key: exit $rc, expected 2"
grep -qF "$tmp/bad.toml:$line: key 'bending.spn'" "$tmp/stderr" ||
    fail "bad key: message lacks \"$tmp/bad.toml:$line: key 'bending.spn'\": $(head -1 "$tmp/stderr")"
[ ! -e "$tmp/bad_out" ] || fail "bad key: the output folder was created"

if [ "$failures" -ne 0 ]; then
    echo "$failures failure(s)"
    exit 1
fi
echo "all fixture files regenerate bit-identically"
