#!/usr/bin/env python3
"""Summarise alternating stalkdem / LIGGGHTS benchmark runs (run_bench.sh writes the inputs).

--stalkdem-screen: appended stdout of the stalkdem runs ("stalkdem: N steps in T s wall,
  R particle-steps/s, ..." once per run); --liggghts-screen: appended LIGGGHTS screen output
  ("Loop time of T on P procs for N steps with M atoms" once per run); --*-time: appended
  /usr/bin/time -f "%e %U %S" lines (wall, user, system seconds), one per run.
Prints medians and min-max of each program's own loop rate (particle-steps/s) and of the
whole-process wall time, and the stalkdem/LIGGGHTS ratios (of medians, and the median of the
per-pair ratios, runs paired in order).
"""
import argparse
import re
import statistics

SD = re.compile(r"stalkdem: (\d+) steps in ([0-9.eE+-]+) s wall, ([0-9.eE+-]+) particle-steps/s")
LG = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def med_range(xs):
    return "%.4g (%.4g-%.4g)" % (statistics.median(xs), min(xs), max(xs))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stalkdem-screen", required=True)
    ap.add_argument("--liggghts-screen", required=True)
    ap.add_argument("--stalkdem-time")
    ap.add_argument("--liggghts-time")
    ap.add_argument("--particles", type=int, default=0)
    a = ap.parse_args()
    sd = [float(m.group(3)) for m in SD.finditer(open(a.stalkdem_screen).read())]
    lg = [int(m.group(4)) * int(m.group(3)) / float(m.group(1)) / int(m.group(2))
          for m in LG.finditer(open(a.liggghts_screen, errors="replace").read())]
    n = min(len(sd), len(lg))
    print("runs: stalkdem %d, LIGGGHTS %d" % (len(sd), len(lg)))
    if n == 0:
        return
    print("loop rate, particle-steps/s per core, median (min-max):")
    print("  stalkdem  %s" % med_range(sd))
    print("  LIGGGHTS  %s" % med_range(lg))
    print("  ratio stalkdem/LIGGGHTS: of medians %.3f; median of per-pair ratios %.3f (%.3f-%.3f)"
          % (statistics.median(sd) / statistics.median(lg),
             statistics.median([s / l for s, l in zip(sd, lg)]),
             min(s / l for s, l in zip(sd, lg)), max(s / l for s, l in zip(sd, lg))))
    if a.stalkdem_time and a.liggghts_time:
        ts = [float(l.split()[0]) for l in open(a.stalkdem_time) if l.strip()]
        tl = [float(l.split()[0]) for l in open(a.liggghts_time) if l.strip()]
        m = min(len(ts), len(tl))
        print("whole-process wall seconds (start-up, set-up and loop), median (min-max):")
        print("  stalkdem  %s" % med_range(ts))
        print("  LIGGGHTS  %s" % med_range(tl))
        if m:
            print("  ratio stalkdem/LIGGGHTS wall: median of per-pair ratios %.3f (%.3f-%.3f)"
                  % (statistics.median([x / y for x, y in zip(ts, tl)]),
                     min(x / y for x, y in zip(ts, tl)), max(x / y for x, y in zip(ts, tl))))


if __name__ == "__main__":
    main()
