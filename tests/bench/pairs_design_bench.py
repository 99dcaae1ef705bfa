#!/usr/bin/python3
"""Design time against the number of pairs and the communication graph (issue 16).

`dofc design SCENARIO --json` for 32 and 64 pairs on a chain (2 masses per pair) and on the
FE plate of deploy/scenarios/plate32 (364 DOF), with the communication graphs decentralized,
neighbors:1, neighbors:2 and full. Baseline, in the same run and on the same structure and
stations: the full law's design (the closed form C = Theta^-T Lambda* Theta^-1), so the ratio
is what restricting the gains to a graph (the ADMM semidefinite fit) costs on top of it.
Each case is run --repeat times, interleaved over the graphs; the figures are medians of the
process wall time, its user + system CPU (os.wait4) and dofc's own `timing_s` (modal, total).

    /usr/bin/python3 tests/bench/pairs_design_bench.py --dofc build/nodes/dofc/dofc \
        [--repeat 3] [--json-out tests/bench/results/pairs_design_bench.json]

Prints a markdown table; writes every run to the JSON file. No timing is asserted anywhere.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
PLATE = ROOT / "deploy" / "scenarios" / "plate32"
GRAPHS = ["decentralized", "neighbors:1", "neighbors:2", "full"]


def scenario(structure: str, pairs: int, graph: str) -> str:
    damping = ", ".join(["0.03"] * pairs)
    return (f'name: "pairs_design_bench"\nstructure {{\n{structure}\n  modal_damping: 0.005\n}}\n'
            f"pairs {{ place: {pairs} criterion: CONDITIONING }}\n"
            f'design {{ added_damping: [{damping}] communication: "{graph}" }}\n'
            "initial { thesis_step: true }\nrun { mode: LOCKSTEP rate_hz: 100 duration_s: 1 }\n")


def structures() -> list[tuple[str, int, str]]:
    """(label, pairs, structure block): chains of 2 masses per pair and the showcase plate."""
    out = []
    for pairs in (32, 64):
        out.append((f"chain {2 * pairs} masses", pairs,
                    f"  chain {{ dof: {2 * pairs} masses: [1] springs: [100] "
                    "boundary: FIXED_FIXED }"))
    for pairs in (32, 64):
        out.append(("FE plate 364 DOF", pairs,
                    f'  matrix_market {{ mass: "{PLATE / "M.mtx"}" '
                    f'stiffness: "{PLATE / "K.mtx"}" }}'))
    return out


def run_design(dofc: str, path: Path) -> dict:
    # One child at a time: the children's rusage delta is this child's CPU.
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run([dofc, "design", str(path), "--json"], capture_output=True, text=True,
                       timeout=1800)
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    out, err = p.stdout, p.stderr
    r = {"exit_code": p.returncode, "wall_s": round(wall, 4),
         "cpu_s": round(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime, 4)}
    if p.returncode != 0:
        r["error"] = err.strip().splitlines()[-1] if err.strip() else f"exit {p.returncode}"
        return r
    j = json.loads(out)
    r["timing_s"] = j.get("timing_s")
    comm = j.get("communication") or {}
    r["messages_per_step"] = comm.get("messages_per_step")
    return r


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dofc", default=str(ROOT / "build" / "nodes" / "dofc" / "dofc"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json-out", default=str(HERE / "results" / "pairs_design_bench.json"))
    a = ap.parse_args()
    if not os.access(a.dofc, os.X_OK):
        print(f"pairs_design_bench: no dofc binary at {a.dofc}", file=sys.stderr)
        return 2
    result = {"date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "dofc": a.dofc,
              "loadavg_at_start": list(os.getloadavg()), "cases": []}
    lines = ["| structure | pairs | graph | messages/step | wall [s] | CPU [s] | dofc total "
             "[s] | ratio to full (wall) |", "|---|---|---|---|---|---|---|---|"]
    ok = True
    with tempfile.TemporaryDirectory(prefix="dofc-pairs-design-") as tmp:
        for label, pairs, block in structures():
            runs: dict[str, list[dict]] = {g: [] for g in GRAPHS}
            for rep in range(a.repeat):
                order = GRAPHS if rep % 2 == 0 else list(reversed(GRAPHS))
                for g in order:
                    path = Path(tmp) / f"s_{pairs}_{g.replace(':', '')}.pbtxt"
                    path.write_text(scenario(block, pairs, g))
                    runs[g].append(run_design(a.dofc, path))
            med = {}
            for g in GRAPHS:
                good = [r for r in runs[g] if "error" not in r]
                if not good:
                    ok = False
                    med[g] = {"error": runs[g][0].get("error")}
                    continue
                med[g] = {
                    "wall_s": statistics.median(r["wall_s"] for r in good),
                    "cpu_s": statistics.median(r.get("cpu_s", float("nan")) for r in good),
                    "dofc_total_s": statistics.median(
                        (r.get("timing_s") or {}).get("total", float("nan")) for r in good),
                    "messages_per_step": good[0].get("messages_per_step"),
                }
            result["cases"].append({"structure": label, "pairs": pairs, "runs": runs,
                                    "median": med})
            full = med.get("full", {}).get("wall_s")
            for g in GRAPHS:
                m = med[g]
                if "error" in m:
                    lines.append(f"| {label} | {pairs} | {g} | error: {m['error']} |||||")
                    continue
                ratio = f"{m['wall_s'] / full:.2f}" if full else "–"
                lines.append(f"| {label} | {pairs} | {g} | {m['messages_per_step']} | "
                             f"{m['wall_s']:.2f} | {m['cpu_s']:.2f} | {m['dofc_total_s']:.2f} | "
                             f"{ratio} |")
            print(lines[-1], file=sys.stderr, flush=True)
    result["loadavg_at_end"] = list(os.getloadavg())
    result["markdown"] = "\n".join(lines) + "\n"
    Path(a.json_out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json_out).write_text(json.dumps(result, indent=1) + "\n")
    print(result["markdown"])
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
