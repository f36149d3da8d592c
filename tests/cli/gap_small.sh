#!/usr/bin/env bash
# The gap diagnosis end to end on its small campaign (impact and compression at nodes 2 and 6,
# three calibration parameters, effects rate and moisture): runs/gap/gap.py blind --small under
# mpiexec on 2 ranks (the simulations of a batch spread over the ranks, rank 0 writes) runs the
# signature simulations and seven synthetic twins; `stalkdem gap paper --small` diagnoses the
# paper's Table 2 with the same simulations. Checked: the reports exist; both moisture
# twins are named moisture, the pair's first named effect is moisture, and the two twins
# without an effect get no effect named; the rate twins get no effect named because the
# compression tests run at the rate's reference speed, so only the two impact energies see it
# and retuning the stiffnesses absorbs that (identifiability below 0.3): the refusal is the
# right answer in this scope. The paper's diagnosis writes a verdict and its crusher check.
# Usage: gap_small.sh STALKDEM SOURCE_DIR
set -eu
exe="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
mpi=(mpiexec --oversubscribe -n 2)
[ "$(id -u)" -eq 0 ] && mpi=(mpiexec --allow-run-as-root --oversubscribe -n 2)
STALKDEM="$exe" "${mpi[@]}" /usr/bin/python3 "$2/runs/gap/gap.py" blind --small --out "$out/blind" \
    --runs-dir "$out/runs" --jobs 1 > "$out/blind.log"
"$exe" gap paper --small --out "$out/paper" --runs-dir "$out/runs" --jobs 2 > "$out/paper.log"
for f in blind/blind_report.md blind/blind_summary.json blind/confusion.png \
         paper/gap_report.md paper/gap.json paper/z_heatmap.png; do
    test -s "$out/$f" || { echo "missing $f"; exit 1; }
done
/usr/bin/python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
cases = [json.loads(line) for line in open(f"{out}/blind/blind_cases.jsonl")]
fail = []
for c in cases:
    true, named = c["true"], c["named"]
    ident = {e["effect"]: e["identifiability"] for e in c["effects_table"]}
    if true == ["moisture"] and named[:1] != ["moisture"]:
        fail.append(f"moisture twin named {named}")
    if true == ["moisture", "rate"] and named[:1] != ["moisture"]:
        fail.append(f"moisture+rate twin named {named} first")
    if not true and named:
        fail.append(f"a twin without an effect was given {named}")
    if true == ["rate"]:
        if named:
            fail.append(f"rate named although the small scope cannot see it: {named}")
        if not ident["rate"] < 0.3:
            fail.append(f"rate identifiability {ident['rate']:.2f}, expected < 0.3")
    print(f"{'+'.join(true) or 'none':14} -> {c['status']}: {named}")
paper = json.load(open(f"{out}/paper/gap.json"))
print("paper:", paper["verdict"]["status"], paper["verdict"]["named"])
if "crusher" not in paper or not paper["crusher"]["feed_speed_needed"] > 0:
    fail.append("no crusher check in the paper's diagnosis")
if fail:
    print("FAIL:", *fail, sep="\n  ")
    sys.exit(1)
print("OK")
PY
