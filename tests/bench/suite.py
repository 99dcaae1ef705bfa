#!/usr/bin/python3
"""The whole benchmark suite of issue 8: one table, our figure vs a baseline of the same run.

Not a test (the smoke test `bench.smoke` runs it with --smoke --check and checks only the
table's shape). Run it through `tests/bench/run` (no arguments: builds, then the whole suite in a
few minutes) or directly on a built tree:

    /usr/bin/python3 tests/bench/suite.py --build-dir build [--smoke] [--lines 1,2,3]

Lines (each compares with a baseline measured in this run, on this machine):
1. one hop: dofc/measurement pair -> pair (tests/bench/hop_bench.cc, our transport, waitset)
   one-way p50/p99 vs ddsperf ping/pong, 48-byte samples, reliable keep-last 1, same rate.
2. whole loop, realtime: plant sample -> command at the plant for n = 2, 4, 8 at 200 Hz and
   1 kHz (loop_bench.run_testbed) vs 3 x ddsperf one-way at the same rate; deadline misses.
3. plant step vs N (dofc_plant_step_bench): Newmark (linear and cubic, the Jacobi path and the
   direct one interleaved at 1e5) and the modal propagator vs the memory traffic they need at
   the bandwidth of a STREAM-like triad of the same process.
4. design: dofc design vs SciPy (design_bench.py, one repeat): the whole process, the
   eigen-kernel (wall and CPU time) and the Matrix Market read (vs mmread), chains 1e4-1e6, a
   random chain and a 2-D plate (8 and 18 modes), dense chain and consistent-mass plate
   ~1000/2000 (all modes).
5. recorder: dofc record rate with zero loss (dofc_record_bench), MCAP writer vs dd.
6. scale-out: loop in network namespaces vs loopback, when `dofc testbed run --hosts netns`
   exists in the build; otherwise the row says "not measured" and why.

Writes OUT/suite.json (every raw figure plus the table) and OUT/suite.md (the table), OUT =
--out (default tests/bench/results; a temporary directory with --smoke unless given).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))
import loop_bench  # noqa: E402  (reused: ddsperf runner, testbed runner, machine info)

COLUMNS = ["line", "case", "ours", "baseline", "ratio", "goal", "verdict"]


def row(line: int, case: str, ours: str, baseline: str, ratio: float | None, goal: str,
        verdict: str, **raw) -> dict:
    return {"line": line, "case": case, "ours": ours, "baseline": baseline,
            "ratio": None if ratio is None or math.isnan(ratio) else round(ratio, 3),
            "goal": goal, "verdict": verdict, "raw": raw}


def verdict_max(ratio: float | None, goal: float) -> str:
    """Goal ratio <= goal."""
    if ratio is None or math.isnan(ratio):
        return "not measured"
    if ratio <= goal:
        return "met"
    return f"missed by {ratio / goal:.2f}x"


def verdict_min(value: float | None, goal: float) -> str:
    """Goal value >= goal."""
    if value is None or math.isnan(value):
        return "not measured"
    if value >= goal:
        return "met"
    return f"missed by {goal / value:.2f}x"


def log(msg: str) -> None:
    print(f"suite: {msg}", file=sys.stderr, flush=True)


def us(x: float | None) -> str:
    if x is None:
        return "n/a"
    return f"{x:.0f}" if x >= 100 else f"{x:.1f}"


# ----------------------------------------------------------------------------- line 1


def run_hop(exe: str, rate_hz: float, seconds: float, work: Path,
            extra: list[str] | None = None) -> dict:
    """Our hop: hop_bench pong + ping on a domain/partition of their own (`extra`: options of
    both, e.g. --listener)."""
    domain = random.randint(1, 200)
    partition = f"dofc-hop-{os.getpid()}-{random.getrandbits(32):08x}"
    count = int(seconds * rate_hz) if rate_hz > 0 else int(seconds * 20000)
    common = ["--domain", str(domain), "--partition", partition, *(extra or [])]
    pong_log = open(work / f"hop-pong-{rate_hz:g}.log", "w")
    pong = subprocess.Popen([exe, "pong", *common, "--seconds", str(seconds + 40)],
                            stdout=pong_log, stderr=subprocess.STDOUT)
    try:
        ping = subprocess.run([exe, "ping", *common, "--rate", str(rate_hz), "--count",
                               str(count), "--seconds", str(seconds + 25)],
                              capture_output=True, text=True, timeout=seconds + 60, check=False)
    finally:
        try:
            pong.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pong.kill()  # ours, by pid
            pong.wait(timeout=10)
        pong_log.close()
    if ping.returncode != 0:
        raise RuntimeError(f"hop_bench ping exited {ping.returncode}: {ping.stderr.strip()}")
    return json.loads(ping.stdout)


def median(xs: list[float]) -> float:
    v = sorted(xs)
    return v[len(v) // 2] if v else float("nan")


def line1(b: dict, a, work: Path) -> tuple[list[dict], dict]:
    """Rounds of (ddsperf listener, ddsperf waitset, ours) at 1 kHz, interleaved so that the
    machine's drift hits all three alike; each figure is the median over the rounds."""
    raw = {"rounds": []}
    for i in range(a.rounds):
        d_l = loop_bench.run_ddsperf("1000Hz", "listener", a.ddsperf_seconds, work)
        d_w = loop_bench.run_ddsperf("1000Hz", "waitset", a.ddsperf_seconds, work)
        ours = run_hop(b["hop"], 1000.0, a.ddsperf_seconds, work)
        ours_l = run_hop(b["hop"], 1000.0, a.ddsperf_seconds, work, ["--listener"])
        raw["rounds"].append({"ddsperf_listener": d_l, "ddsperf_waitset": d_w, "ours": ours,
                              "ours_listener": ours_l})
        log(f"line 1 round {i + 1}: ours one-way p50 {ours['one_way_us']['p50']:.1f} us, ddsperf "
            f"listener {d_l['rtt_us']['p50'] / 2:.1f} us, waitset {d_w['rtt_us']['p50'] / 2:.1f}")
    rows = []
    for q in ("p50", "p99"):
        o = median([r["ours"]["one_way_us"][q] for r in raw["rounds"]])
        for mode in ("listener", "waitset"):
            base = median([r[f"ddsperf_{mode}"]["rtt_us"][q] / 2 for r in raw["rounds"]])
            ratio = o / base if base else float("nan")
            listener = mode == "listener"
            rows.append(row(1, f"one hop 1 kHz one-way {q} vs ddsperf {mode} "
                               f"(median of {a.rounds})", f"{us(o)} us", f"{us(base)} us", ratio,
                            "<= 1.2" if listener else "(info: both wake a thread)",
                            verdict_max(ratio, 1.2) if listener else "", ours_us=o,
                            baseline_us=base))
    # What reacting in the receive thread would give our stack (the nodes use waitsets).
    for q in ("p50", "p99"):
        o = median([r["ours_listener"]["one_way_us"][q] for r in raw["rounds"]])
        base = median([r["ddsperf_listener"]["rtt_us"][q] / 2 for r in raw["rounds"]])
        rows.append(row(1, f"one hop 1 kHz one-way {q}, hop_bench --listener (not what the nodes "
                           f"do) vs ddsperf listener", f"{us(o)} us", f"{us(base)} us",
                        o / base if base else None, "(info)", "", ours_us=o, baseline_us=base))
    return rows, raw


# ----------------------------------------------------------------------------- line 2


def testbed_case(b: dict, a, work: Path, raw: dict, rows: list, n: int, rate: float,
                 steps: int, label: str, goal: str, **kw) -> dict | None:
    """One line-2 testbed run, kept in raw["cases"]; None (and an error row) if it failed."""
    c = loop_bench.run_testbed(b["dofc"], n, rate, steps, work, None, a.wait_idle, **kw)
    raw["cases"].append(c)
    if "error" in c:
        rows.append(row(2, label, "error", "", None, goal, f"not measured: {c['error']}"))
        return None
    return c


def line2(b: dict, a, work: Path) -> tuple[list[dict], dict]:
    """The issue-15 grid: n = 2, 4, 8 at 1 kHz and n = 32 at 100 Hz, recorder on, each case
    right after a ddsperf listener run at the same rate on the same transport (its baseline),
    once per reaction of the nodes (DOFC_REACTION: listener, the default, and waitset),
    interleaved so both see the same machine; then the same case's traffic alone (the
    skeleton)."""
    rows, raw = [], {"cases": [], "ddsperf": [], "skeleton": [], "load": a.load}
    grid = [(2, 1000.0)] if a.smoke else [(2, 1000.0), (4, 1000.0), (8, 1000.0), (32, 100.0)]
    reactions = ["listener"] if a.smoke else ["listener", "waitset"]
    skeleton = loop_bench.build_skeleton(work)
    for n, rate in grid:
        steps = a.loop_steps if rate >= 1000 else max(200, a.loop_steps // 4)
        ours = {}
        for reaction in reactions:
            d = loop_bench.run_ddsperf(f"{rate:g}Hz", "listener", a.ddsperf_seconds, work)
            raw["ddsperf"].append(d)
            label = f"loop n={n} {rate:g} Hz {reaction}"
            c = testbed_case(b, a, work, raw, rows, n, rate, steps, label, "<= 1.3 at p50",
                             tag=reaction, env={"DOFC_REACTION": reaction})
            if c is None:
                continue
            c["reaction"] = reaction
            ours[reaction] = c
            one_way = d["rtt_us"]["p50"] / 2
            lat = c["latency_us"]
            o = lat["p50"]
            r = o / (3 * one_way) if o is not None else None
            miss = c["deadline_miss_fraction"]
            log(f"line 2 {label}: p50 {o} us p99 {lat['p99']} us p99.9 {lat['p999']} us, "
                f"miss {100 * miss:.3f} %")
            goal = reaction == "listener"  # the goals are the default's; waitset is the A/B
            rows.append(row(2, f"{label} p50", f"{us(o)} us",
                            f"{us(3 * one_way)} us (3 x ddsperf)", r,
                            "<= 1.3" if goal else "(info)",
                            verdict_max(r, 1.3) if goal and r is not None else "", ours_us=o,
                            baseline_us=3 * one_way))
            b99 = 3 * d["rtt_us"]["p99"] / 2
            rows.append(row(2, f"{label} p99 / p99.9 / max", f"{us(lat['p99'])} / "
                               f"{us(lat['p999'])} / {us(lat['max'])} us",
                            f"{us(b99)} / - / {us(3 * d['rtt_us']['max'] / 2)} us (3 x ddsperf "
                            f"p99 / no p99.9 / max)",
                            lat["p99"] / b99 if lat["p99"] is not None else None, "(info)", "",
                            ours_us=lat["p99"], baseline_us=b99))
            rows.append(row(2, f"{label} deadline misses ({c['late']} of {c['steps'] * n})",
                            f"{100 * miss:.3f} %", "0.1 % (goal)", miss / 0.001,
                            "< 0.1 %" if goal else "(info)",
                            ("met" if miss < 0.001 else f"missed by {miss / 0.001:.1f}x")
                            if goal else "", miss=miss))
        if skeleton:
            rows += skeleton_rows(skeleton, a, work, raw, n, rate, steps, ours.get("listener"))
    if not a.smoke:
        rows += loop_communication(b, a, work, raw)
    if not a.smoke and not a.no_variants:
        rows += loop_variants(b, a, work, raw)
    return rows, raw


def skeleton_rows(exe: str, a, work: Path, raw: dict, n: int, rate: float, steps: int,
                  ours: dict | None) -> list[dict]:
    """The same case's traffic alone (loop_skeleton.c: the plant, n pairs, the same topics,
    QoS and datagrams per step, no dofc code, no recorder), right after the testbed runs of
    the case, in both reactions: what Cyclone and this machine allow for the pattern, and the
    testbed's default (listener) against it."""
    rows = []
    for reaction in ["listener", "waitset"]:
        k = loop_bench.run_skeleton(exe, n, rate, steps, reaction, work, a.wait_idle)
        raw["skeleton"].append(k)
        label = f"skeleton n={n} {rate:g} Hz {reaction} (the traffic alone)"
        if "error" in k:
            rows.append(row(2, label, "error", "", None, "(info)", f"not measured: {k['error']}"))
            continue
        lat, miss = k["latency_us"], k["deadline_miss_fraction"]
        log(f"line 2 {label}: p50 {lat['p50']} us p99 {lat['p99']} us p99.9 {lat['p999']} us, "
            f"miss {100 * miss:.3f} %")
        rows.append(row(2, f"{label}: p50 / p99 / p99.9 / misses",
                        f"{us(lat['p50'])} / {us(lat['p99'])} / {us(lat['p999'])} us / "
                        f"{100 * miss:.3f} %", "", None, "(info: the floor of the pattern)", "",
                        ours_us=lat["p50"], miss=miss))
        if ours is None or reaction != "listener":
            continue
        o = ours["latency_us"]
        rows.append(row(2, f"loop n={n} {rate:g} Hz listener vs skeleton listener: p50 / p99.9 "
                           f"/ misses", f"{us(o['p50'])} / {us(o['p999'])} us / "
                           f"{100 * ours['deadline_miss_fraction']:.3f} %",
                        f"{us(lat['p50'])} / {us(lat['p999'])} us / {100 * miss:.3f} %",
                        o["p50"] / lat["p50"] if lat["p50"] else None, "(info: what dofc adds)",
                        "", ours_us=o["p50"], baseline_us=lat["p50"]))
    return rows


def loop_communication(b: dict, a, work: Path, raw: dict) -> list[dict]:
    """Issue 16: the same n = 8 (1 kHz) and n = 32 (100 Hz) cases with sparse gains
    (neighbors:1, neighbors:2) against the full law, each right after its own full case, so
    the pair sees the same machine: measurement messages per step that actually flowed, loop
    latency, deadline misses, and the least damped mode's measured damping."""
    rows = []
    for n, rate in [(8, 1000.0), (32, 100.0)]:
        steps = a.loop_steps if rate >= 1000 else max(200, a.loop_steps // 4)
        for comm in ["", "neighbors:1", "neighbors:2"]:
            label = f"loop n={n} {rate:g} Hz {comm or 'full'}"
            c = testbed_case(b, a, work, raw, rows, n, rate, steps, label, "(info)",
                             tag=f"comm-{comm.replace(':', '') or 'full'}", communication=comm)
            if c is None:
                continue
            c["line2_part"] = "communication"
            lat, miss = c["latency_us"], c["deadline_miss_fraction"]
            damp = [d["measured"] for d in c["damping"] if d["measured"] is not None]
            log(f"line 2 {label}: {c['measurement_messages_per_step']} messages/step, p50 "
                f"{lat['p50']} us, miss {100 * miss:.2f} %")
            rows.append(row(2, f"{label}: measurement messages per step / p50 / p99 / misses / "
                               f"least measured damping",
                            f"{c['measurement_messages_per_step']} / {us(lat['p50'])} us / "
                            f"{us(lat['p99'])} us / {100 * miss:.2f} % / "
                            + (f"{100 * min(damp):.2f} %" if damp else "n/a"),
                            "the full law's case above it", None, "(info)", "",
                            ours_us=lat["p50"], miss=miss))
    return rows


def loop_variants(b: dict, a, work: Path, raw: dict) -> list[dict]:
    """n = 4 at 1 kHz once more without the recorder, and with the selective real-time option
    (--rt-priority 20: only the plant's and pairs' receive threads and the plant's loop thread
    SCHED_FIFO; as root): what they cost or buy, next to the same case of the grid. (Every
    thread at one FIFO priority, chrt -f 20 on the launcher, never starts: README.)"""
    rows = []
    variants = [("no recorder", {"record": False, "tag": "norec"})]
    if os.geteuid() == 0:
        variants.append(("--rt-priority 20", {"extra_args": ["--rt-priority", "20"],
                                              "tag": "rtprio"}))
    for label, kw in variants:
        d = loop_bench.run_ddsperf("1000Hz", "listener", a.ddsperf_seconds, work)
        c = loop_bench.run_testbed(b["dofc"], 4, 1000.0, a.loop_steps, work, None, a.wait_idle,
                                   **kw)
        c["variant"] = label
        raw["cases"].append(c)
        if "error" in c:
            rows.append(row(2, f"loop n=4 1000 Hz, {label}", "error", "", None, "(info)",
                            f"not measured: {c['error']}"))
            continue
        o = c["latency_us"]["p50"]
        base = 3 * d["rtt_us"]["p50"] / 2
        miss = c["deadline_miss_fraction"]
        log(f"line 2 n=4 1000 Hz {label}: p50 {o:.0f} us, miss {100 * miss:.1f} %")
        rows.append(row(2, f"loop n=4 1000 Hz p50, {label} (miss {100 * miss:.1f} %, coverage "
                           f"{100 * c['coverage']:.0f} %)", f"{us(o)} us",
                        f"{us(base)} us (3 x ddsperf)", o / base if o is not None else None,
                        "(info)", "", ours_us=o, baseline_us=base, miss=miss))
    return rows


# ----------------------------------------------------------------------------- line 3


def line3(b: dict, a, work: Path) -> tuple[list[dict], dict]:
    if a.smoke:
        args = ["--sizes", "1000,10000", "--modal-sizes", "200", "--reduced-sizes", "10000",
                "--steps", "50", "--triad-mb", "16", "--cubic-sizes", "10000", "--direct-sizes",
                "10000", "--loop-sizes", "10000"]
    else:
        args = []
    load0 = os.getloadavg()
    out = subprocess.run([b["plant_step"], *args], capture_output=True, text=True,
                         timeout=1800, check=True)
    (work / "plant_step.log").write_text(out.stderr)
    raw = json.loads(out.stdout)
    raw["loadavg_before_after"] = [load0[0], os.getloadavg()[0]]
    gbs = raw["triad"]["gb_per_s"]
    rows = []
    for c in raw["cases"]:
        n = c["dof"]
        if c["integrator"] == "newmark_loop":
            cubic = f", cubic k3/k = {c['cubic_ratio']:g}" if c.get("cubic_ratio") else ""
            threads = c.get("threads", 1)
            on = (f"{threads} threads, helpers took {100 * c.get('helper_share', 0):.0f} %"
                  if threads > 1 else "1 thread")
            kind = (f"plant loop (Newmark{cubic} + modal state of {c['modes']} modes, {on}; "
                    f"after the commands {us(c['after_command_us'])} us)")
        elif c["integrator"] == "newmark":
            path = ("Jacobi" if c.get("jacobi") else
                    "direct, CHOLMOD" if c.get("solver") == "direct" else "direct")
            cubic = f", cubic k3/k = {c['cubic_ratio']:g}" if c.get("cubic_ratio") else ""
            kind = f"Newmark ({path}{cubic}, max {c.get('max_iterations', 1)} it.)"
        else:
            kind = f"modal propagator, {c['modes']} modes (dim {c['state_dim']})"
        t = c["step_us"]["p50"]
        rtf = c["realtime_factor"]
        goal, verdict = "(info)", ""
        if (c["integrator"] in ("newmark", "newmark_loop") and n == 100000
                and c.get("solver", "auto") == "auto"):
            goal, verdict = "RTF >= 1 at 1 kHz", verdict_min(rtf, 1.0)
        rows.append(row(3, f"step N={n:.0e} {kind}".replace("e+0", "e"),
                        f"{us(t)} us (RTF {rtf:.2f})",
                        f"{us(c['bandwidth_bound_us'])} us ({c['bytes_per_step'] / 1e6:.2f} MB "
                        f"at triad {gbs:.1f} GB/s)", c["step_over_bound"], goal, verdict,
                        step_us=t, bound_us=c["bandwidth_bound_us"], realtime_factor=rtf))
    return rows, raw


# ----------------------------------------------------------------------------- line 4


def line4(b: dict, a, work: Path) -> tuple[list[dict], dict]:
    """dofc design vs SciPy: the whole process (read included) and the kernel (matrices in
    memory), each with the mode count, for the chains, a random chain and a 2-D plate."""
    js = work / "design_bench.json"
    if a.smoke:
        args = ["--sizes", "3000", "--dense-sizes", "100", "--dense-plate-sizes", "200",
                "--repeat", "1", "--random-chain-sizes", "3000", "--plate-sizes", "3000",
                "--no-residual-line"]
    else:
        args = ["--sizes", "10000,100000,1000000", "--dense-sizes", "1000,2000",
                "--dense-plate-sizes", "1000,2000", "--repeat", str(a.design_repeat),
                "--random-chain-sizes", "100000", "--plate-sizes", "100000"]
    subprocess.run(["/usr/bin/python3", str(HERE / "design_bench.py"), "--dofc", b["dofc"],
                    *args, "--wait-idle", str(a.wait_idle), "--json-out", str(js)], check=True,
                   stdout=subprocess.DEVNULL, timeout=5400)
    raw = json.loads(js.read_text())
    rows = []
    for c in raw["cases"]:
        d, s = c["dofc"], c["scipy"]
        load = d.get("loadavg_1min", {})
        state = f", load {load['min']:.1f}-{load['max']:.1f}" if load else ""
        o, sw = d["wall_s"]["median"], s["wall_s"]["median"]
        rows.append(row(4, f"design process {c['label']}{state}", f"{o:.3f} s",
                        f"{sw:.3f} s (SciPy process)", o / sw, "<= 1", verdict_max(o / sw, 1.0),
                        ours_s=o, baseline_s=sw))
        k, ks = d["modal_s"]["median"], s["solve_s"]["median"]
        solver = "eigh" if c["kind"] == "dense" else "eigsh"
        rows.append(row(4, f"design kernel {c['label']}", f"{k:.3f} s",
                        f"{ks:.3f} s (SciPy {solver})",
                        k / ks, "<= 1", verdict_max(k / ks, 1.0), ours_s=k, baseline_s=ks))
        if "cpu_s" in d and "cpu_s" in s:
            pc, psc = d["cpu_s"]["median"], s["cpu_s"]["median"]
            rows.append(row(4, f"design process CPU (user+sys) {c['label']}", f"{pc:.3f} s",
                            f"{psc:.3f} s (SciPy process)", pc / psc, "(info)", "",
                            ours_s=pc, baseline_s=psc))
        if d.get("read_s"):
            r, rs = d["read_s"]["median"], s["read_s"]["median"]
            rows.append(row(4, f"Matrix Market read N={c['n']} (M and K into CSC)", f"{r:.3f} s",
                            f"{rs:.3f} s (SciPy mmread + tocsc)", r / rs, "<= 1",
                            verdict_max(r / rs, 1.0), ours_s=r, baseline_s=rs))
    return rows, {"cases": raw["cases"], "parameters": raw["parameters"],
                  "machine": raw.get("machine")}


# ----------------------------------------------------------------------------- line 5


def line5(b: dict, a, work: Path) -> tuple[list[dict], dict]:
    args = ["--seconds", "1", "--mb", "16"] if a.smoke else ["--seconds", "3", "--mb", "128"]
    d = work / "record"
    d.mkdir(exist_ok=True)
    out = subprocess.run([b["record"], "--dofc", b["dofc"], "--dir", str(d), *args],
                         capture_output=True, text=True, timeout=900, check=True)
    (work / "record_bench.log").write_text(out.stderr)
    raw = json.loads(out.stdout)
    rows = []
    for c in raw["record"]:
        lost = c["lost_in_dds"] + c["dropped_by_recorder"] + c["step_gaps"]
        size = "100 B" if c["sample_bytes"] == 100 else f"{c['sample_bytes'] // 1024} kB"
        batch = "publisher WriteBatch on" if c["publisher_write_batch"] else "one packet/sample"
        small = c["sample_bytes"] == 100
        goal = ">= 200,000 msgs/s, 0 lost" if small else "0 lost"
        if small:
            v = verdict_min(c["msgs_per_s"], 200000) if lost == 0 else f"missed: {lost} lost"
        else:
            v = "met" if lost == 0 else f"missed: {lost} lost"
        rows.append(row(5, f"record {size}, {batch} ({c['mb_per_s']:.0f} MB/s, lost {lost})",
                        f"{c['msgs_per_s']:,.0f} msgs/s", "200,000 msgs/s (goal)" if small else "–",
                        c["msgs_per_s"] / 200000 if small else None, goal, v,
                        msgs_per_s=c["msgs_per_s"], mb_per_s=c["mb_per_s"], lost=lost))
    for m in raw["writer_vs_dd_medians"]:
        cases = [x for x in raw["writer_vs_dd"] if x["sample_bytes"] == m["sample_bytes"]
                 and x["compression"] == m["compression"]]
        mbs = sorted(x["writer_payload_mb_per_s"] for x in cases)[len(cases) // 2]
        dd = sorted(x["dd_mb_per_s"] for x in cases)[len(cases) // 2]
        size = "100 B" if m["sample_bytes"] == 100 else "64 kB"
        rows.append(row(5, f"MCAP writer alone {size} {m['compression']} (time / dd time)",
                        f"{mbs:.0f} MB/s", f"{dd:.0f} MB/s (dd)",
                        m["median_writer_time_over_dd_time"], "(info)", ""))
    return rows, raw


# ----------------------------------------------------------------------------- line 6


def line6(b: dict, a, work: Path) -> tuple[list[dict], dict]:
    h = subprocess.run([b["dofc"], "testbed", "run", "--help"], capture_output=True, text=True,
                       timeout=30)
    if "--hosts" not in h.stdout + h.stderr:
        why = ("`dofc testbed run --hosts netns` does not exist in this build (issue 7, being "
               "built on main)")
        return [row(6, "loop n=2 1000 Hz, netns vs loopback", "not measured", "", None,
                    "(info)", f"not measured: {why}")], {"reason": why}
    rows, raw = [], {"cases": []}
    # Same scenario, same n and rate, loopback vs one network namespace per node.
    for hosts in ("loopback", "netns"):
        c = loop_bench.run_testbed(b["dofc"], 2, 1000.0, a.loop_steps, work / hosts, None,
                                   a.wait_idle, extra_args=["--hosts", hosts]
                                   if hosts == "netns" else [])
        raw["cases"].append(c)
    lo, ns = raw["cases"]
    if "error" in lo or "error" in ns:
        return [row(6, "loop n=2 1000 Hz, netns vs loopback", "error", "", None, "(info)",
                    f"not measured: {ns.get('error') or lo.get('error')}")], raw
    o, base = ns["latency_us"]["p50"], lo["latency_us"]["p50"]
    rows.append(row(6, "loop n=2 1000 Hz p50, netns vs loopback", f"{us(o)} us",
                    f"{us(base)} us (loopback)", o / base, "(info)", ""))
    return rows, raw


# ----------------------------------------------------------------------------- table


def markdown(result: dict) -> str:
    m = result["machine"]
    lines = [f"Suite run {m['date']} ({'smoke' if result['smoke'] else 'full'}), "
             f"{result['wall_s']:.0f} s. Machine: {m['nproc']} CPUs, {m.get('cpu_model', '?')}, "
             f"{m.get('mem_total_gib', '?')} GiB, kernel {m['kernel']}"
             f"{' (virtual machine)' if m.get('hypervisor') else ''}; Cyclone DDS tools "
             f"{m.get('cyclonedds_tools', '?')}; dofc {result.get('git_describe', '?')}; load "
             f"average at start {m['loadavg_at_start'][0]:.2f}, at end "
             f"{result['loadavg_at_end'][0]:.2f}. Ratio = ours / baseline.", "",
             "| line | case | ours | baseline | ratio | goal | verdict |",
             "|---|---|---|---|---|---|---|"]
    for r in result["table"]:
        ratio = "–" if r["ratio"] is None else f"{r['ratio']:.2f}"
        lines.append(f"| {r['line']} | {r['case']} | {r['ours']} | {r['baseline']} | {ratio} | "
                     f"{r['goal']} | {r['verdict']} |")
    if result.get("errors"):
        lines += ["", "Errors: " + "; ".join(result["errors"])]
    return "\n".join(lines) + "\n"


def check_shape(result: dict, md: str, lines: list[int]) -> list[str]:
    """What the smoke test checks: every requested line has rows, every row every column."""
    problems = []
    for ln in lines:
        if not any(r["line"] == ln for r in result["table"]):
            problems.append(f"line {ln} has no row")
    for r in result["table"]:
        for c in COLUMNS:
            if c not in r:
                problems.append(f"row {r.get('case')} lacks {c}")
        # A ratio of times or rates is > 0; a fraction of deadlines missed may be 0 (none was,
        # which a quiet machine can give at the smoke's few steps).
        ratio = r["ratio"]
        zero_ok = "miss" in r.get("raw", {})
        if ratio is not None and not (isinstance(ratio, (int, float)) and
                                      (ratio > 0 or (zero_ok and ratio == 0))):
            problems.append(f"row {r['case']}: ratio {ratio!r}")
    if md.count("\n| ") != len(result["table"]) + 1:
        problems.append("markdown rows != table rows")
    return problems


def find_binaries(build: Path) -> dict:
    b = {"dofc": build / "nodes" / "dofc" / "dofc",
         "hop": build / "tests" / "bench" / "dofc_hop_bench",
         "plant_step": build / "tests" / "bench" / "dofc_plant_step_bench",
         "record": build / "tests" / "bench" / "dofc_record_bench"}
    missing = [str(p) for p in b.values() if not os.access(p, os.X_OK)]
    if missing:
        raise SystemExit(f"suite: missing binaries (build the tree first): {', '.join(missing)}")
    return {k: str(v) for k, v in b.items()}


def run_lines(runners: dict, lines: list[int], b: dict, a, work: Path, result: dict) -> None:
    for ln in lines:
        log(f"line {ln} ...")
        t = time.monotonic()
        try:
            rows, raw = runners[ln](b, a, work)
        except (subprocess.SubprocessError, RuntimeError, OSError, ValueError, KeyError) as e:
            result["errors"].append(f"line {ln}: {e}")
            log(f"line {ln} failed: {e}")
            rows, raw = [row(ln, f"line {ln}", "error", "", None, "", f"not measured: {e}")], {}
        raw["wall_s"] = round(time.monotonic() - t, 1)
        result["lines"][str(ln)] = raw
        result["table"] += rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", default=os.environ.get("DOFC_BUILD_DIR", str(ROOT / "build")))
    ap.add_argument("--smoke", action="store_true",
                    help="tiny configuration (about a minute): checks the suite works, "
                         "its figures mean nothing")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 unless the table is well formed (for the smoke test)")
    ap.add_argument("--lines", default="1,2,3,4,5,6")
    ap.add_argument("--out", default="", help="output directory (default tests/bench/results; "
                    "with --smoke a temporary directory)")
    ap.add_argument("--work", default="", help="keep run directories here")
    ap.add_argument("--ddsperf-seconds", type=int, default=0,
                    help="seconds per ddsperf and hop run (default 5; smoke 2)")
    ap.add_argument("--rounds", type=int, default=0, help="line 1 rounds (default 3; smoke 1)")
    ap.add_argument("--loop-steps", type=int, default=0, help="steps per 1 kHz loop case")
    ap.add_argument("--design-repeat", type=int, default=1)
    ap.add_argument("--wait-idle", type=float, default=-1)
    ap.add_argument("--load", type=int, default=0,
                    help="run N busy-loop processes (nice 0) throughout, a documented background "
                         "load for the 'loaded' measurement (default 0: quiet)")
    ap.add_argument("--no-variants", action="store_true",
                    help="line 2 without the no-recorder and SCHED_FIFO variants")
    a = ap.parse_args()
    a.ddsperf_seconds = a.ddsperf_seconds or (2 if a.smoke else 5)
    a.rounds = a.rounds or (1 if a.smoke else 3)
    a.loop_steps = a.loop_steps or (500 if a.smoke else 4000)
    if a.wait_idle < 0:
        a.wait_idle = 0.0 if a.smoke else 10.0
    lines = [int(x) for x in a.lines.split(",") if x]
    b = find_binaries(Path(a.build_dir).resolve())
    if shutil.which("ddsperf") is None and (1 in lines or 2 in lines):
        print("suite: ddsperf not found (Debian package cyclonedds-tools)", file=sys.stderr)
        return 2
    # ddsperf on a domain of its own: the launcher picks 1..200, so 201..232 is free of
    # testbeds; random so that two suites on one machine rarely meet.
    loop_bench.DDSPERF_DOMAIN = random.randint(201, 232)
    tmp_out = None
    if a.out:
        out = Path(a.out).resolve()
    elif a.smoke:
        tmp_out = tempfile.TemporaryDirectory(prefix="dofc-suite-smoke-")
        out = Path(tmp_out.name)
    else:
        out = HERE / "results"
    out.mkdir(parents=True, exist_ok=True)
    work, tmp = loop_bench.work_dir(a.work, "dofc-suite-")

    t0 = time.monotonic()
    result = {"smoke": a.smoke, "machine": loop_bench.machine_info(), "lines": {}, "table": [],
              "errors": [], "ddsperf_domain": loop_bench.DDSPERF_DOMAIN}
    result["machine"]["loadavg_at_start"] = list(os.getloadavg())
    try:
        g = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                           capture_output=True, text=True, timeout=10)
        result["git_describe"] = g.stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        pass
    try:
        result["machine"]["mem_total_gib"] = round(
            int(re.search(r"MemTotal:\s+(\d+)", Path("/proc/meminfo").read_text()).group(1))
            / 2**20, 1)
    except (OSError, AttributeError):
        pass
    runners = {1: line1, 2: line2, 3: line3, 4: line4, 5: line5, 6: line6}
    # The documented background load of a 'loaded' measurement: N busy loops at nice 0.
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(a.load)]
    result["machine"]["background_load"] = (f"{a.load} busy-loop process(es), nice 0"
                                            if a.load else "none (quiet)")
    try:
        run_lines(runners, lines, b, a, work, result)
    finally:
        for h in hogs:
            h.kill()
            h.wait(timeout=10)
    result["wall_s"] = time.monotonic() - t0
    result["loadavg_at_end"] = list(os.getloadavg())
    md = markdown(result)
    result["markdown"] = md
    (out / "suite.json").write_text(json.dumps(result, indent=1, default=str) + "\n")
    (out / "suite.md").write_text(md)
    print(md)
    log(f"wrote {out / 'suite.json'} and {out / 'suite.md'} in {result['wall_s']:.0f} s")
    rc = 0
    if a.check:
        reread = json.loads((out / "suite.json").read_text())
        problems = check_shape(reread, (out / "suite.md").read_text(), lines)
        if problems:
            print("suite: malformed table: " + "; ".join(problems), file=sys.stderr)
            rc = 1
        if result["errors"]:
            print("suite: errors: " + "; ".join(result["errors"]), file=sys.stderr)
            rc = 1
    if tmp is not None:
        tmp.cleanup()
    if tmp_out is not None:
        tmp_out.cleanup()
    return rc


if __name__ == "__main__":
    sys.exit(main())
