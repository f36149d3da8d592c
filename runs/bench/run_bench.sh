#!/bin/sh
# Pile benchmark: stalkdem (pile.toml) and LIGGGHTS 3.8 (in.pile) on the same 20,480 spheres,
# run one after the other REPS times (alternating, after one untimed warm-up pair), each on one
# core. Prints, for both: the whole-process wall time (/usr/bin/time) and each program's own
# loop rate (stalkdem summary line / summary.json; LIGGGHTS "Loop time"), medians and ranges,
# and the stalkdem/LIGGGHTS ratio. See README.md.
#
#   sh runs/bench/run_bench.sh            # 5 alternating pairs, 4000 steps
#   REPS=7 NSTEPS=2000 sh runs/bench/run_bench.sh
# Variables: STALKDEM (default <repo>/build/stalkdem), LIGGGHTS (default liggghts),
#            OUT (default <repo>/build/bench), REPS (5), NSTEPS (4000).
set -eu
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
STALKDEM=${STALKDEM:-$ROOT/build/stalkdem}
LIGGGHTS=${LIGGGHTS:-liggghts}
OUT=${OUT:-$ROOT/build/bench}
REPS=${REPS:-5}
NSTEPS=${NSTEPS:-4000}

mkdir -p "$OUT"
python3 "$HERE/make_pile.py" "$OUT"
XHI=$(awk '$1 == "xhi" {print $2}' "$OUT/pile_box.txt")
YHI=$(awk '$1 == "yhi" {print $2}' "$OUT/pile_box.txt")
rm -f "$OUT/stalkdem.screen" "$OUT/liggghts.screen" "$OUT/stalkdem.time" "$OUT/liggghts.time"

run_stalkdem() {
    /usr/bin/time -f "%e %U %S" -a -o "$1" "$STALKDEM" run "$HERE/pile.toml" --quiet \
        --out "$OUT/stalkdem_run" --set "simulation.steps=$NSTEPS" \
        --set "particle_file.0.path=$OUT/pile_particles.csv" >> "$2" 2>&1
}
run_liggghts() {
    # LIGGGHTS 3.8 writes its screen output to stdout; its log goes to log.pile
    (cd "$OUT" && /usr/bin/time -f "%e %U %S" -a -o "$1" "$LIGGGHTS" -in "$HERE/in.pile" \
        -var data "$OUT/pile.data" -var nsteps "$NSTEPS" -var xhi "$XHI" -var yhi "$YHI" \
        -log "$OUT/log.pile" >> "$2" 2>&1)
}

echo "== warm-up pair (not counted)"
run_stalkdem /dev/null /dev/null
run_liggghts /dev/null /dev/null
for r in $(seq 1 "$REPS"); do
    echo "== pair $r of $REPS"
    run_stalkdem "$OUT/stalkdem.time" "$OUT/stalkdem.screen"
    run_liggghts "$OUT/liggghts.time" "$OUT/liggghts.screen"
done
python3 "$HERE/summarize.py" --stalkdem-screen "$OUT/stalkdem.screen" \
    --liggghts-screen "$OUT/liggghts.screen" --stalkdem-time "$OUT/stalkdem.time" \
    --liggghts-time "$OUT/liggghts.time" --particles "$(awk '$1 == "particles" {print $2}' "$OUT/pile_box.txt")"
