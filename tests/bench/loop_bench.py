#!/usr/bin/python3
"""Loop-latency benchmark of `dofc testbed run` (realtime) against Cyclone's own `ddsperf`.

Not a test: nothing here is registered with CTest. Run it through `tests/bench/run loop` (which
builds the dofc target first) or directly:

    /usr/bin/python3 tests/bench/loop_bench.py --dofc build/nodes/dofc/dofc [--pairs 2,4,8]

What runs, in this order (every figure is measured in this run):

1. ddsperf baselines: `ddsperf -D S pong [MODE]` and `ddsperf -D S ping [RATE] size 48 [MODE]`
   as two processes, reliable, topic KS (48 bytes: our Command/Measurement are 48, SensorSample
   40), on a domain id of their own with a Cyclone config restricted to 127.0.0.1 without
   multicast (the testbed's configuration). RATE = 200 Hz, 1000 Hz and unthrottled (next ping
   when the pong is back); MODE = listener (ddsperf's default: the pong is written from Cyclone's
   receive thread) and waitset (the application thread is woken, like our nodes). ddsperf prints
   ROUND-TRIP percentiles once a second; they are combined count-weighted (p50: weighted median
   of the per-second medians; p99: weighted mean of the per-second p99; max: max). One-way = 1/2.
   Then a platform floor without DDS: tests/bench/udp_pingpong.c (compiled here with cc), a
   48-byte UDP ping-pong between two processes on 127.0.0.1 at each loop rate and unthrottled.
2. Testbed cases: for every n in --pairs and rate in --rates, a FIXED_FIXED chain of 20 unit
   masses (springs 10, modal damping 0.005), `pairs { place: n criterion: CONDITIONING }`,
   added damping 0.02 per pair, REALTIME at the rate for --steps steps, run for real with
   `dofc testbed run SCENARIO --out DIR`; DIR/report.json gives loop.latency_us {p50,p99,max} (the
   plant: sensor samples of step k published -> each pair's command of step k received: three DDS
   hops, plant -> pair -> peers -> plant), late/missing/held/stale. Deadline-miss fraction =
   late / (steps * n). While it runs, /proc is sampled every 0.1 s: CPU time per node and thread
   (schedstat) over the loop and the whole machine's busy time (/proc/stat), so the CPU the other
   processes on the machine used meanwhile is known.
3. Per-hop probe (--probe, default n = 2 at 200 Hz and 1 kHz, n = 8 at 1 kHz): tests/bench/loop_probe.c, compiled here
   with idlc + cc, joins the same run (domain and partition from DIR/run.json) best-effort and
   records the nodes' own timestamps: sensor sample time and per-sample write start (DDS source
   timestamp), when each pair forwarded its measurement, when it published its command. The probe
   adds one unicast destination per write; its case is reported next to the same case without it.

Since issue 15 the plant's latency_us is uncensored: every command counts with its arrival time,
late ones included (also in late_latency_us), so p50/p99/p999 describe the whole loop; `coverage`
(latency samples / (steps * n)) is below 100 % only for commands that never arrived or were
overtaken. Reports of older builds were censored at the deadline (commands arriving later were
only counted as late).

Output: a markdown report on stdout and tests/bench/results/loop_bench.json (machine: nproc, CPU
model, kernel; load average before/after every case; date).
"""

from __future__ import annotations

import argparse
import csv
import datetime
import json
import math
import os
import platform
import random
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
CHAIN_DOF = 20
SPRING = 10.0
MASS = 1.0
MODAL_DAMPING = 0.005
ADDED_DAMPING = 0.02
DDSPERF_DOMAIN = 221  # the testbed picks 1..200
DDSPERF_SIZE = 48
DDSPERF_URI = (
    '<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface address="127.0.0.1"/>'
    "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery><Peers>"
    '<Peer address="127.0.0.1"/></Peers><ParticipantIndex>auto</ParticipantIndex></Discovery>'
    "</Domain></CycloneDDS>"
)
CLK_TCK = os.sysconf("SC_CLK_TCK")
NCPU = os.cpu_count() or 1


# ----------------------------------------------------------------------------- machine, /proc


def machine_info() -> dict:
    info = {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "hostname": platform.node(),
        "kernel": platform.release(),
        "nproc": NCPU,
        "python": sys.version.split()[0],
    }
    try:
        with open("/proc/cpuinfo") as f:
            text = f.read()
        m = re.search(r"^model name\s*:\s*(.*)$", text, re.M)
        info["cpu_model"] = m.group(1).strip() if m else "?"
        flags = re.search(r"^flags\s*:\s*(.*)$", text, re.M)
        info["hypervisor"] = bool(flags and " hypervisor" in " " + flags.group(1))
    except OSError:
        info["cpu_model"] = "?"
    try:
        info["clocksource"] = Path(
            "/sys/devices/system/clocksource/clocksource0/current_clocksource").read_text().strip()
    except OSError:
        pass
    try:
        out = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "cyclonedds-tools"],
                             capture_output=True, text=True, check=False)
        info["cyclonedds_tools"] = out.stdout.strip()
    except OSError:
        pass
    return info


def all_tasks_cpu() -> dict[tuple[int, int], float]:
    """On-CPU seconds of every task on the machine, {(pid, tid): s} (schedstat, exact)."""
    out = {}
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            tids = os.listdir(f"/proc/{pid}/task")
        except OSError:
            continue
        for tid in tids:
            try:
                with open(f"/proc/{pid}/task/{tid}/schedstat") as f:
                    out[(int(pid), int(tid))] = int(f.read().split()[0]) / 1e9
            except (OSError, ValueError, IndexError):
                continue
    return out


def cpu_pressure_us() -> float | None:
    """PSI: total microseconds some runnable task waited for a CPU (/proc/pressure/cpu)."""
    try:
        with open("/proc/pressure/cpu") as f:
            return float(re.search(r"^some .*total=(\d+)", f.read(), re.M).group(1))
    except (OSError, AttributeError):
        return None


def others_cores_over(seconds: float, exclude: set[int] | None = None) -> float:
    """CPU (in cores) every task except this script and `exclude` used over the next `seconds`
    (schedstat; tasks that start and end in between are missed)."""
    skip = {os.getpid()} | (exclude or set())
    c0 = all_tasks_cpu()
    time.sleep(seconds)
    c1 = all_tasks_cpu()
    return sum(max(t - c0.get(k, 0.0), 0.0) for k, t in c1.items() if k[0] not in skip) / seconds


def wait_idle(max_wait_s: float, threshold_cores: float = 0.3) -> dict:
    """Waits at most max_wait_s until the machine is idle-ish (other processes < threshold cores
    over 1 s). Other engineers' builds may run: this never stops them, it only waits and
    reports."""
    start = time.monotonic()
    busy = others_cores_over(1.0)
    while busy > threshold_cores and time.monotonic() - start < max_wait_s:
        busy = others_cores_over(1.0)
    return {"others_cores_1s_before": round(busy, 3),
            "waited_s": round(time.monotonic() - start, 1),
            "loadavg_before": list(os.getloadavg())}


def thread_cpu(pid: int) -> dict[str, float] | None:
    """On-CPU seconds per thread name of a process (schedstat, ns), or None if it is gone."""
    out: dict[str, float] = defaultdict(float)
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            try:
                comm = Path(f"/proc/{pid}/task/{task}/comm").read_text().strip()
                ns = int(Path(f"/proc/{pid}/task/{task}/schedstat").read_text().split()[0])
            except (OSError, ValueError, IndexError):
                continue
            key = "main" if task == str(pid) else comm
            out[key] += ns / 1e9
    except OSError:
        return None
    return dict(out)


def proc_cpu_s(pid: int) -> float | None:
    """utime + stime of one process [s], or None."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / CLK_TCK
    except (OSError, IndexError, ValueError):
        return None


def pct(values: list[float], q: float) -> float:
    """Same convention as the plant (index floor(q * n) of the sorted values)."""
    if not values:
        return float("nan")
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))]


# ----------------------------------------------------------------------------- ddsperf


DDSPERF_LINE = re.compile(
    r"size (\d+) mean ([\d.]+)us min ([\d.]+)us 50% ([\d.]+)us 90% ([\d.]+)us "
    r"99% ([\d.]+)us max ([\d.]+)us cnt (\d+)")


def weighted_median(pairs: list[tuple[float, int]]) -> float:
    pairs = sorted(pairs)
    total = sum(w for _, w in pairs)
    acc = 0
    for v, w in pairs:
        acc += w
        if acc >= total / 2:
            return v
    return float("nan")


def run_ddsperf(rate: str, mode: str, seconds: int, work: Path) -> dict:
    """One ping/pong pair; rate '' = unthrottled. Returns round-trip statistics [us]."""
    env = dict(os.environ, CYCLONEDDS_URI=DDSPERF_URI)
    tag = f"{rate or 'unthrottled'}-{mode}"
    pong_out = open(work / f"ddsperf-pong-{tag}.txt", "w")
    ping_log = work / f"ddsperf-ping-{tag}.txt"
    pong = subprocess.Popen(["ddsperf", "-i", str(DDSPERF_DOMAIN), "-D", str(seconds + 3),
                             "pong", mode], stdout=pong_out, stderr=subprocess.STDOUT, env=env)
    time.sleep(0.5)
    ping_cmd = ["ddsperf", "-i", str(DDSPERF_DOMAIN), "-D", str(seconds), "ping"]
    if rate:
        ping_cmd.append(rate)
    ping_cmd += ["size", str(DDSPERF_SIZE), mode]
    load_before = list(os.getloadavg())
    c0, p0, w0 = all_tasks_cpu(), cpu_pressure_us(), time.monotonic()
    ping = subprocess.run(ping_cmd, capture_output=True, text=True, env=env,
                          timeout=seconds + 30, check=False)
    c1, p1, w1 = all_tasks_cpu(), cpu_pressure_us(), time.monotonic()
    skip = {os.getpid(), pong.pid}  # the ping process is gone (not in c1)
    others = sum(max(t - c0.get(k, 0.0), 0.0) for k, t in c1.items() if k[0] not in skip)
    ping_log.write_text(ping.stdout + ping.stderr)
    pong.send_signal(signal.SIGTERM)  # ours, by pid: its ping is done
    try:
        pong.wait(timeout=5)
    except subprocess.TimeoutExpired:
        pong.kill()
        pong.wait(timeout=5)
    pong_out.close()
    rows = [tuple(float(x) for x in m.groups()) for m in DDSPERF_LINE.finditer(ping.stdout)]
    if not rows:
        raise RuntimeError(f"ddsperf {' '.join(ping_cmd)}: no latency lines (did ping and pong "
                           f"match?); see {ping_log}")
    cnt = [int(r[7]) for r in rows]
    total = sum(cnt)
    return {
        "rate": rate or "unthrottled",
        "mode": mode,
        "command": " ".join(ping_cmd),
        "pong_command": " ".join(pong.args),
        "size": int(rows[0][0]),
        "intervals": len(rows),
        "roundtrips": total,
        "rtt_us": {
            "p50": weighted_median([(r[3], c) for r, c in zip(rows, cnt)]),
            "p90": sum(r[4] * c for r, c in zip(rows, cnt)) / total,
            "p99": sum(r[5] * c for r, c in zip(rows, cnt)) / total,
            "p99_worst_interval": max(r[5] for r in rows),
            "mean": sum(r[1] * c for r, c in zip(rows, cnt)) / total,
            "min": min(r[2] for r in rows),
            "max": max(r[6] for r in rows),
        },
        "ping_exit": ping.returncode,
        "loadavg_before": load_before,
        "loadavg_after": list(os.getloadavg()),
        "other_processes_cores": round(others / (w1 - w0), 3),
        "cpu_pressure_some": (round((p1 - p0) / 1e6 / (w1 - w0), 3)
                              if p0 is not None and p1 is not None else None),
    }


# ----------------------------------------------------------------------------- testbed


def scenario_text(n: int, rate: float, duration: float, record: bool = True,
                  communication: str = "") -> str:
    damping = ", ".join([f"{ADDED_DAMPING}"] * n)
    comm = f' communication: "{communication}"' if communication else ""
    return f"""# generated by tests/bench/loop_bench.py
name: "loop_n{n}_{int(rate)}hz"
description: "loop latency benchmark: {n} pairs, {rate:g} Hz realtime"
structure {{
  chain {{ dof: {max(CHAIN_DOF, 2 * n)} masses: [{MASS}] springs: [{SPRING}] boundary: FIXED_FIXED }}
  modal_damping: {MODAL_DAMPING}
}}
pairs {{ place: {n} criterion: CONDITIONING }}
design {{ added_damping: [{damping}]{comm} }}
initial {{ thesis_step: true }}
run {{ mode: REALTIME rate_hz: {rate:g} duration_s: {duration:g} }}
""" + ("" if record else "recording { disabled: true }\n")


class Monitor:
    """Samples CPU of the testbed's nodes and of the rest of the machine while the loop runs.

    Every task's on-CPU time comes from schedstat (exact, in ns). /proc/stat is not used for
    the loop window: it is tick-sampled, and a loop that sleeps on 1 ms boundaries is asleep at
    most ticks, so it reads far too low. "Other processes" = tasks outside the testbed, the probe
    and this script; tasks that started and ended between two samples are missed.
    """

    def __init__(self, out: Path, launcher_pid: int, interval_s: float, window_s: float):
        self.out = out
        self.launcher_pid = launcher_pid
        self.interval_s = interval_s
        # Two snapshots only, `window_s` apart, once the loop runs: reading every task's
        # schedstat takes this script 10-30 ms of CPU, and polling it every 0.2 s during the
        # loop tripled the misses it was measuring (n = 2, 1 kHz, quiet: 2.0 % with it,
        # 0.7 % without; tests/bench/README.md, issue 15, 2026-12-23).
        self.window_s = window_s
        self.pids: dict[str, int] = {}
        self.probe_pid: int | None = None
        self.start = None  # (wall, all tasks, psi)
        self.last = None
        self.next_t = 0.0
        self.comm: dict[tuple[int, int], str] = {}

    def snapshot(self):
        snap = (time.monotonic(), all_tasks_cpu(), cpu_pressure_us())
        ours = set(self.pids.values()) | ({self.probe_pid} if self.probe_pid else set())
        for pid, tid in snap[1]:
            if pid in ours and (pid, tid) not in self.comm:
                try:
                    self.comm[(pid, tid)] = Path(f"/proc/{pid}/task/{tid}/comm").read_text().strip()
                except OSError:
                    pass
        return snap

    def poll(self) -> None:
        if time.monotonic() < self.next_t or self.last is not None:
            return
        self.next_t = time.monotonic() + self.interval_s
        if not self.pids and (self.out / "nodes.json").exists():
            try:
                self.pids = {x["name"]: x["pid"]
                             for x in json.loads((self.out / "nodes.json").read_text())}
            except (json.JSONDecodeError, OSError):
                return
        if not self.pids:
            return
        try:
            running = "running" in (self.out / "plant.log").read_text()
        except OSError:
            running = False
        if not running or (self.out / "plant.json").exists():
            return
        snap = self.snapshot()
        alive = {pid for pid, _ in snap[1]}
        if any(pid not in alive for pid in self.pids.values()):
            return  # a node is gone: the loop is over
        if self.start is None:
            self.start = snap
            self.next_t = time.monotonic() + self.window_s
        else:
            self.last = snap

    def summary(self, rate: float) -> dict:
        if self.start is None or self.last is None:
            return {}
        w0, c0, p0 = self.start
        w1, c1, p1 = self.last
        wall = w1 - w0
        steps = wall * rate
        names = {pid: name for name, pid in self.pids.items()}
        if self.probe_pid is not None:
            names[self.probe_pid] = "probe"
        ours_extra = {self.launcher_pid, os.getpid()}
        per_node: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
        other = 0.0
        ours = 0.0
        for key, t1 in c1.items():
            d = t1 - c0.get(key, 0.0)  # a task that started in the window: all of its time
            if d <= 0:
                continue
            pid, tid = key
            if pid in names:
                if tid == pid:
                    kind = "main"
                else:
                    kind = "recv" if self.comm.get(key, "?").startswith("recv") else "other"
                per_node[names[pid]][kind] += d
                ours += d
            elif pid in ours_extra:
                ours += d
            else:
                other += d
        nodes = {}
        for name, per in per_node.items():
            total = sum(per.values())
            nodes[name] = {
                "cpu_s": round(total, 4),
                "cores": round(total / wall, 4),
                "us_per_step": round(total / steps * 1e6, 1),
                "main_us_per_step": round(per.get("main", 0.0) / steps * 1e6, 1),
                "recv_threads_us_per_step": round(per.get("recv", 0.0) / steps * 1e6, 1),
                "other_threads_us_per_step": round(per.get("other", 0.0) / steps * 1e6, 1),
            }
        sa = [v for k, v in nodes.items() if k.startswith("sa-")]
        return {
            "window_s": round(wall, 3),
            "steps_in_window": round(steps),
            "testbed_cores": round(ours / wall, 3),
            "other_processes_cores": round(other / wall, 3),
            "cpu_pressure_some": (round((p1 - p0) / 1e6 / wall, 3)
                                  if p0 is not None and p1 is not None else None),
            "nodes": nodes,
            "plant_main_us_per_step": nodes.get("plant", {}).get("main_us_per_step"),
            "sa_main_us_per_step_mean": round(
                statistics.fmean(v["main_us_per_step"] for v in sa), 1) if sa else None,
            "sa_recv_us_per_step_mean": round(
                statistics.fmean(v["recv_threads_us_per_step"] for v in sa), 1) if sa else None,
        }


def run_testbed(dofc: str, n: int, rate: float, steps: int, work: Path, probe: str | None,
                wait_idle_s: float, extra_args: list[str] | None = None,
                prefix: list[str] | None = None, record: bool = True, tag: str = "",
                env: dict | None = None, communication: str = "") -> dict:
    """One realtime testbed run. `extra_args` go to `dofc testbed run`; `prefix` runs the
    launcher under another command (e.g. chrt -f 20: every node inherits the policy);
    `record` = False disables the recorder in the scenario; `tag` names the case's directory;
    `env` adds environment variables (e.g. DOFC_REACTION=waitset, inherited by every node);
    `communication` is the design's communication graph (issue 16; "": full)."""
    duration = steps / rate
    tag = f"n{n}-{int(rate)}hz" + ("-probe" if probe else "") + (f"-{tag}" if tag else "")
    case_dir = work / tag
    case_dir.mkdir(parents=True, exist_ok=True)
    scen = case_dir / "scenario.pbtxt"
    scen.write_text(scenario_text(n, rate, duration, record, communication))
    out = case_dir / "out"
    shutil.rmtree(out, ignore_errors=True)  # a stale plant.json would end the sampling early
    idle = wait_idle(wait_idle_s)
    load_before = list(os.getloadavg())
    log = open(case_dir / "launcher.log", "w")
    t_start = time.monotonic()
    launcher = subprocess.Popen([*(prefix or []), dofc, "testbed", "run", str(scen), "--out",
                                 str(out), *(extra_args or [])],
                                stdout=log, stderr=subprocess.STDOUT,
                                env=dict(os.environ, **(env or {})))
    mon = Monitor(out, launcher.pid, 0.2, window_s=max(0.5, 0.6 * duration))
    probe_proc = None
    probe_csv = case_dir / "probe.csv"
    while launcher.poll() is None:
        if probe and probe_proc is None and (out / "run.json").exists():
            try:
                run = json.loads((out / "run.json").read_text())
                probe_proc = subprocess.Popen(
                    [probe, str(run["domain"]), run["partition"], str(probe_csv),
                     str(duration + 60), "2"],
                    stdout=subprocess.DEVNULL, stderr=open(case_dir / "probe.log", "w"))
                mon.probe_pid = probe_proc.pid
            except (json.JSONDecodeError, KeyError, OSError):
                pass
        mon.poll()
        time.sleep(0.05)
        if time.monotonic() - t_start > 120 + 3 * duration:
            launcher.send_signal(signal.SIGINT)  # ours, by pid; the launcher stops its nodes
            launcher.wait(timeout=30)
            break
    log.close()
    wall = time.monotonic() - t_start
    if probe_proc is not None:
        try:
            probe_proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            probe_proc.send_signal(signal.SIGTERM)
            probe_proc.wait(timeout=10)
    load_after = list(os.getloadavg())
    case = {"case": f"n={n} {rate:g} Hz" + (" +probe" if probe else ""), "pairs": n,
            "rate_hz": rate, "steps_requested": steps, "duration_s": duration,
            "probe": bool(probe), "exit_code": launcher.returncode, "wall_s": round(wall, 2),
            "out_dir": str(out), **idle, "loadavg_before": load_before,
            "loadavg_after": load_after}
    report_path = out / "report.json"
    if launcher.returncode != 0 or not report_path.exists():
        case["error"] = f"dofc testbed run exited with {launcher.returncode}; see {case_dir}"
        return case
    report = json.loads(report_path.read_text())
    loop = report["loop"]
    steps_done = int(loop["steps"])
    lat = loop["latency_us"]
    case.update({
        "steps": steps_done,
        # Uncensored since issue 15: every command timed, late ones included (p999 and
        # late_latency_us are absent from older builds' reports).
        "latency_us": {k: lat.get(k) for k in ("p50", "p99", "p999", "max")},
        "late_latency_us": loop.get("late_latency_us"),
        "latency_samples": lat.get("samples"),
        "coverage": (lat.get("samples", 0) / (steps_done * n)) if steps_done else 0.0,
        "late": loop["late"], "missing": loop["missing"], "held": loop["held"],
        "stale": loop.get("stale"), "dds_sample_lost": loop.get("dds_sample_lost"),
        "deadline_miss_fraction": loop["late"] / (steps_done * n) if steps_done else None,
        "cpu": mon.summary(rate),
        "communication": communication or "full",
        "measurement_messages_per_step": loop.get("measurement_messages_per_step"),
        "damping": [{"mode": m.get("mode"), "predicted": m.get("predicted_damping_ratio"),
                     "measured": m.get("measured_damping_ratio")}
                    for m in report.get("modes", [])],
    })
    if probe and probe_csv.exists():
        case["hops"] = analyse_probe(probe_csv)
    return case


# ----------------------------------------------------------------------------- probe


def build_idl_tool(work: Path, name: str, why_skipped: str) -> str | None:
    """Compiles tests/bench/NAME.c against the project's IDL (idlc -l c, cc -O2, -lddsc) into
    WORK/probe/NAME. None, with a line on stderr ending in `why_skipped`, if it cannot."""
    d = work / "probe"
    d.mkdir(parents=True, exist_ok=True)
    try:
        subprocess.run(["idlc", "-l", "c", "-o", str(d), str(ROOT / "idl" / "dofc.idl")],
                       check=True, capture_output=True, text=True)
        subprocess.run(["cc", "-O2", "-I", str(d), str(HERE / f"{name}.c"), str(d / "dofc.c"),
                        "-lddsc", "-lpthread", "-o", str(d / name)],
                       check=True, capture_output=True, text=True)
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"loop_bench: cannot build {name} ({e}); {why_skipped}", file=sys.stderr)
        return None
    return str(d / name)


def build_probe(work: Path) -> str | None:
    """The per-hop probe (loop_probe.c)."""
    return build_idl_tool(work, "loop_probe", "per-hop times skipped")


def build_skeleton(work: Path) -> str | None:
    """The loop's traffic without dofc (loop_skeleton.c)."""
    return build_idl_tool(work, "loop_skeleton", "skeleton baseline skipped")


def run_skeleton(exe: str, n: int, rate: float, steps: int, reaction: str, work: Path,
                 wait_idle_s: float) -> dict:
    """One run of the loop's traffic alone (loop_skeleton.c): a plant process and n pair
    processes on a domain and partition of their own, `reaction` listener or waitset. Same
    fields as run_testbed's latency part; "error" if it failed."""
    idle = wait_idle(wait_idle_s)
    load_before = list(os.getloadavg())
    case_dir = work / f"skeleton-n{n}-{int(rate)}hz-{reaction}"
    case_dir.mkdir(parents=True, exist_ok=True)
    out = case_dir / "result.json"
    out.unlink(missing_ok=True)
    domain = str(random.randint(100, 199))
    part = f"skeleton-{os.getpid()}-{random.getrandbits(32):08x}"
    duration = steps / rate
    pairs = [subprocess.Popen([exe, "pair", domain, part, str(n), str(i), reaction,
                               str(duration + 60)], stdout=subprocess.DEVNULL,
                              stderr=open(case_dir / f"pair-{i}.log", "w"),
                              start_new_session=True) for i in range(1, n + 1)]
    case = {"case": f"skeleton n={n} {rate:g} Hz {reaction}", "pairs": n, "rate_hz": rate,
            "reaction": reaction, "steps_requested": steps, **idle,
            "loadavg_before": load_before}
    try:
        plant = subprocess.run([exe, "plant", domain, part, str(n), f"{rate:g}", str(steps),
                                reaction, str(out)], capture_output=True, text=True,
                               timeout=90 + 3 * duration)
        for p in pairs:
            p.wait(timeout=15)
    except subprocess.TimeoutExpired as e:
        case["error"] = f"skeleton timed out: {e}"
    finally:
        for p in pairs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
    case["loadavg_after"] = list(os.getloadavg())
    if "error" in case:
        return case
    if plant.returncode != 0 or not out.exists():
        case["error"] = f"skeleton plant exited with {plant.returncode}: {plant.stderr.strip()}"
        return case
    r = json.loads(out.read_text())
    total = r["steps"] * n
    case.update({"steps": r["steps"], "latency_us": r["latency_us"], "late": r["late"],
                 # As the testbed counts them: a command that never came missed too.
                 "missing": r["missing"],
                 "deadline_miss_fraction": (r["late"] + r["missing"]) / total,
                 "coverage": r["latency_us"]["samples"] / total})
    return case


def build_pingpong(work: Path) -> str | None:
    d = work / "probe"
    d.mkdir(parents=True, exist_ok=True)
    try:
        subprocess.run(["cc", "-O2", str(HERE / "udp_pingpong.c"), "-o", str(d / "udp_pingpong")],
                       check=True, capture_output=True, text=True)
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"loop_bench: cannot build udp_pingpong ({e}); skipped", file=sys.stderr)
        return None
    return str(d / "udp_pingpong")


def run_pingpong(exe: str, rate_hz: float, count: int) -> dict:
    period_us = int(round(1e6 / rate_hz)) if rate_hz > 0 else 0
    load_before = list(os.getloadavg())
    out = subprocess.run([exe, str(period_us), str(count)], capture_output=True, text=True,
                         timeout=120, check=True)
    d = json.loads(out.stdout)
    d.update({"rate": f"{rate_hz:g}Hz" if rate_hz > 0 else "unthrottled",
              "loadavg_before": load_before, "loadavg_after": list(os.getloadavg())})
    return d


def analyse_probe(path: Path) -> dict:
    """Per-hop times [us] from the nodes' own timestamps (see loop_probe.c)."""
    sensor, meas, cmd = {}, {}, {}
    with open(path) as f:
        for r in csv.DictReader(f):
            key = (int(r["step"]), int(r["station"]))
            v = (int(r["src_ns"]), int(r["dds_src_ns"]), int(r["recv_ns"]))
            {"s": sensor, "m": meas, "c": cmd}[r["topic"]][key] = v
    stations = sorted({s for _, s in sensor})
    steps = sorted({k for k, _ in sensor})
    if not steps:
        return {"error": "the probe recorded nothing"}
    first = steps[0] + 100  # the probe matched mid-run; skip its first steps
    h = defaultdict(list)
    complete = 0
    considered = 0
    for k in steps:
        if k < first:
            continue
        considered += 1
        if not all((k, s) in sensor and (k, s) in meas and (k, s) in cmd for s in stations):
            continue
        complete += 1
        t0 = sensor[(k, stations[0])][0]
        for idx, i in enumerate(stations):
            s_src, s_dds, s_recv = sensor[(k, i)]
            m_src, m_dds, _ = meas[(k, i)]
            c_src, c_dds, c_recv = cmd[(k, i)]
            h["plant_write_start_own_sample"].append((s_dds - t0) / 1e3)
            if idx == len(stations) - 1:
                h["plant_write_start_last_sample"].append((s_dds - t0) / 1e3)
            h["hop1_write_start_to_pair_forwarded"].append((m_src - s_dds) / 1e3)
            h["sensor_time_to_pair_forwarded"].append((m_src - t0) / 1e3)
            h["pair_waits_for_peers"].append((c_src - m_src) / 1e3)
            peers = [meas[(k, j)][1] for j in stations if j != i]
            if peers and max(peers) > m_src:
                h["hop2_last_peer_write_to_command"].append((c_src - max(peers)) / 1e3)
            h["sensor_time_to_command_published"].append((c_src - t0) / 1e3)
            h["probe_recv_command_minus_write"].append((c_recv - c_dds) / 1e3)
            h["sensor_time_to_command_at_probe"].append((c_recv - t0) / 1e3)
    out = {"steps_considered": considered, "steps_complete": complete,
           "stations": stations}
    for name, v in h.items():
        out[name] = {"n": len(v), "p50": round(pct(v, 0.5), 1), "p90": round(pct(v, 0.9), 1),
                     "p99": round(pct(v, 0.99), 1)}
    return out


# ----------------------------------------------------------------------------- report


def f0(x) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{x:.0f}"


def baseline_for(ddsperf: list[dict], rate: float, mode: str = "listener") -> dict | None:
    want = f"{rate:g}Hz"
    for d in ddsperf:
        if d["rate"] == want and d["mode"] == mode:
            return d
    for d in ddsperf:
        if d["rate"] == "1000Hz" and d["mode"] == mode:
            return d
    return ddsperf[0] if ddsperf else None


def markdown(result: dict) -> str:
    m = result["machine"]
    label = f", {result['label']}" if result.get("label") else ""
    lines = [f"## Loop latency vs ddsperf ({m['date']}{label})", "",
             f"Machine: {m['nproc']} CPUs, {m.get('cpu_model', '?')}, kernel {m['kernel']}"
             f"{' (virtual machine)' if m.get('hypervisor') else ''}, Cyclone DDS "
             f"{m.get('cyclonedds_tools', '?')}; load average at start "
             f"{', '.join(f'{x:.2f}' for x in m['loadavg_at_start'])}, at end "
             f"{', '.join(f'{x:.2f}' for x in result.get('loadavg_at_end', []))}.", ""]
    dp = result["ddsperf"]

    def r1(x, y):
        return f"{x / y:.1f}" if y and not math.isnan(y) else "–"

    lines += ["Latency (ours: sensor samples of step k published -> each pair's command of step k "
              "received at the plant, 3 DDS hops, censored at the deadline, see coverage; "
              "ddsperf: ping/pong at the same rate, listener mode, one-way = RTT / 2; the waitset "
              "ratio compares with ddsperf in waitset mode, which wakes an application thread per "
              "hop as our nodes do):", "",
              "| case | our p50 / p99 [us] | 3 x ddsperf one-way p50 / p99 [us] | ratio p50 | "
              "ratio p99 | ratio p50 (waitset) | ddsperf RTT p50 [us] | deadline miss | coverage "
              "| held / missing | load avg (1 min) before -> after |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in result["cases"]:
        if c.get("probe"):
            continue
        if "error" in c:
            lines.append(f"| {c['case']} | error: {c['error']} ||||||||||")
            continue
        b = baseline_for(dp, c["rate_hz"])
        bw = baseline_for(dp, c["rate_hz"], "waitset")
        nan = float("nan")
        ow50 = 1.5 * b["rtt_us"]["p50"] if b else nan
        ow99 = 1.5 * b["rtt_us"]["p99"] if b else nan
        oww50 = 1.5 * bw["rtt_us"]["p50"] if bw else nan
        lat = c["latency_us"]
        lines.append(
            f"| {c['case']} | {f0(lat['p50'])} / {f0(lat['p99'])} | {f0(ow50)} / {f0(ow99)} "
            f"({b['rate'] if b else '?'}) | {r1(lat['p50'], ow50)} | {r1(lat['p99'], ow99)} | "
            f"{r1(lat['p50'], oww50)} | {f0(b['rtt_us']['p50']) if b else '–'} | "
            f"{100 * c['deadline_miss_fraction']:.1f} % | {100 * c['coverage']:.0f} % | "
            f"{c['held']} / {c['missing']} | "
            f"{c['loadavg_before'][0]:.2f} -> {c['loadavg_after'][0]:.2f} |")
    if dp:
        lines += ["", "ddsperf (round trip [us]; KS topic, 48 bytes, reliable, loopback, no "
                  "multicast; other processes' CPU during the run, schedstat):", "",
                  "| rate | mode | RTT p50 | RTT p99 | RTT max | one-way p50 | round trips | "
                  "others [cores] | load avg before |", "|---|---|---|---|---|---|---|---|---|"]
    for d in dp:
        r = d["rtt_us"]
        lines.append(f"| {d['rate']} | {d['mode']} | {r['p50']:.1f} | {r['p99']:.1f} | "
                     f"{r['max']:.0f} | {r['p50'] / 2:.1f} | {d['roundtrips']} | "
                     f"{d['other_processes_cores']:.2f} | {d['loadavg_before'][0]:.2f} |")
    if result.get("udp_pingpong"):
        lines += ["", "Platform floor without DDS (tests/bench/udp_pingpong.c: 48-byte UDP ping-pong "
                  "between two processes on 127.0.0.1; sendto = the sender's syscall, which on "
                  "this VM includes waking the receiver):", "",
                  "| rate | RTT p50 | RTT p90 | RTT p99 | sendto p50 | sendto p90 |",
                  "|---|---|---|---|---|---|"]
        for d in result["udp_pingpong"]:
            r, w = d["rtt_us"], d["sendto_us"]
            lines.append(f"| {d['rate']} | {r['p50']:.1f} | {r['p90']:.1f} | {r['p99']:.1f} | "
                         f"{w['p50']:.1f} | {w['p90']:.1f} |")
    lines += ["", "CPU during the loop (schedstat; us of CPU per step, per thread group; the "
              "testbed's and the other processes' CPU in cores of " + str(m["nproc"]) + "; CPU "
              "pressure = share of time some runnable task waited for a CPU, /proc/pressure/cpu):",
              "", "| case | plant main | sa main (mean) | sa recv threads (mean) | testbed [cores] | "
              "others [cores] | CPU pressure | others 1 s before [cores] |",
              "|---|---|---|---|---|---|---|---|"]
    for c in result["cases"]:
        cpu = c.get("cpu") or {}
        if not cpu:
            continue
        psi = cpu.get("cpu_pressure_some")
        lines.append(f"| {c['case']} | {f0(cpu.get('plant_main_us_per_step'))} | "
                     f"{f0(cpu.get('sa_main_us_per_step_mean'))} | "
                     f"{f0(cpu.get('sa_recv_us_per_step_mean'))} | {cpu['testbed_cores']:.2f} | "
                     f"{cpu['other_processes_cores']:.2f} | "
                     f"{f'{100 * psi:.0f} %' if psi is not None else '–'} | "
                     f"{c['others_cores_1s_before']:.2f} |")
    probes = [c for c in result["cases"] if c.get("hops")]
    if probes:
        lines += ["", "Per hop (probe; us, p50 / p90 / p99; nodes' own CLOCK_REALTIME stamps):", ""]
        names = [
            ("plant_write_start_last_sample", "plant starts writing the last station's sample"),
            ("hop1_write_start_to_pair_forwarded",
             "hop 1: sensor write start -> pair has taken it (forwards)"),
            ("sensor_time_to_pair_forwarded", "sensor time -> pair forwards"),
            ("hop2_last_peer_write_to_command",
             "hop 2: last peer's measurement write -> command published"),
            ("pair_waits_for_peers", "pair: own forward -> command published"),
            ("sensor_time_to_command_published", "sensor time -> command published (hops 1+2)"),
            ("probe_recv_command_minus_write", "hop 3 to the probe: command write -> probe took it"),
            ("sensor_time_to_command_at_probe", "sensor time -> command at the probe (uncensored)"),
        ]
        lines.append("| | " + " | ".join(c["case"] for c in probes) + " |")
        lines.append("|---|" + "---|" * len(probes))
        for key, label in names:
            cells = []
            for c in probes:
                v = c["hops"].get(key)
                cells.append(f"{v['p50']:.0f} / {v['p90']:.0f} / {v['p99']:.0f}" if v else "–")
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("| plant latency p50 / p99 (censored at the deadline), miss % | " + " | ".join(
            f"{f0(c['latency_us']['p50'])} / {f0(c['latency_us']['p99'])}, "
            f"{100 * c['deadline_miss_fraction']:.1f} %" for c in probes) + " |")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- main


def work_dir(keep: str, prefix: str) -> tuple[Path, tempfile.TemporaryDirectory | None]:
    """`keep` (created) if given, else a new temporary directory (and its handle, to clean up)."""
    if keep:
        work = Path(keep).resolve()
        work.mkdir(parents=True, exist_ok=True)
        return work, None
    tmp = tempfile.TemporaryDirectory(prefix=prefix)
    return Path(tmp.name), tmp


def default_dofc() -> str:
    build = os.environ.get("DOFC_BUILD_DIR", str(ROOT / "build"))
    return str(Path(build) / "nodes" / "dofc" / "dofc")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dofc", default=default_dofc(), help="dofc binary")
    ap.add_argument("--pairs", default="2,4,8", help="pair counts (default 2,4,8)")
    ap.add_argument("--rates", default="200,1000", help="loop rates [Hz] (default 200,1000)")
    ap.add_argument("--steps", type=int, default=4000, help="steps per case (default 4000)")
    ap.add_argument("--ddsperf-seconds", type=int, default=10, help="ddsperf -D (default 10)")
    ap.add_argument("--ddsperf-rates", default="200Hz,1000Hz,",
                    help="ping rates, empty = unthrottled (default '200Hz,1000Hz,')")
    ap.add_argument("--ddsperf-modes", default="listener,waitset")
    ap.add_argument("--udp-count", type=int, default=3000,
                    help="round trips of the plain UDP ping-pong floor per rate (0 = skip)")
    ap.add_argument("--label", default="", help="free text shown in the report's title")
    ap.add_argument("--probe", default="2@200,2@1000,8@1000",
                    help="cases N@RATE re-run with the per-hop probe ('' = none)")
    ap.add_argument("--wait-idle", type=float, default=20.0,
                    help="before each case wait at most this long for the machine to be idle "
                         "(< 0.3 busy cores); never stops other processes (default 20 s)")
    ap.add_argument("--work", default="", help="keep run directories here (default: a temp dir, "
                    "removed)")
    ap.add_argument("--json-out", default=str(HERE / "results" / "loop_bench.json"))
    a = ap.parse_args()

    if not os.access(a.dofc, os.X_OK):
        print(f"loop_bench: no dofc binary at {a.dofc} (build it, or pass --dofc)", file=sys.stderr)
        return 2
    if shutil.which("ddsperf") is None:
        print("loop_bench: ddsperf not found (Debian package cyclonedds-tools)", file=sys.stderr)
        return 2
    pairs = [int(x) for x in a.pairs.split(",") if x]
    rates = [float(x) for x in a.rates.split(",") if x]
    work, tmp = work_dir(a.work, "dofc-loop-bench-")

    result = {"machine": machine_info(), "dofc": a.dofc, "label": a.label, "steps": a.steps,
              "ddsperf_uri": DDSPERF_URI, "ddsperf_domain": DDSPERF_DOMAIN, "ddsperf": [],
              "cases": []}
    result["machine"]["loadavg_at_start"] = list(os.getloadavg())
    print(f"loop_bench: {result['machine']['nproc']} CPUs, load average "
          f"{result['machine']['loadavg_at_start']}, work dir {work}", file=sys.stderr)

    for mode in [x for x in a.ddsperf_modes.split(",") if x]:
        for rate in a.ddsperf_rates.split(","):
            idle = wait_idle(a.wait_idle)
            d = run_ddsperf(rate, mode, a.ddsperf_seconds, work)
            d.update({"others_cores_1s_before": idle["others_cores_1s_before"]})
            result["ddsperf"].append(d)
            print(f"loop_bench: ddsperf {d['rate']} {mode}: RTT p50 {d['rtt_us']['p50']:.1f} us "
                  f"p99 {d['rtt_us']['p99']:.1f} us ({d['roundtrips']} round trips)",
                  file=sys.stderr)

    pingpong = build_pingpong(work) if a.udp_count > 0 else None
    result["udp_pingpong"] = []
    if pingpong:
        for rate in rates + [0.0]:
            wait_idle(a.wait_idle)
            d = run_pingpong(pingpong, rate, a.udp_count)
            result["udp_pingpong"].append(d)
            print(f"loop_bench: UDP ping-pong {d['rate']}: RTT p50 {d['rtt_us']['p50']:.1f} us, "
                  f"sendto p50 {d['sendto_us']['p50']:.1f} us", file=sys.stderr)

    for n in pairs:
        for rate in rates:
            c = run_testbed(a.dofc, n, rate, a.steps, work, None, a.wait_idle)
            result["cases"].append(c)
            if "error" in c:
                print(f"loop_bench: {c['case']}: {c['error']}", file=sys.stderr)
                continue
            print(f"loop_bench: {c['case']}: p50 {c['latency_us']['p50']:.0f} us p99 "
                  f"{c['latency_us']['p99']:.0f} us, miss {100 * c['deadline_miss_fraction']:.1f} %"
                  f", load {c['loadavg_before'][0]:.2f} -> {c['loadavg_after'][0]:.2f}",
                  file=sys.stderr)

    probe_cases = [x for x in a.probe.split(",") if x]
    probe = build_probe(work) if probe_cases else None
    if probe:
        for spec in probe_cases:
            n_s, r_s = spec.split("@")
            c = run_testbed(a.dofc, int(n_s), float(r_s), a.steps, work, probe, a.wait_idle)
            result["cases"].append(c)
            if "error" not in c:
                print(f"loop_bench: {c['case']}: p50 {c['latency_us']['p50']:.0f} us, miss "
                      f"{100 * c['deadline_miss_fraction']:.1f} %", file=sys.stderr)

    result["loadavg_at_end"] = list(os.getloadavg())
    md = markdown(result)
    result["markdown"] = md
    Path(a.json_out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json_out).write_text(json.dumps(result, indent=2) + "\n")
    print(md)
    print(f"loop_bench: wrote {a.json_out}", file=sys.stderr)
    if tmp is not None:
        tmp.cleanup()
    return 0 if all("error" not in c for c in result["cases"]) else 1


if __name__ == "__main__":
    sys.exit(main())
