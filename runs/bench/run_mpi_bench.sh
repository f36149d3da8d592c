#!/bin/sh
# Parallel efficiency on this machine: the pile (pile.toml, 20,480 spheres) and the bonded
# lattice (bonded_lattice.toml, 10,000 spheres, 117,786 bonds) on 1 and on 2 MPI ranks, run in
# alternation REPS times after one untimed warm-up pair. Prints, per case and rank count, the
# median particle-steps/s of the step loop (summary.json), the median share of the loop spent in
# communication (ghost updates, migration and reductions, including the waits, on the busiest
# rank: summary.json communication_seconds_max / wall_seconds), and the parallel efficiency
# E = rate(2 ranks) / (2 x rate(1 rank)) from the medians and per pair. See README.md.
#
#   sh runs/bench/run_mpi_bench.sh                      # 5 pairs per case
#   REPS=7 PILE_STEPS=2000 LATTICE_STEPS=1000 sh runs/bench/run_mpi_bench.sh
# Variables: STALKDEM (default <repo>/build/stalkdem), MPIEXEC (default "mpiexec
#            --allow-run-as-root"), OUT (default <repo>/build/bench_mpi), REPS (5),
#            PILE_STEPS (2000), LATTICE_STEPS (1000).
set -eu
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
STALKDEM=${STALKDEM:-$ROOT/build/stalkdem}
MPIEXEC=${MPIEXEC:-mpiexec --allow-run-as-root}
OUT=${OUT:-$ROOT/build/bench_mpi}
REPS=${REPS:-5}
PILE_STEPS=${PILE_STEPS:-2000}
LATTICE_STEPS=${LATTICE_STEPS:-1000}

mkdir -p "$OUT"
python3 "$HERE/make_pile.py" "$OUT" > /dev/null
: > "$OUT/results.txt"

run() { # case ranks rep
    case "$1" in
    pile) deck="$HERE/pile.toml"
          extra="--set simulation.steps=$PILE_STEPS --set particle_file.0.path=$OUT/pile_particles.csv" ;;
    lattice) deck="$HERE/bonded_lattice.toml"; extra="--set simulation.steps=$LATTICE_STEPS" ;;
    esac
    dir="$OUT/$1_n$2"
    # shellcheck disable=SC2086
    $MPIEXEC -n "$2" "$STALKDEM" run "$deck" --quiet --out "$dir" $extra > /dev/null
    /usr/bin/python3 - "$dir/summary.json" "$1" "$2" "$3" >> "$OUT/results.txt" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(sys.argv[2], sys.argv[3], sys.argv[4], s["particle_steps_per_second"],
      s["communication_seconds_max"] / s["wall_seconds"])
PY
}

for c in pile lattice; do
    echo "== $c: warm-up pair (not counted)"
    run "$c" 1 0 && run "$c" 2 0
    i=1
    while [ "$i" -le "$REPS" ]; do
        echo "== $c: pair $i of $REPS"
        run "$c" 1 "$i"
        run "$c" 2 "$i"
        i=$((i + 1))
    done
done

/usr/bin/python3 - "$OUT/results.txt" <<'PY'
import statistics as st, sys
rows = [l.split() for l in open(sys.argv[1])]
for case in ("pile", "lattice"):
    r1 = {int(r[2]): float(r[3]) for r in rows if r[0] == case and r[1] == "1" and r[2] != "0"}
    r2 = {int(r[2]): float(r[3]) for r in rows if r[0] == case and r[1] == "2" and r[2] != "0"}
    c2 = [float(r[4]) for r in rows if r[0] == case and r[1] == "2" and r[2] != "0"]
    if not r1 or not r2:
        continue
    m1, m2 = st.median(r1.values()), st.median(r2.values())
    pair = [r2[k] / (2 * r1[k]) for k in r1 if k in r2]
    print(f"{case}: 1 rank {m1:.4g} particle-steps/s, 2 ranks {m2:.4g} "
          f"({m2 / 2:.4g} per core); efficiency {m2 / (2 * m1):.3f} of medians, per pair "
          f"median {st.median(pair):.3f} (range {min(pair):.3f}-{max(pair):.3f}); "
          f"communication {100 * st.median(c2):.1f} % of the 2-rank loop "
          f"(range {100 * min(c2):.1f}-{100 * max(c2):.1f} %), {len(pair)} pairs")
PY
