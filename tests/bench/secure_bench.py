#!/usr/bin/python3
"""DDS Security and network-namespace overhead of the testbed loop (issue 7's benchmark, and the
scale-out line of the benchmark suite). Not a test: CTest does not know it.

    /usr/bin/python3 tests/bench/secure_bench.py --dofc build/nodes/dofc/dofc [--repeat 5]

For every rate in --rates (default 200, 1000 Hz) the same realtime run (thesis Example 2.1:
n = 2 pairs, --steps steps) is flown in four variants, interleaved round by round so that the
machine's noise falls on all of them alike:

  loopback        all nodes on 127.0.0.1 (the baseline)
  loopback+sec    the same with `--secure DIR` (DDS Security: authentication, access control,
                  commands / plant state / gains encrypted, the rest signed)
  netns           every node in its own network namespace, veth to a bridge (needs root)
  netns+sec       both

Each run's report.json gives the plant's loop latency (sensor samples of step k published ->
command of step k received; three DDS hops) p50/p99 and the deadline misses (late / (steps n)).
The table shows, per variant, the median over the rounds of each figure and its ratio to the
loopback baseline of the same rate. Output: markdown on stdout, JSON to --json-out.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile

SCENARIO = """name: "secure-bench"
structure {
  chain { dof: 10 masses: [1] springs: [10] boundary: FIXED_FIXED }
  modal_damping: 0.005
}
pairs { stations: [2, 9] }
design { added_damping: [0.05, 0.025] }
initial { thesis_step: true }
run { mode: REALTIME rate_hz: %(rate)s duration_s: %(duration)s }
recording { disabled: true }
"""

# name, extra flags of `dofc testbed run`, secure, needs root
VARIANTS = [
    ("loopback", [], False, False),
    ("loopback+sec", [], True, False),
    ("netns", ["--hosts", "netns"], False, True),
    ("netns+sec", ["--hosts", "netns"], True, True),
]


def run_case(dofc: str, work: str, name: str, rate: int, steps: int, flags: list[str],
             secure_dir: str | None) -> dict:
    scenario = os.path.join(work, f"s{rate}.pbtxt")
    if not os.path.exists(scenario):
        with open(scenario, "w") as f:
            f.write(SCENARIO % {"rate": rate, "duration": steps / rate})
    out = tempfile.mkdtemp(prefix=f"{name}-{rate}-", dir=work)
    args = [dofc, "testbed", "run", scenario, "--out", out, "-q"] + flags
    if secure_dir:
        args += ["--secure", secure_dir]
    p = subprocess.run(args, capture_output=True, text=True, timeout=300)
    if p.returncode != 0:
        return {"error": f"exit {p.returncode}: {p.stderr.strip()[-400:]}"}
    with open(os.path.join(out, "report.json")) as f:
        r = json.load(f)
    loop = r["loop"]
    n = len(r["stations"])
    return {
        "p50_us": loop["latency_us"]["p50"],
        "p99_us": loop["latency_us"]["p99"],
        "late": loop["late"],
        "miss": loop["late"] / (loop["steps"] * n),
        "energy_final": r["energy"]["final"],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dofc", required=True)
    ap.add_argument("--rates", default="200,1000")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json-out", default=os.path.join(os.path.dirname(__file__), "results",
                                                       "secure_bench.json"))
    a = ap.parse_args()
    root = os.geteuid() == 0
    work = tempfile.mkdtemp(prefix="dofc-secure-bench-")
    sec = os.path.join(work, "sec")
    subprocess.run([a.dofc, "security", "init", sec, "--stations", "2,9"], check=True,
                   capture_output=True)
    rates = [int(x) for x in a.rates.split(",") if x]
    results: dict = {}
    for rnd in range(a.repeat):
        for rate in rates:
            for name, flags, secure, needs_root in VARIANTS:
                if needs_root and not root:
                    continue
                res = run_case(a.dofc, work, name, rate, a.steps, flags, sec if secure else None)
                results.setdefault(f"{rate}", {}).setdefault(name, []).append(res)
                print(f"round {rnd + 1} {rate} Hz {name}: {res}", file=sys.stderr)
    table = []
    lines = ["| rate | variant | p50 [us] | p99 [us] | deadline misses | p50 / loopback | "
             "p99 / loopback |", "|---|---|---|---|---|---|---|"]
    for rate in rates:
        base = None
        for name, _, _, needs_root in VARIANTS:
            runs = [r for r in results.get(f"{rate}", {}).get(name, []) if "error" not in r]
            if not runs:
                if needs_root and not root:
                    lines.append(f"| {rate} Hz | {name} | not run (needs root) | | | | |")
                continue
            med = {k: statistics.median(r[k] for r in runs) for k in ("p50_us", "p99_us", "miss")}
            if name == "loopback":
                base = med
            row = {"rate_hz": rate, "variant": name, "runs": len(runs), **med}
            if base:
                row["p50_ratio"] = med["p50_us"] / base["p50_us"]
                row["p99_ratio"] = med["p99_us"] / base["p99_us"]
            table.append(row)
            lines.append(
                f"| {rate} Hz | {name} | {med['p50_us']:.0f} | {med['p99_us']:.0f} | "
                f"{100 * med['miss']:.2f} % | {row.get('p50_ratio', float('nan')):.2f} | "
                f"{row.get('p99_ratio', float('nan')):.2f} |")
    md = "\n".join(lines)
    print(md)
    doc = {
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"nproc": os.cpu_count(), "kernel": platform.release(),
                    "loadavg_end": os.getloadavg()},
        "steps": a.steps, "repeat": a.repeat, "table": table, "runs": results, "markdown": md,
    }
    os.makedirs(os.path.dirname(a.json_out), exist_ok=True)
    with open(a.json_out, "w") as f:
        json.dump(doc, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
