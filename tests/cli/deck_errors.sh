#!/usr/bin/env bash
# Deck validation through the real executable: every bad deck is an input error (exit 2)
# whose message names "<file>:<line>" with the right line and the dotted key, and `run`
# writes nothing (the output folder is not created).
# Each case edits one line of a copy of runs/demo/beam_impact.toml; the expected line number
# is found here by the editing helper, independently of the program.
# Usage: deck_errors.sh STALKDEM SOURCE_DIR
set -u
exe="$1"
src="$2"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
demo="$src/runs/demo/beam_impact.toml"
failures=0

# mutate MODE NTH REGEX TEXT: writes $tmp/deck.toml from the demo deck, changing the NTH line
# (1-based) that matches REGEX: replace it with TEXT, insert TEXT after it, or delete it.
# Prints the line number of the changed (inserted, deleted) line.
mutate()
{
    /usr/bin/python3 - "$demo" "$tmp/deck.toml" "$@" <<'EOF'
import re, sys
src, dst, mode, nth, regex, text = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5], sys.argv[6]
lines = open(src).read().split("\n")
hits = [i for i, l in enumerate(lines) if re.search(regex, l)]
if len(hits) < nth:
    sys.exit("mutate: pattern %r matched %d lines, wanted #%d" % (regex, len(hits), nth))
i = hits[nth - 1]
if mode == "replace":
    lines[i] = text
elif mode == "insert_after":
    lines.insert(i + 1, text)
    i += 1
elif mode == "delete":
    del lines[i]
else:
    sys.exit("mutate: unknown mode " + mode)
open(dst, "w").write("\n".join(lines))
print(i + 1)
EOF
}

# header_line NTH REGEX: line number of the NTH line of the demo deck matching REGEX.
header_line()
{
    grep -nE "$2" "$demo" | sed -n "${1}p" | cut -d: -f1
}

# expect_error NAME LINE KEY [extra args]: runs `run` and `check` on $tmp/deck.toml.
expect_error()
{
    local name="$1" line="$2" key="$3"
    shift 3
    local deck="$tmp/deck.toml" out="$tmp/out_$name"
    local want_at="$deck:$line: key '$key'"
    "$exe" run "$deck" --out "$out" --quiet "$@" >"$tmp/stdout" 2>"$tmp/stderr"
    local rc=$?
    local ok=1
    if [ "$rc" -ne 2 ]; then
        echo "FAIL [$name] run: exit $rc, expected 2"
        ok=0
    fi
    if ! grep -qF -- "$want_at" "$tmp/stderr"; then
        echo "FAIL [$name] run: message lacks \"$want_at\""
        ok=0
    fi
    if [ -e "$out" ]; then
        echo "FAIL [$name] run: output folder $out was created"
        ok=0
    fi
    "$exe" check "$deck" "$@" >"$tmp/stdout" 2>"$tmp/stderr_check"
    rc=$?
    if [ "$rc" -ne 2 ] || ! grep -qF -- "$want_at" "$tmp/stderr_check"; then
        echo "FAIL [$name] check: exit $rc (expected 2) or message lacks \"$want_at\""
        ok=0
    fi
    if [ "$ok" -eq 1 ]; then
        echo "ok   [$name] $(head -1 "$tmp/stderr")"
    else
        echo "     stderr was:"
        sed 's/^/     | /' "$tmp/stderr"
        failures=$((failures + 1))
    fi
}

# The unmodified deck must pass, or every case below would pass for the wrong reason.
cp "$demo" "$tmp/deck.toml"
if ! "$exe" check "$tmp/deck.toml" >"$tmp/stdout" 2>"$tmp/stderr"; then
    echo "FAIL: the demo deck itself does not check:"
    cat "$tmp/stderr"
    exit 1
fi

# --- unknown keys
l=$(mutate insert_after 1 '^poisson_ratio' 'densty = 1000')
expect_error unknown_key_material "$l" 'materials[0].densty'
l=$(mutate insert_after 1 '^dt = ' 'dtt = 1e-6')
expect_error unknown_key_simulation "$l" 'simulation.dtt'
l=$(mutate replace 1 '^\[output\]' '[outptu]')
expect_error unknown_table "$l" 'outptu'
l=$(mutate insert_after 1 '^spacing = ' 'spaceing = "4 mm"')
expect_error unknown_key_lattice "$l" 'lattice[0].spaceing'

# --- wrong types
l=$(mutate replace 1 '^poisson_ratio' 'poisson_ratio = "0.3"')
expect_error string_for_number "$l" 'materials[0].poisson_ratio'
l=$(mutate replace 1 '^counts = ' 'counts = [30, 4, 4.0]')
expect_error float_in_counts "$l" 'lattice[0].counts'
l=$(mutate insert_after 1 '^dt = ' 'allow_unsafe_dt = 1')
expect_error integer_for_bool "$l" 'simulation.allow_unsafe_dt'
l=$(mutate replace 1 '^gravity = ' 'gravity = [0, -9.81]')
expect_error vector_of_two "$l" 'simulation.gravity'

# --- missing required keys: the message points at the table header
mutate delete 1 '^density = 1000' x >/dev/null
expect_error missing_density "$(header_line 1 '^\[\[materials\]\]')" 'materials[0].density'
mutate delete 1 '^restitution' x >/dev/null
expect_error missing_restitution "$(header_line 1 '^\[\[interactions\]\]')" 'interactions[0].restitution'
mutate delete 1 '^dt = ' x >/dev/null
expect_error missing_dt "$(header_line 1 '^\[simulation\]')" 'simulation.dt'
mutate delete 1 '^duration = ' x >/dev/null
expect_error neither_steps_nor_duration "$(header_line 1 '^\[simulation\]')" 'simulation'

# --- impossible values
l=$(mutate replace 1 '^radius = "2 mm"' 'radius = "-2 mm"')
expect_error negative_radius "$l" 'lattice[0].radius'
l=$(mutate replace 1 '^radius = "8 mm"' 'radius = -0.008')
expect_error negative_radius_particle "$l" 'particle[0].radius'
l=$(mutate replace 1 '^restitution' 'restitution = 0')
expect_error restitution_zero "$l" 'interactions[0].restitution'
l=$(mutate replace 2 '^restitution' 'restitution = 1.01')
expect_error restitution_above_one "$l" 'interactions[1].restitution'
l=$(mutate replace 1 '^poisson_ratio' 'poisson_ratio = 0.5')
expect_error poisson_half "$l" 'materials[0].poisson_ratio'
l=$(mutate replace 2 '^poisson_ratio' 'poisson_ratio = -1.0')
expect_error poisson_minus_one "$l" 'materials[1].poisson_ratio'
l=$(mutate replace 2 '^density' 'density = -7850')
expect_error negative_density "$l" 'materials[1].density'
l=$(mutate replace 1 '^youngs_modulus' 'youngs_modulus = 0')
expect_error zero_youngs_modulus "$l" 'materials[0].youngs_modulus'
l=$(mutate replace 1 '^dt = ' 'dt = 0')
expect_error zero_dt "$l" 'simulation.dt'
l=$(mutate insert_after 1 '^duration = ' 'steps = 100')
expect_error steps_and_duration "$l" 'simulation.steps'
l=$(mutate replace 1 '^friction' 'friction = -0.1')
expect_error negative_friction "$l" 'interactions[0].friction'
l=$(mutate replace 1 '^disk_radius' 'disk_radius = "0 mm"')
expect_error zero_disk_radius "$l" 'bonds[0].disk_radius'
l=$(mutate replace 1 '^contact_radius = ' 'contact_radius = "1 mm"')
expect_error contact_radius_below_radius "$l" 'bonding.contact_radius'
l=$(mutate replace 1 '^breakage|^contact_radius_after' 'contact_radius_after = "6 mm"
breakage = "sometimes"')
expect_error bad_choice "$((l + 1))" 'bonding.breakage'

# --- names and units
l=$(mutate replace 1 '^material = "lower_skin"' 'material = "lower_skn"')
expect_error unknown_material "$l" 'lattice[0].material'
l=$(mutate replace 1 '^materials = \["lower_skin", "steel"\]' 'materials = ["lower_skin", "stele"]')
expect_error unknown_material_pair "$l" 'interactions[1].materials'
l=$(mutate replace 1 '^spacing = ' 'spacing = "4 furlongs"')
expect_error bad_length_unit "$l" 'lattice[0].spacing'
l=$(mutate replace 1 '^skin = ' 'skin = "0.5"')
expect_error length_without_unit "$l" 'simulation.skin'
l=$(mutate replace 1 '^skin = ' 'skin = "nan mm"')
expect_error nan_length "$l" 'simulation.skin'

# --- probes
l=$(mutate replace 1 '^ids = \[285, 286\]' 'ids = [1, 999999]')
expect_error probe_unknown_id "$l" 'probes[1].ids'
l=$(mutate replace 1 '^ids = \[285, 286\]' 'ids = [1]')
expect_error probe_one_id_for_bond "$l" 'probes[1].ids'
l=$(mutate replace 1 '^ids = \[285, 286\]' 'ids = [3, 3]')
expect_error probe_same_id_twice "$l" 'probes[1].ids'
l=$(mutate replace 1 '^group = "impactor"' 'group = "hammer"')
# the particle's group is renamed, so the probe's and the motion's group are unknown; the
# [[motion]] table is read first
expect_error unknown_group "$(grep -n '^group = "impactor"' "$tmp/deck.toml" | head -1 | cut -d: -f1)" 'motion[2].group'
l=$(mutate replace 1 '^name = "impactor"' 'name = "impactor/x"')
expect_error probe_name_not_a_file_name "$l" 'probes[0].name'

# --- TOML syntax errors name the line too
l=$(mutate replace 1 '^friction' 'friction = = 0.5')
"$exe" run "$tmp/deck.toml" --out "$tmp/out_syntax" >/dev/null 2>"$tmp/stderr"
rc=$?
if [ "$rc" -ne 2 ] || ! grep -qF -- "$tmp/deck.toml:$l:" "$tmp/stderr" || [ -e "$tmp/out_syntax" ]; then
    echo "FAIL [toml_syntax] exit $rc (expected 2), want \"$tmp/deck.toml:$l:\", no output folder:"
    cat "$tmp/stderr"
    failures=$((failures + 1))
else
    echo "ok   [toml_syntax] $(head -1 "$tmp/stderr")"
fi

# --- a deck file that does not exist
"$exe" check "$tmp/no_such_deck.toml" >/dev/null 2>"$tmp/stderr"
rc=$?
if [ "$rc" -ne 2 ] || ! grep -qF -- "$tmp/no_such_deck.toml" "$tmp/stderr"; then
    echo "FAIL [missing_file] exit $rc (expected 2) or message lacks the file name"
    failures=$((failures + 1))
else
    echo "ok   [missing_file] $(head -1 "$tmp/stderr")"
fi

if [ "$failures" -ne 0 ]; then
    echo "$failures case(s) failed"
    exit 1
fi
echo "all deck error cases passed"
