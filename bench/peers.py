#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-2.0-or-later
"""Times two peer turbulence-box generators from PyPI, hipersim and mannrs, on the grids that
gustcue generates, so `make bench` can show our generator side by side with them.

Run it with the python of the venv that bench/peers.sh makes (the peers live only there).
Imports only the standard library; each measured run is a fresh child process (this same file
with --child), which imports its peer, times the generation call with time.perf_counter (after
the imports) and exits. The parent takes the child's peak RSS from os.wait4's rusage, so every
run has its own peak (RUSAGE_CHILDREN in the parent is a maximum over all children waited for).
The child also reports its own RUSAGE_SELF peak and its RSS after imports (the baseline).

Field definition (the same for every peer): isotropic von Karman, i.e. Mann's model with
Gamma = 0, sigma = 1 m/s per component, integral length scale L = 762 m, spacing 5 m in x, y and z,
fixed seed 1, float32 output (both peers generate float32 natively; neither offers float64),
and a periodic box like gustcue's (one FFT grid of exactly NX x NY x NZ: hipersim
double_xyz = (0, 0, 0), mannrs aperiodic_x/y/z = False). --aperiodic keeps instead the peers'
default of doubling the box in y and z (about 4x the memory and 3-4x the time).
Mann's length scale is the von Karman "a": L_mann = 1.33898 * 762 m = 1020.3 m. Mann's
energy spectrum E(k) = ae L_mann^(5/3) (k L_mann)^4 / (1 + (k L_mann)^2)^(17/6) equals von Karman's
1.45276 sigma^2 a (a k)^4 / (1 + (a k)^2)^(17/6) with ae = alpha*eps^(2/3) = 1.45276 sigma^2 a^(-2/3)
= 0.014334 m^(4/3)/s^2. Each peer's own defaults are kept otherwise (hipersim: one CPU, no
high-frequency compensation; mannrs: parallel on all cores, sinc correction), and are printed.

Output, one line per (peer, grid):
    peer NAME VERSION grid NXxNYxNZ wall_s W peak_MiB M
or  peer NAME unavailable: REASON
plus "versions ..." and "debug ..." lines (box shape, dtype, spacing, variances, baseline RSS).
Exits 0 even when a peer is missing or fails (it is a benchmark); says so loudly on stdout and stderr.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

PEERS = ("hipersim", "mannrs")
GRIDS = ((8192, 32, 32), (4096, 64, 64))
SPACING_M = 5.0
L_INTEGRAL_M = 762.0
SIGMA_MS = 1.0
SEED = 1
A_OVER_L = 1.33898          # von Karman a = 1.33898 L (REFERENCE.md section 2)
E_CONST = 1.45276           # (55/9) Gamma(5/6) / (sqrt(pi) Gamma(1/3))
L_MANN_M = A_OVER_L * L_INTEGRAL_M
AE = E_CONST * SIGMA_MS ** 2 * L_MANN_M ** (-2.0 / 3.0)
SLOW_RUN_S = 10.0           # a first run slower than this is not repeated
RESULT_TAG = "@@peers-result "


def grid_name(g):
    return "x".join(str(n) for n in g)


def parse_grid(s):
    try:
        g = tuple(int(n) for n in s.lower().split("x"))
    except ValueError:
        g = ()
    if len(g) != 3 or min(g) < 2:
        raise argparse.ArgumentTypeError("grid must look like 8192x32x32")
    return g


def pkg_version(name):
    from importlib import metadata
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


# ---------------------------------------------------------------- child side (one run)

def rss_now_kib():
    """Current RSS of this process (VmRSS), KiB, or -1."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return -1


def gen_hipersim(nx, ny, nz, d, periodic):
    import hipersim
    extra = {"double_xyz": (False, False, False)} if periodic else {}
    t0 = time.perf_counter()
    mtf = hipersim.MannTurbulenceField.generate(
        alphaepsilon=AE, L=L_MANN_M, Gamma=0.0, Nxyz=(nx, ny, nz), dxyz=(d, d, d),
        seed=SEED, HighFreqComp=0, **extra)
    wall = time.perf_counter() - t0
    uvw = mtf.uvw                       # (3, Nx, Ny, Nz)
    comps = [uvw[i] for i in range(3)]
    info = {"spacing_m": [float(v) for v in (mtf.dx, mtf.dy, mtf.dz)],
            "options": "n_cpu=%s double_xyz=%s HighFreqComp=0" %
                       (mtf.n_cpu, tuple(bool(b) for b in mtf.double_xyz))}
    return wall, comps, info


def gen_mannrs(nx, ny, nz, d, periodic):
    import mannrs
    # mannrs takes box lengths: its wavenumbers are k = m / Lx (cycles/m) with Nyquist N/(2 Lx),
    # i.e. spacing Lx/Nx, so Lx = Nx d gives the 5 m grid (its Windfield axes print Lx/(Nx-1)).
    extra = {"aperiodic_x": False, "aperiodic_y": False, "aperiodic_z": False} if periodic else {}
    t0 = time.perf_counter()
    st = mannrs.Stencil(L=L_MANN_M, gamma=0.0, Lx=nx * d, Ly=ny * d, Lz=nz * d,
                        Nx=nx, Ny=ny, Nz=nz, **extra).build(parallel=True)
    t1 = time.perf_counter()
    wf = st.turbulence(AE, SEED, parallel=True)
    wall = time.perf_counter() - t0
    spec = st.params.stencil_spec
    axes_dx = [float(a[1] - a[0]) for a in (wf.x, wf.y, wf.z)]
    info = {"spacing_m": [spec.Lx / nx, spec.Ly / ny, spec.Lz / nz],
            "axes_spacing_m": axes_dx,
            "stencil_s": t1 - t0, "turbulence_s": wall - (t1 - t0),
            "options": "parallel=True aperiodic_xyz=%s sinc_thres=%g" %
                       ((spec.aperiodic_x, spec.aperiodic_y, spec.aperiodic_z), spec.sinc_thres)}
    return wall, [wf.U, wf.V, wf.W], info


def child(peer, nx, ny, nz, periodic):
    import resource
    out = {"peer": peer, "grid": [nx, ny, nz]}
    try:
        import numpy  # noqa: F401  (imported before the clock starts, like the peer)
        __import__(peer)
        out["baseline_kib"] = rss_now_kib()
        gen = {"hipersim": gen_hipersim, "mannrs": gen_mannrs}[peer]
        wall, comps, info = gen(nx, ny, nz, SPACING_M, periodic)
        out["wall_s"] = wall
        out.update(info)
        out["shapes"] = [list(c.shape) for c in comps]
        out["dtypes"] = [str(c.dtype) for c in comps]
        out["var"] = [float(c.var(dtype="float64")) for c in comps]
        out["finite"] = all(bool(numpy.isfinite(c).all()) for c in comps)
        del comps
    except BaseException as e:  # report anything, including MemoryError, to the parent
        out["error"] = "%s: %s" % (type(e).__name__, str(e).strip().splitlines()[0][:300]
                                   if str(e).strip() else "")
    out["self_maxrss_kib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    sys.stdout.flush()
    print(RESULT_TAG + json.dumps(out), flush=True)


# ---------------------------------------------------------------- parent side

def run_child(peer, g, periodic, timeout):
    """One fresh process. Returns (result dict or None, reason, peak_kib from wait4)."""
    import tempfile
    cmd = [sys.executable, os.path.abspath(__file__), "--child", peer, grid_name(g),
           "periodic" if periodic else "aperiodic"]
    with tempfile.TemporaryFile("w+") as outf:
        p = subprocess.Popen(cmd, stdout=outf, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        deadline = time.monotonic() + timeout
        status = ru = None
        while True:
            pid, status, ru = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() > deadline:
                p.kill()
                pid, status, ru = os.wait4(p.pid, 0)
                p.returncode = -9
                return None, "timed out after %.0f s" % timeout, ru.ru_maxrss
            time.sleep(0.02)
        p.returncode = os.waitstatus_to_exitcode(status)
        outf.seek(0)
        text = outf.read()
    res = None
    for line in text.splitlines():
        if line.startswith(RESULT_TAG):
            res = json.loads(line[len(RESULT_TAG):])
    if res is None:
        tail = " | ".join(text.strip().splitlines()[-3:])[:400]
        return None, "child exited with status %d without a result (%s)" % (p.returncode, tail), \
            ru.ru_maxrss
    if "error" in res:
        return res, res["error"], ru.ru_maxrss
    want = [list(g)] * 3
    if res["shapes"] != want:
        return res, "box shape %s, asked for %s" % (res["shapes"], list(g)), ru.ru_maxrss
    if not res["finite"]:
        return res, "box holds NaN or Inf", ru.ru_maxrss
    return res, None, ru.ru_maxrss


def debug_line(peer, g, k, res, peak_kib):
    mib = 1.0 / 1024.0
    parts = ["debug peer %s grid %s run %d:" % (peer, grid_name(g), k),
             "u,v,w shape %s dtype %s" % ("x".join(map(str, res["shapes"][0])),
                                          "/".join(sorted(set(res["dtypes"])))),
             "spacing_m %s" % ",".join("%g" % v for v in res["spacing_m"])]
    if "axes_spacing_m" in res:
        parts.append("(its x,y,z axes say %s)" % ",".join("%.4g" % v for v in res["axes_spacing_m"]))
    parts.append("wall_s %.3f" % res["wall_s"])
    if "stencil_s" in res:
        parts.append("(stencil %.3f + turbulence %.3f)" % (res["stencil_s"], res["turbulence_s"]))
    parts.append("var_uvw %s" % ",".join("%.4f" % v for v in res["var"]))
    parts.append("rss_after_imports_MiB %.0f peak_MiB %.0f (child's own %.0f)" %
                 (res["baseline_kib"] * mib, peak_kib * mib, res["self_maxrss_kib"] * mib))
    parts.append(res["options"])
    return " ".join(parts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--child", nargs=3, metavar=("PEER", "GRID", "MODE"), help=argparse.SUPPRESS)
    ap.add_argument("--peers", default=",".join(PEERS),
                    help="comma-separated subset of %s (default: all)" % ",".join(PEERS))
    ap.add_argument("--grid", action="append", type=parse_grid, metavar="NXxNYxNZ",
                    help="grid to time (repeatable; default %s)" % " ".join(map(grid_name, GRIDS)))
    ap.add_argument("--runs", type=int, default=3, help="runs per (peer, grid); median reported")
    ap.add_argument("--aperiodic", action="store_true",
                    help="keep the peers' default doubled (aperiodic) y and z instead of a periodic "
                         "box like gustcue's")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds allowed for one run")
    a = ap.parse_args(argv)
    if a.child:
        child(a.child[0], *parse_grid(a.child[1]), a.child[2] == "periodic")
        return 0

    peers = [p.strip() for p in a.peers.split(",") if p.strip()]
    grids = a.grid or list(GRIDS)
    bad = [p for p in peers if p not in PEERS]
    if bad:
        ap.error("unknown peer(s) %s; known: %s" % (",".join(bad), ",".join(PEERS)))

    vers = {p: pkg_version(p) for p in peers}
    print("versions python %s numpy %s scipy %s %s" % (
        sys.version.split()[0], pkg_version("numpy") or "missing", pkg_version("scipy") or "missing",
        " ".join("%s %s" % (p, vers[p] or "missing") for p in peers)))
    print("field: isotropic von Karman (Mann Gamma=0), sigma %g m/s, L %g m (Mann L %.1f m, "
          "ae %.6f), spacing %g m, seed %d, float32, %s box; median of %d runs "
          "(1 when a run takes > %g s); peak = max RSS of the run's process" % (
              SIGMA_MS, L_INTEGRAL_M, L_MANN_M, AE, SPACING_M, SEED,
              "aperiodic (peers' default y,z doubling)" if a.aperiodic else "periodic",
              a.runs, SLOW_RUN_S))
    print("machine: %s cores, load average %s (other jobs on the machine inflate wall_s)" % (
        os.cpu_count(), " ".join("%.2f" % v for v in os.getloadavg())), flush=True)

    failed = []
    for peer in peers:
        if vers[peer] is None:
            print("peer %s unavailable: package not installed in %s (run bench/peers.sh)"
                  % (peer, sys.prefix), flush=True)
            failed.append(peer)
            continue
        for g in grids:
            walls, peaks, reason = [], [], None
            for k in range(1, max(1, a.runs) + 1):
                res, reason, peak_kib = run_child(peer, g, not a.aperiodic, a.timeout)
                if reason:
                    break
                print(debug_line(peer, g, k, res, peak_kib), flush=True)
                walls.append(res["wall_s"])
                peaks.append(peak_kib / 1024.0)
                if res["wall_s"] > SLOW_RUN_S:
                    break
            if reason:
                print("peer %s unavailable: %s grid %s run %d: %s"
                      % (peer, vers[peer], grid_name(g), len(walls) + 1, reason), flush=True)
                failed.append("%s@%s" % (peer, grid_name(g)))
                continue
            print("peer %s %s grid %s wall_s %.3f peak_MiB %.0f" % (
                peer, vers[peer], grid_name(g), statistics.median(walls),
                statistics.median(peaks)), flush=True)

    if failed:
        msg = ("\n*** WARNING: peer benchmark INCOMPLETE: no numbers for %s (see 'unavailable' "
               "lines above). Exiting 0 anyway: this is a benchmark, not a test. ***\n"
               % ", ".join(failed))
        print(msg, flush=True)
        print(msg, file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
