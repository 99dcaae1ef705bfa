#!/usr/bin/python3
"""Benchmark of `dofc design` against SciPy on spring-mass chains and a 2-D finite-element plate.

Not a test: nothing here is registered with CTest. Run it through tests/bench/run (which builds
dofc first) or directly:

    /usr/bin/python3 tests/bench/design_bench.py --dofc build/nodes/dofc/dofc [--sizes 10000,100000]

Sparse cases (N > 2000, default N = 1e4, 1e5, 1e6): the chain is written with `dofc model chain`
as Matrix Market files, then, each --repeat times, interleaved:
  * dofc design --mass M.mtx --stiffness K.mtx ... --place 8 --residual-modes 0 --json  (8 modes)
  * dofc design ... --place 8 --json  (default residual modes: 8 + max(8, 10) = 18 modes)
  * a fresh /usr/bin/python3 that mmreads M and K, converts them to CSC and calls
    scipy.sparse.linalg.eigsh(K, k, M=M, sigma=0, which='LM'), k = 8 (and k = 18 for the
    18-mode line).
Dense cases (default N = 1000, 2000; all N modes, the closed loop on 400 modes included on
dofc's side) against a fresh python doing scipy.linalg.eigh(K, M) of the dense matrices read
from the same Matrix Market files, which dofc reads too (--mass/--stiffness): the chain (lumped
masses: dofc solves the tridiagonal standard problem by MRRR, SciPy dsygvd on the dense pair)
and a clamped 2-D plate with a consistent mass matrix (--dense-plate-sizes, about 1000 and 2000
DOF: a generalized problem with a full M on both sides, dofc's dsygvd against SciPy's).
More sparse structures (written here as Matrix Market files, 8 and 18 modes like the chains): a
chain with seeded random masses and springs (--random-chain-sizes), and a clamped 2-D plate of
bilinear plane-stress elements with a consistent mass matrix (--plate-sizes, about N DOF).

Both sides are timed three times: the eigen-kernel (matrices in memory: dofc's timing_s.modal
against the eigsh / eigh call alone), the Matrix Market read (dofc's timing_s.read, both files
read and parsed into CSC, against scipy.io.mmread(...).tocsc() of both files) and the whole
process (spawn to exit: dofc's read, validation, modes, placement, gains, closed loop,
certificate and JSON against SciPy's import, mmread and solve; also as the process's CPU time,
user + system from wait4, which a loaded machine distorts less than the wall time: with one
BLAS thread on both sides it is what the wall time would be on an idle core).
OpenBLAS threads: both children get OPENBLAS_NUM_THREADS = OMP_NUM_THREADS = --blas-threads
(default 1), so dofc's LAPACK/CHOLMOD and SciPy's run on the same number of threads.
Both children get the same environment (OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE removed unless
--keep-openblas-env) and use the same libblas.so.3 / liblapack.so.3, recorded in the JSON.

Every process is timed from spawn to exit (wall) and its peak RSS is the ru_maxrss that wait4
reports for it. The SciPy child also times its eigensolver call alone; dofc reports
timing_s.modal (the eigensolver) and timing_s.total (validation + modal + design) itself.
Frequencies are checked against omega_j = 2 sqrt(k/m) sin(j pi / (2 (N + 1))).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
SPRING = 10.0  # N/m, every spring
MASS = 1.0  # kg, every mass (dofc's default)
PAIRS = 8
MODAL_DAMPING = "0.005"
ADDED_DAMPING = ",".join(["0.05"] * PAIRS)
DENSE_LIMIT = 2000  # dofc solves N <= this densely for all N modes
PYTHON = "/usr/bin/python3"  # Debian's, with Debian's numpy and scipy

# The SciPy child. argv: mode (sparse|dense), directory with M.mtx and K.mtx, k (sparse).
# Prints one JSON line.
SCIPY_CHILD = r"""
import json, os, sys, time
t0 = time.perf_counter()
import numpy as np
import scipy
import scipy.io
import scipy.linalg
import scipy.sparse.linalg
t_import = time.perf_counter() - t0
mode, directory = sys.argv[1], sys.argv[2]
t1 = time.perf_counter()
m = scipy.io.mmread(os.path.join(directory, "M.mtx")).tocsc()
k = scipy.io.mmread(os.path.join(directory, "K.mtx")).tocsc()
t_read = time.perf_counter() - t1
if mode == "dense":
    m = m.toarray()
    k = k.toarray()
t2 = time.perf_counter()
c2 = time.process_time()
if mode == "sparse":
    count = int(sys.argv[3])
    w, v = scipy.sparse.linalg.eigsh(k, k=count, M=m, sigma=0, which="LM")
else:
    w, v = scipy.linalg.eigh(k, m)
t_solve = time.perf_counter() - t2
c_solve = time.process_time() - c2
w = np.sort(w)

def blas_info():
    info = {}
    try:
        import threadpoolctl
        info["threadpoolctl"] = threadpoolctl.threadpool_info()
    except ImportError:
        info["threadpoolctl"] = None
    libs = set()
    with open("/proc/self/maps") as f:
        for line in f:
            parts = line.split()
            if len(parts) >= 6 and any(s in parts[5] for s in ("blas", "lapack", "mkl", "blis")):
                libs.add(os.path.realpath(parts[5]))
    info["loaded_libraries"] = sorted(libs)
    try:
        import ctypes
        ob = ctypes.CDLL("libopenblas.so.0")
        ob.openblas_get_corename.restype = ctypes.c_char_p
        info["openblas_core"] = ob.openblas_get_corename().decode()
        info["openblas_threads"] = ob.openblas_get_num_threads()
    except (OSError, AttributeError):
        info["openblas_core"] = None
    try:
        cfg = np.__config__
        opt = getattr(cfg, "blas_opt_info", None) or {}
        lap = getattr(cfg, "lapack_opt_info", None) or {}
        info["numpy_blas_opt_libraries"] = opt.get("libraries")
        info["numpy_lapack_opt_libraries"] = lap.get("libraries")
    except Exception as e:  # numpy >= 1.26 has another layout
        info["numpy_config_error"] = repr(e)
    info["env"] = {key: os.environ.get(key) for key in (
        "OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
        "MKL_NUM_THREADS")}
    return info

print(json.dumps({
    "eigenvalues": [float(x) for x in w],
    "import_s": t_import,
    "read_s": t_read,
    "solve_s": t_solve,
    "solve_cpu_s": c_solve,
    "numpy": np.__version__,
    "scipy": scipy.__version__,
    "python": sys.version.split()[0],
    "blas": blas_info(),
}))
"""


def analytic(n: int, count: int) -> list[float]:
    scale = 2.0 * math.sqrt(SPRING / MASS)
    return [scale * math.sin(j * math.pi / (2.0 * (n + 1))) for j in range(1, count + 1)]


def max_rel_error(values: list[float], exact: list[float]) -> float:
    return max(abs(v - e) / e for v, e in zip(values, exact))


CLOCK_TICK = os.sysconf("SC_CLK_TCK")


def busy_cpu_s() -> float:
    """CPU seconds the whole machine has been busy (all cores), from /proc/stat."""
    with open("/proc/stat") as f:
        fields = [int(x) for x in f.readline().split()[1:]]
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    return (sum(fields[:8]) - idle) / CLOCK_TICK


def wait_idle(max_wait_s: float, threshold: float = 0.15) -> dict:
    """Waits (at most max_wait_s) until the machine is idle: busy < threshold of one core over
    a 1 s window. Other work on the machine (a build, a test run) skews every timing."""
    start = time.monotonic()
    busy = 0.0
    while True:
        b0 = busy_cpu_s()
        time.sleep(1.0)
        busy = busy_cpu_s() - b0
        if busy < threshold or time.monotonic() - start >= max_wait_s:
            return {"waited_s": round(time.monotonic() - start, 1), "busy_cores": round(busy, 2),
                    "idle": busy < threshold}
        time.sleep(2.0)


WAIT_IDLE_S = 0.0  # set from --wait-idle


def run_measured(cmd: list[str], env: dict | None = None) -> dict:
    """Runs cmd to completion; wall time from spawn to reaped exit, peak RSS from wait4."""
    idle = wait_idle(WAIT_IDLE_S) if WAIT_IDLE_S > 0 else None
    load = os.getloadavg()[0]
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        busy0 = busy_cpu_s()
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, env=env)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        busy1 = busy_cpu_s()
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return {
            "cmd": cmd,
            "returncode": proc.returncode,
            "wall_s": wall,
            "user_s": usage.ru_utime,
            "sys_s": usage.ru_stime,
            "peak_rss_mb": usage.ru_maxrss / 1024.0,  # Linux: KiB
            # CPU time other processes used meanwhile (machine busy time minus the child's):
            # well above 0 means the run competed for the 2 cores and its time is suspect.
            "other_cpu_s": max(0.0, busy1 - busy0 - usage.ru_utime - usage.ru_stime),
            "wait_idle": idle,
            "loadavg_1min": load,
            "stdout": out.read().decode(errors="replace"),
            "stderr": err.read().decode(errors="replace"),
        }


KEEP_OPENBLAS_ENV = False  # set from --keep-openblas-env
BLAS_THREADS = 1  # set from --blas-threads


def bench_env() -> dict:
    """The environment of both children (dofc and SciPy use the same OpenBLAS)."""
    env = dict(os.environ)
    if not KEEP_OPENBLAS_ENV:
        for key in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
            env.pop(key, None)
    env["OPENBLAS_NUM_THREADS"] = str(BLAS_THREADS)
    env["OMP_NUM_THREADS"] = str(BLAS_THREADS)
    return env


def summarize(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "all": values}


def run_dofc(dofc: str, args: list[str], n_check: int, n: int, exact_known: bool = True) -> dict:
    r = run_measured([dofc, "design", *args, "--json"], env=bench_env())
    if r["returncode"] != 0:
        raise RuntimeError(f"dofc failed ({r['returncode']}): {' '.join(r['cmd'])}\n{r['stderr']}")
    j = json.loads(r["stdout"])
    freqs = j["frequencies"]
    exact = analytic(n, len(freqs)) if exact_known else None
    rec = {k: r[k] for k in ("wall_s", "user_s", "sys_s", "peak_rss_mb", "other_cpu_s",
                             "wait_idle", "loadavg_1min")}
    rec.update({
        "modal_s": j["timing_s"]["modal"],
        "total_s": j["timing_s"]["total"],
        "read_s": j["timing_s"].get("read"),
        "phases_s": {k: v for k, v in j["timing_s"].items() if k not in ("total", "read")},
        "huge_pages": j.get("heap", {}).get("huge_pages"),
        "outside_design_s": r["wall_s"] - j["timing_s"]["total"],
        "modes": j["modal"]["modes"],
        "method": j["modal"]["method"],
        "restarts": j["modal"].get("restarts"),
        "stable": j["stable"],
        "stations": j["stations"],
        "frequencies_first": freqs[:n_check],
        "max_rel_err_first8": max_rel_error(freqs[:n_check], exact[:n_check]) if exact else None,
        "max_rel_err_all_computed": max_rel_error(freqs, exact) if exact else None,
    })
    return rec


def run_scipy(mode: str, directory: str, n: int, count: int, n_check: int,
              exact_known: bool = True) -> dict:
    cmd = [PYTHON, "-c", SCIPY_CHILD, mode, directory]
    if mode == "sparse":
        cmd.append(str(count))
    r = run_measured(cmd, env=bench_env())
    if r["returncode"] != 0:
        raise RuntimeError(f"SciPy child failed ({r['returncode']}):\n{r['stderr']}")
    j = json.loads(r["stdout"].strip().splitlines()[-1])
    freqs = [math.sqrt(max(w, 0.0)) for w in j["eigenvalues"]]
    exact = analytic(n, len(freqs)) if exact_known else None
    rec = {k: r[k] for k in ("wall_s", "user_s", "sys_s", "peak_rss_mb", "other_cpu_s",
                             "wait_idle", "loadavg_1min")}
    rec.update({
        "solve_s": j["solve_s"],
        "solve_cpu_s": j["solve_cpu_s"],
        "read_s": j["read_s"],
        "import_s": j["import_s"],
        "modes": len(freqs),
        "frequencies_first": freqs[:n_check],
        "max_rel_err_first8": max_rel_error(freqs[:n_check], exact[:n_check]) if exact else None,
        "max_rel_err_all_computed": max_rel_error(freqs, exact) if exact else None,
        "versions": {"numpy": j["numpy"], "scipy": j["scipy"], "python": j["python"]},
        "blas": j["blas"],
    })
    return rec


def aggregate(runs: list[dict]) -> dict:
    out = {}
    out["runs"] = [{k: r.get(k) for k in ("wall_s", "user_s", "sys_s", "peak_rss_mb",
                                          "other_cpu_s", "wait_idle", "loadavg_1min", "modal_s",
                                          "total_s", "solve_s", "solve_cpu_s", "read_s",
                                          "phases_s", "huge_pages")}
                   for r in runs]
    for r in runs:
        r["cpu_s"] = r["user_s"] + r["sys_s"]
    for key in ("wall_s", "cpu_s", "user_s", "sys_s", "peak_rss_mb", "other_cpu_s", "modal_s",
                "total_s", "outside_design_s", "solve_s", "solve_cpu_s", "read_s", "import_s"):
        if key in runs[0] and runs[0][key] is not None:
            out[key] = summarize([r[key] for r in runs])
    last = runs[-1]
    for key in ("modes", "method", "restarts", "stable", "stations", "frequencies_first",
                "max_rel_err_first8", "max_rel_err_all_computed", "versions", "blas",
                "huge_pages"):
        if key in last:
            out[key] = last[key]
    for key in ("max_rel_err_first8", "max_rel_err_all_computed"):
        values = [r[key] for r in runs if r[key] is not None]
        out[key] = max(values) if values else None
    out["loadavg_1min"] = summarize([r["loadavg_1min"] for r in runs])
    return out


def agreement(a: list[float], b: list[float]) -> float:
    return max(abs(x - y) / abs(y) for x, y in zip(a, b))


def make_chain(dofc: str, n: int, directory: str) -> None:
    subprocess.run([dofc, "model", "chain", "--chain", str(n), "--chain-springs", str(SPRING),
                    "--boundary", "FIXED_FIXED", "--out", directory],
                   check=True, stdout=subprocess.DEVNULL)


def write_mtx_lower(path: str, rows, cols, vals, n: int) -> None:
    """Writes the lower triangle (rows >= cols, 0-based, summed duplicates) as symmetric
    coordinate Matrix Market with 17 significant digits, column by column as dofc writes."""
    import numpy as np
    order = np.lexsort((rows, cols))
    rows, cols, vals = rows[order], cols[order], vals[order]
    with open(path, "w") as f:
        f.write("%%MatrixMarket matrix coordinate real symmetric\n% written by design_bench.py\n")
        f.write(f"{n} {n} {len(vals)}\n")
        np.savetxt(f, np.column_stack([rows + 1, cols + 1, vals]), fmt="%d %d %.17g")


def lower_coo(matrix):
    import scipy.sparse as sp
    low = sp.tril(sp.coo_matrix(matrix)).tocoo()
    low.sum_duplicates()
    return low.row.astype(int), low.col.astype(int), low.data


def make_random_chain(n: int, directory: str, seed: int = 19) -> None:
    """FIXED_FIXED chain with masses and springs uniform in [0.5, 2] (seeded)."""
    import numpy as np
    import scipy.sparse as sp
    rng = np.random.default_rng(seed)
    m = rng.uniform(0.5, 2.0, n)
    k = rng.uniform(0.5, 2.0, n + 1) * SPRING  # spring i joins mass i - 1 and mass i
    diag = k[:-1] + k[1:]
    kmat = sp.diags([diag, -k[1:-1]], [0, -1], shape=(n, n))
    os.makedirs(directory, exist_ok=True)
    idx = np.arange(n)
    write_mtx_lower(os.path.join(directory, "M.mtx"), idx, idx, m, n)
    write_mtx_lower(os.path.join(directory, "K.mtx"), *lower_coo(kmat), n)


def plate_grid(target_dof: int) -> int:
    """Elements per side of a square plate whose clamped model has about target_dof DOF."""
    return max(2, round(math.sqrt(target_dof / 2.0)) - 1)


def make_plate(target_dof: int, directory: str, e_mod: float = 1.0e4) -> int:
    """A square plate, ne x ne bilinear (Q4) plane-stress elements of side 1 m, thickness 1,
    Young's modulus e_mod [Pa] (default 1e4), nu = 0.3, density 1 kg/m^3; consistent mass; the
    edge x = 0 clamped. Two DOF (u, v) per free node, numbered node by node along x then y.
    Returns N."""
    import numpy as np
    import scipy.sparse as sp
    ne = plate_grid(target_dof)
    nu, rho = 0.3, 1.0
    dmat = e_mod / (1 - nu * nu) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    gauss = [-1 / math.sqrt(3), 1 / math.sqrt(3)]
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    ke = np.zeros((8, 8))
    me = np.zeros((8, 8))
    for xi in gauss:
        for eta in gauss:
            shape = np.array([(1 + a * xi) * (1 + b * eta) / 4 for a, b in corners])
            dxi = np.array([a * (1 + b * eta) / 4 for a, b in corners])
            deta = np.array([b * (1 + a * xi) / 4 for a, b in corners])
            jac = 0.5  # x = (xi + 1) / 2 for a unit element: dx/dxi = 1/2
            dx, dy = dxi / jac, deta / jac
            bmat = np.zeros((3, 8))
            bmat[0, 0::2] = dx
            bmat[1, 1::2] = dy
            bmat[2, 0::2] = dy
            bmat[2, 1::2] = dx
            ke += bmat.T @ dmat @ bmat * jac * jac
            nmat = np.zeros((2, 8))
            nmat[0, 0::2] = shape
            nmat[1, 1::2] = shape
            me += rho * nmat.T @ nmat * jac * jac
    nodes = ne + 1
    # Element node numbers (counter-clockwise), then their DOF.
    ex, ey = np.meshgrid(np.arange(ne), np.arange(ne), indexing="ij")
    ex, ey = ex.ravel(), ey.ravel()
    node = lambda x, y: y * nodes + x  # noqa: E731
    conn = np.column_stack([node(ex, ey), node(ex + 1, ey), node(ex + 1, ey + 1), node(ex, ey + 1)])
    dof = np.empty((conn.shape[0], 8), dtype=np.int64)
    dof[:, 0::2] = 2 * conn
    dof[:, 1::2] = 2 * conn + 1
    rows = np.repeat(dof, 8, axis=1).ravel()
    cols = np.tile(dof, (1, 8)).ravel()
    total = 2 * nodes * nodes
    kfull = sp.coo_matrix((np.tile(ke.ravel(), len(dof)), (rows, cols)), shape=(total, total))
    mfull = sp.coo_matrix((np.tile(me.ravel(), len(dof)), (rows, cols)), shape=(total, total))
    free = np.ones(total, dtype=bool)
    clamped = node(0, np.arange(nodes))
    free[2 * clamped] = False
    free[2 * clamped + 1] = False
    keep = np.flatnonzero(free)
    kmat = kfull.tocsr()[keep][:, keep]
    mmat = mfull.tocsr()[keep][:, keep]
    n = len(keep)
    os.makedirs(directory, exist_ok=True)
    write_mtx_lower(os.path.join(directory, "M.mtx"), *lower_coo(mmat), n)
    write_mtx_lower(os.path.join(directory, "K.mtx"), *lower_coo(kmat), n)
    return n


def make_structure(dofc: str, kind: str, target: int, directory: str) -> int:
    """Writes M.mtx and K.mtx of a chain, random chain or plate of about `target` DOF; returns N."""
    if kind == "plate":
        return make_plate(target, directory)
    if kind == "chain":
        make_chain(dofc, target, directory)
    else:
        make_random_chain(target, directory)
    return target


def dense_stations(n: int) -> list[int]:
    # x_i = i (N+1) / 9: the first 8 mode shapes there form a DST-I matrix (well conditioned).
    return [round(i * (n + 1) / (PAIRS + 1)) for i in range(1, PAIRS + 1)]


def machine_info(dofc: str) -> dict:
    info = {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "hostname": platform.node(),
        "kernel": platform.release(),
        "nproc": len(os.sched_getaffinity(0)),
        "cpu_count": os.cpu_count(),
        "cpu_model": None,
        "mem_total_gib": None,
        "dofc": dofc,
        "dofc_git_describe": None,  # of the source tree at run time
        "dofc_binary_mtime": None,
        "env": {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE",
                                               "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")},
        "dofc_linked_blas": [],
        "loadavg_at_start": os.getloadavg(),
    }
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu_model"] = line.split(":", 1)[1].strip()
                    break
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemTotal"):
                    info["mem_total_gib"] = round(int(line.split()[1]) / 1024 / 1024, 1)
    except OSError:
        pass
    try:
        info["dofc_binary_mtime"] = datetime.datetime.fromtimestamp(
            os.path.getmtime(dofc)).astimezone().isoformat(timespec="seconds")
    except OSError:
        pass
    try:
        info["dofc_git_describe"] = subprocess.run(
            ["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True,
            text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    try:
        ldd = subprocess.run(["ldd", dofc], capture_output=True, text=True).stdout
        for line in ldd.splitlines():
            if any(s in line for s in ("blas", "lapack", "cholmod", "gomp")):
                parts = line.split("=>")
                lib = parts[-1].split("(")[0].strip()
                info["dofc_linked_blas"].append(
                    f"{parts[0].strip()} -> {os.path.realpath(lib) if lib else '?'}")
    except OSError:
        pass
    return info


def fmt_s(x: float) -> str:
    return f"{x:.3f}" if x < 10 else f"{x:.1f}"


def fmt_err(x) -> str:
    return "–" if x is None else f"{x:.1e}"


def table(cases: list[dict]) -> str:
    lines = [
        "Whole process (spawn to exit, median [s]): dofc design (read, validate, modes, placement, "
        "gains, closed loop, certificate, JSON) vs python (import, mmread, eigsh/eigh)",
        "",
        "| case | modes | dofc median [s] | SciPy median [s] | ratio dofc/SciPy | CPU user+sys "
        "median (dofc, SciPy) [s] | CPU ratio | dofc peak RSS [MB] | "
        "SciPy peak RSS [MB] | max rel. freq error (dofc, SciPy) | load avg (1 min) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        d, s = c["dofc"], c["scipy"]
        dw, sw = d["wall_s"]["median"], s["wall_s"]["median"]
        dc, sc = d["cpu_s"]["median"], s["cpu_s"]["median"]
        load = d["loadavg_1min"]
        lines.append(
            f"| {c['label']} | {c['modes']} | {fmt_s(dw)} (min {fmt_s(d['wall_s']['min'])}) | {fmt_s(sw)} "
            f"(min {fmt_s(s['wall_s']['min'])}) | {dw / sw:.2f} | {fmt_s(dc)}, {fmt_s(sc)} | "
            f"{dc / sc:.2f} | {d['peak_rss_mb']['median']:.0f} | "
            f"{s['peak_rss_mb']['median']:.0f} | {fmt_err(d['max_rel_err_first8'])}, "
            f"{fmt_err(s['max_rel_err_first8'])} | {load['min']:.1f}-{load['max']:.1f} |")
    lines.append("")
    lines.append("Kernel (matrices in memory, same mode count, median [s]): dofc timing_s.modal vs "
                 "SciPy's eigsh/eigh call; dofc phases from its JSON")
    lines.append("")
    lines.append("| case | modes | dofc modal | SciPy solve | ratio "
                 "| dofc read (timing_s.read) "
                 "| SciPy mmread + tocsc | ratio | dofc total (validate+modal+design) "
                 "| dofc wall - total (start, read, JSON) | SciPy import "
                 "| other CPU, max of runs (dofc, SciPy) |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for c in cases:
        d, s = c["dofc"], c["scipy"]
        dm, ss = d["modal_s"]["median"], s["solve_s"]["median"]
        dr = d.get("read_s", {}).get("median")
        sr = s["read_s"]["median"]
        read = f"{fmt_s(dr)} | {fmt_s(sr)} | {dr / sr:.2f}" if dr is not None else "– | – | –"
        lines.append(
            f"| {c['label']} | {c['modes']} | {fmt_s(dm)} | {fmt_s(ss)} | {dm / ss:.2f} | "
            f"{read} | "
            f"{fmt_s(d['total_s']['median'])} | {fmt_s(d['outside_design_s']['median'])} | "
            f"{fmt_s(s['import_s']['median'])} | "
            f"{d['other_cpu_s']['max']:.2f}, {s['other_cpu_s']['max']:.2f} |")
    return "\n".join(lines)


def interleaved(rep: int, run_dofc_side, run_scipy_side) -> None:
    """One repeat of both sides, alternating which goes first (dofc on even repeats)."""
    sides = [run_dofc_side, run_scipy_side]
    for side in sides if rep % 2 == 0 else reversed(sides):
        side()


def parse_sizes(text: str) -> list[int]:
    return [int(x.replace("_", "")) for x in text.split(",") if x.strip()]


def default_dofc() -> str:
    build = os.environ.get("DOFC_BUILD_DIR", str(ROOT / "build"))
    return str(Path(build) / "nodes" / "dofc" / "dofc")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dofc", default=default_dofc(), help="dofc binary (default "
                    "$DOFC_BUILD_DIR/nodes/dofc/dofc, DOFC_BUILD_DIR defaulting to build/)")
    ap.add_argument("--sizes", default="10000,100000,1000000",
                    help="sparse chain sizes N (> 2000), comma separated")
    ap.add_argument("--dense-sizes", default="1000,2000",
                    help="dense chain sizes N (<= 2000), comma separated; '' for none")
    ap.add_argument("--dense-plate-sizes", default="1000,2000",
                    help="approximate DOF (<= 2000) of the dense plates with a consistent mass "
                    "matrix; '' for none")
    ap.add_argument("--blas-threads", type=int, default=1,
                    help="OPENBLAS_NUM_THREADS and OMP_NUM_THREADS of both children (default 1)")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each measurement (default 3)")
    ap.add_argument("--criterion", default="conditioning", choices=["thesis", "conditioning"],
                    help="placement criterion for the sparse --place 8 runs (default "
                    "conditioning: with exactly 8 modes of a uniform chain the thesis criterion "
                    "picks stations whose Theta_I is singular and dofc exits 2)")
    ap.add_argument("--no-residual-line", action="store_true",
                    help="skip the default-residual (18-mode) line")
    ap.add_argument("--json-out", default=str(HERE / "results" / "design_bench.json"))
    ap.add_argument("--wait-idle", type=float, default=60.0,
                    help="before each run wait up to this many seconds for the machine to be "
                    "idle (default 60; 0 = never wait)")
    ap.add_argument("--random-chain-sizes", default="100000",
                    help="sizes of the chain with random masses and springs; '' for none")
    ap.add_argument("--plate-sizes", default="100000",
                    help="approximate DOF of the clamped 2-D FE plates; '' for none")
    ap.add_argument("--repeat-large", type=int, default=1,
                    help="runs of each measurement for N >= 1e6 (default 1)")
    ap.add_argument("--keep-openblas-env", action="store_true",
                    help="pass OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE on to both children (default: "
                    "removed for both)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary matrix directory")
    args = ap.parse_args()
    global WAIT_IDLE_S, KEEP_OPENBLAS_ENV, BLAS_THREADS
    WAIT_IDLE_S = args.wait_idle
    KEEP_OPENBLAS_ENV = args.keep_openblas_env
    BLAS_THREADS = args.blas_threads
    # SIGTERM runs the finally blocks too (the temporary directory is removed).
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))

    dofc = os.path.abspath(args.dofc)
    if not os.access(dofc, os.X_OK):
        print(f"design_bench: no dofc binary at {dofc}; build it or pass --dofc", file=sys.stderr)
        return 2
    sizes = parse_sizes(args.sizes)
    dense_sizes = parse_sizes(args.dense_sizes)
    dense_plate_sizes = parse_sizes(args.dense_plate_sizes)
    random_sizes = parse_sizes(args.random_chain_sizes)
    plate_sizes = parse_sizes(args.plate_sizes)
    for n in sizes:
        if n <= DENSE_LIMIT:
            ap.error(f"--sizes: N = {n} would take dofc's dense path; use --dense-sizes")
    for n in dense_sizes:
        if n > DENSE_LIMIT:
            ap.error(f"--dense-sizes: N = {n} > {DENSE_LIMIT} would take dofc's sparse path")

    info = machine_info(dofc)
    print(f"# design_bench: {info['cpu_model']}, nproc {info['nproc']}, "
          f"{info['mem_total_gib']} GiB, dofc {info['dofc_git_describe']}", flush=True)
    tmp = tempfile.mkdtemp(prefix="dofc-design-bench-")
    cases = []
    try:
        dense_cases = [("chain", n) for n in dense_sizes]
        dense_cases += [("plate", n) for n in dense_plate_sizes]
        for kind, target in dense_cases:
            d = os.path.join(tmp, f"dense-{kind}-{target}")
            n = make_structure(dofc, kind, target, d)
            placement = (["--stations", ",".join(map(str, dense_stations(n)))] if kind == "chain"
                         else ["--place", str(PAIRS), "--criterion", args.criterion])
            if n > DENSE_LIMIT:
                raise SystemExit(f"design_bench: dense {kind} of {n} DOF > {DENSE_LIMIT}")
            exact_known = kind == "chain"
            dofc_args = ["--mass", os.path.join(d, "M.mtx"), "--stiffness",
                         os.path.join(d, "K.mtx"), "--modal-damping", MODAL_DAMPING, *placement,
                         "--added-damping", ADDED_DAMPING]
            dr, sr = [], []
            for rep in range(args.repeat):
                interleaved(rep, lambda: dr.append(run_dofc(dofc, dofc_args, PAIRS, n, exact_known)),
                            lambda: sr.append(run_scipy("dense", d, n, n, PAIRS, exact_known)))
                print(f"  dense {kind} N={n} run {rep + 1}: dofc {dr[-1]['wall_s']:.3f} s "
                      f"(modal {dr[-1]['modal_s']:.3f}), SciPy {sr[-1]['wall_s']:.3f} s (eigh "
                      f"{sr[-1]['solve_s']:.3f}), load {os.getloadavg()[0]:.1f}", flush=True)
            da, sa = aggregate(dr), aggregate(sr)
            how = ("lumped M: dofc MRRR on the tridiagonal standard problem" if kind == "chain"
                   else "consistent M: dofc dsygvd")
            cases.append({
                "label": f"dense {kind} N={n}: all {n} modes ({how}) vs scipy.linalg.eigh",
                "kind": "dense", "structure": kind, "n": n, "modes": n, "dofc_args": dofc_args,
                "dofc": da, "scipy": sa,
                "dofc_vs_scipy_first8": agreement(da["frequencies_first"], sa["frequencies_first"]),
            })
        sparse_cases = [("chain", n) for n in sizes]
        sparse_cases += [("random chain", n) for n in random_sizes]
        sparse_cases += [("plate", n) for n in plate_sizes]
        for kind, target in sparse_cases:
            d = os.path.join(tmp, f"{kind.replace(' ', '-')}-{target}")
            n = make_structure(dofc, kind, target, d)
            exact_known = kind == "chain"
            files = ["--mass", os.path.join(d, "M.mtx"), "--stiffness", os.path.join(d, "K.mtx")]
            common = [*files, "--modal-damping", MODAL_DAMPING, "--place", str(PAIRS),
                      "--added-damping", ADDED_DAMPING, "--criterion", args.criterion]
            lines = [("8", [*common, "--residual-modes", "0"], PAIRS)]
            if not args.no_residual_line:
                lines.append(("18 (default residual)", common, PAIRS + max(PAIRS, 10)))
            runs = {name: ([], []) for name, _, _ in lines}
            repeat = args.repeat if n < 1000000 else min(args.repeat, args.repeat_large)
            for rep in range(repeat):
                for name, dofc_args, k in lines:
                    dr, sr = runs[name]
                    interleaved(rep, lambda: dr.append(run_dofc(dofc, dofc_args, PAIRS, n,
                                                                exact_known)),
                                lambda: sr.append(run_scipy("sparse", d, n, k, PAIRS, exact_known)))
                    print(f"  sparse {kind} N={n} {name} modes run {rep + 1}: dofc "
                          f"{dr[-1]['wall_s']:.3f} s (modal {dr[-1]['modal_s']:.3f}), SciPy "
                          f"{sr[-1]['wall_s']:.3f} s (eigsh {sr[-1]['solve_s']:.3f}), load "
                          f"{os.getloadavg()[0]:.1f}", flush=True)
            for name, dofc_args, k in lines:
                dr, sr = runs[name]
                da, sa = aggregate(dr), aggregate(sr)
                size = f"{n:.0e}".replace("e+0", "e") if kind != "plate" else f"{n}"
                cases.append({
                    "label": f"{kind} N={size}: {name} modes, eigsh k={k}",
                    "kind": "sparse", "structure": kind, "n": n, "modes": k,
                    "dofc_args": dofc_args, "dofc": da, "scipy": sa,
                    "dofc_vs_scipy_first8": agreement(da["frequencies_first"],
                                                      sa["frequencies_first"]),
                })
    finally:
        if args.keep:
            print(f"# matrices kept in {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)

    md = table(cases)
    print()
    print(md)
    print()
    for c in cases:
        print(f"- {c['label']}: dofc vs SciPy first 8 frequencies agree to "
              f"{c['dofc_vs_scipy_first8']:.1e} (relative)")
    blas = cases[0]["scipy"]["blas"] if cases else None
    if blas:
        libs = [x for x in blas["loaded_libraries"] if "dist-packages" not in x]
        print(f"- SciPy child BLAS/LAPACK: {libs}, threadpoolctl: "
              f"{'absent' if blas['threadpoolctl'] is None else blas['threadpoolctl']}")
    print(f"- dofc links: {info['dofc_linked_blas']}")

    info["loadavg_at_end"] = os.getloadavg()
    result = {
        "benchmark": "tests/bench/design_bench.py",
        "machine": info,
        "parameters": {"spring_n_per_m": SPRING, "mass_kg": MASS, "pairs": PAIRS,
                       "modal_damping": MODAL_DAMPING, "added_damping": ADDED_DAMPING,
                       "repeat": args.repeat, "repeat_large": args.repeat_large,
                       "criterion": args.criterion, "sizes": sizes, "dense_sizes": dense_sizes,
                       "dense_plate_sizes": dense_plate_sizes, "blas_threads": BLAS_THREADS,
                       "random_chain_sizes": random_sizes, "plate_sizes": plate_sizes,
                       "openblas_env_kept": args.keep_openblas_env},
        "cases": cases,
        "table_markdown": md,
    }
    out = Path(args.json_out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"\n# raw results: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
