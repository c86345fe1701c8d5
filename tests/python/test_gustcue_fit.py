#!/usr/bin/python3
# SPDX-License-Identifier: GPL-2.0-or-later
"""Tests of tools/gustcue-fit, printed as TAP ("ok N - name" / "not ok N - name"); exit 1 if any failed.
Run by tests/python/test_fit.sh with /usr/bin/python3 (Debian's numpy/scipy/matplotlib). Environment: BUILD
(where gustcue-host and gustcue.so are, default build), GUSTCUE_FIT_TEST_CONF (the plugin.conf the
fitted lines are put into, default the tree's). The tests run the source tree's launcher tools/gustcue-fit
(it imports the package gustcue_tools beside it); the last one installs the package (pip install ./tools,
offline, into a venv over this python's numpy and scipy) and runs its console script gustcue-fit.

Synthetic data: white Gaussian noise through a 4th-order Butterworth low-pass at 30 rad/s is the gust
x; the output is y = G x + 0.4 G v, G the true transfer function and v an independent copy of the same
filtered noise, so the coherence is 1/(1 + 0.4^2) = 0.862 at every frequency. Both are simulated at
600 Hz (G by the bilinear transform: its frequency warping is 0.05 % at 47 rad/s) and every 10th
sample is kept: 600 s at 60 Hz, samples of (nearly) band-limited signals, so H1 should see G itself.

Tolerances. With 60 s Hann segments at 50 % overlap (19 segments, n_d = 18.1 equivalent averages)
the random error of |H| per bin is sqrt(1 - rho^2)/(|rho| sqrt(2 n_d)) = 6.6 %; ~448 bins in
0.21..47 rad/s, correlated over the Hann window's 1.5-bin bandwidth, give the fit a 1-sigma error of
about 0.5 % in K and 0.7-1.1 % in a (the tool's reported +-; a 30-seed Monte Carlo measured
0.43-0.64 % and 0.88-1.31 %, with no bias above 0.13 %). K and a within 5 % is >= 3.8 sigma of the
worst case; each error must also be within 5 times the tool's own reported standard error. The
first-order check allows 10 % in a (its 1 sigma is 2 %).
"""

import configparser
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import traceback

import numpy as np
from scipy import signal

TOP = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
TOOL = os.path.join(TOP, "tools", "gustcue-fit")
BUILD = os.environ.get("BUILD", "build")
if not os.path.isabs(BUILD):
    BUILD = os.path.join(TOP, BUILD)

TOL_K, TOL_A, TOL_SIGMAS = 0.05, 0.05, 5.0
# a first-order corner is pinned by fewer bins: 1 sigma of a is 2.0-2.3 % for 5/(s+3) (8 seeds)
TOL_A_TF1 = 0.10

_n = 0
_failed = 0


def tap(cond, name, diag=()):
    global _n, _failed
    _n += 1
    if not cond:
        _failed += 1
    print("%s %d - %s" % ("ok" if cond else "not ok", _n, name))
    for d in diag:
        for line in str(d).splitlines():
            print("# " + line)
    sys.stdout.flush()
    return cond


def skip(name, reason):
    global _n
    _n += 1
    print("ok %d - # SKIP %s: %s" % (_n, name, reason))
    print("#### SKIPPED: %s: %s" % (name, reason), file=sys.stderr)


def synth(num, den, T=600.0, fs=60.0, over=10, noise=0.4, seed=1):
    fsim = fs * over
    n = int(round(T * fsim))
    rng = np.random.default_rng(seed)
    sos = signal.butter(4, 30.0 / (2 * np.pi), fs=fsim, output="sos")   # 30 rad/s
    x = signal.sosfilt(sos, rng.standard_normal(n))
    v = signal.sosfilt(sos, rng.standard_normal(n))
    bz, az = signal.bilinear(num, den, fsim)
    y = signal.lfilter(bz, az, x) + noise * signal.lfilter(bz, az, v)
    t = np.arange(n // over) / fs
    return t, x[::over], y[::over]


def write_csv(path, cols):
    names = list(cols)
    data = np.column_stack([cols[c] for c in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.12g")


def run(args, env=None):
    p = subprocess.run([TOOL] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                       timeout=120)
    return p.returncode, p.stdout, p.stderr


def fit_values(out, form):
    m = re.search(r"^fit %s (.*)$" % form, out, re.M)
    if not m:
        return None
    return {k: float(v) for k, v in re.findall(r"(\w+)=(\S+)", m.group(1))}


def stderr_of(out, form, name):
    m = re.search(r"^  %s .*?\b%s = \S+ \+- (\S+)" % (form, name), out, re.M)
    return float(m.group(1)) if m else float("nan")


def snippet(out):
    m = re.search(r"^\[augmentation\]$", out, re.M)
    return out[m.start():] if m else ""


def install_tools(tmp):
    """pip install ./tools (from a copy: setuptools builds in the source directory) into a venv of this python
    that sees its site packages (numpy, scipy), offline with its pip, setuptools and wheel. Returns (venv,
    None), or (None, why) when this python lacks what that needs; a failed install raises."""
    venv = os.path.join(tmp, "venv")
    vpy = os.path.join(venv, "bin", "python")
    need = "import importlib.util as u; assert all(u.find_spec(m) for m in ('pip', 'setuptools', 'wheel'))"
    made = subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", venv],
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=120)
    if made.returncode != 0:
        return None, "%s -m venv failed: %s" % (sys.executable, made.stdout.strip()[-200:])
    probe = subprocess.run([vpy, "-c", need], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if probe.returncode != 0:
        return None, "%s has no pip, setuptools and wheel to install offline with (apt-get install python3-pip " \
            "python3-setuptools python3-wheel)" % sys.executable
    src = os.path.join(tmp, "tools-src")
    os.mkdir(src)
    for f in ("pyproject.toml", "README.md"):
        shutil.copy(os.path.join(TOP, "tools", f), src)
    shutil.copytree(os.path.join(TOP, "tools", "gustcue_tools"), os.path.join(src, "gustcue_tools"),
                    ignore=shutil.ignore_patterns("__pycache__"))
    p = subprocess.run([vpy, "-m", "pip", "install", "-q", "--disable-pip-version-check", "--no-deps",
                        "--no-build-isolation", "--no-index", src],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
    if p.returncode != 0:
        raise RuntimeError("pip install ./tools failed (rc %d):\n%s" % (p.returncode, p.stdout))
    return venv, None


def main():
    tmp = tempfile.mkdtemp(prefix="gustcue-fit-test.")
    env = dict(os.environ, MPLCONFIGDIR=os.path.join(tmp, "mpl"))
    outs = {}
    try:
        # (1) recovery of K/(s+a)^2, including a negative gain
        for K, a, seed in ((6.0, 2.5, 11), (65.0, 10.0, 12), (-65.0, 10.0, 13)):
            name = "synthetic %g/(s+%g)^2, 600 s at 60 Hz, rho^2 0.86" % (K, a)
            try:
                t, x, y = synth([K], [1.0, 2 * a, a * a], seed=seed)
                path = os.path.join(tmp, "tf2_%g_%g.csv" % (K, a))
                write_csv(path, {"t_s": t, "gust_w_mps": x, "a_pilot_z_mps2": y})
                rc, out, err = run([path, "--forms", "tf2"], env)
                outs[(K, a)] = (path, out)
                f = fit_values(out, "tf2") or {}
                eK = f.get("K", np.nan) / K - 1.0
                ea = f.get("a", np.nan) / a - 1.0
                sK, sa = stderr_of(out, "tf2", "K") / abs(K), stderr_of(out, "tf2", "a") / a
                good = (rc == 0 and abs(eK) <= TOL_K and abs(ea) <= TOL_A
                        and abs(eK) <= TOL_SIGMAS * sK and abs(ea) <= TOL_SIGMAS * sa
                        and np.sign(f.get("K", 0)) == np.sign(K) and f.get("rms_phase_deg", 99) < 5.0)
                tap(good, name + ": K, a within 5 % (and 5 sigma), sign of K, phase", [
                    "K = %.5g (error %+.2f %%, reported 1 sigma %.2f %%), a = %.5g (error %+.2f %%, 1 sigma %.2f %%)"
                    % (f.get("K", np.nan), 100 * eK, 100 * sK, f.get("a", np.nan), 100 * ea, 100 * sa),
                    "rms_log %s, rms phase %s deg, %d bins" % (f.get("rms_log"), f.get("rms_phase_deg"),
                                                                f.get("bins", 0))] + ([] if good else [out, err]))
            except Exception:
                tap(False, name, [traceback.format_exc()])

        # (2) a first-order system is fitted better by tf1 than by tf2
        name = "first-order 5/(s+3): tf1 fits better than tf2, and is recovered"
        try:
            t, x, y = synth([5.0], [1.0, 3.0], seed=21)
            path = os.path.join(tmp, "tf1.csv")
            write_csv(path, {"t_s": t, "gust_w_mps": x, "a_pilot_z_mps2": y})
            rc, out, err = run([path, "--forms", "tf1"], env)
            f1, f2 = fit_values(out, "tf1") or {}, fit_values(out, "tf2") or {}
            good = (rc == 0 and f1 and f2 and f1["rms_log"] < 0.5 * f2["rms_log"]
                    and abs(f1["K"] / 5.0 - 1) < TOL_K and abs(f1["a"] / 3.0 - 1) < TOL_A_TF1)
            tap(good, name, ["tf1 K = %s a = %s rms_log %s; tf2 rms_log %s" % (
                f1.get("K"), f1.get("a"), f1.get("rms_log"), f2.get("rms_log"))] + ([] if good else [out, err]))
        except Exception:
            tap(False, name, [traceback.format_exc()])

        # (3) a pure-noise output: low coherence, clean error, exit status 3
        name = "pure-noise output: too few coherent bins, exit 3"
        try:
            rng = np.random.default_rng(31)
            t, x, _ = synth([1.0], [1.0, 1.0], seed=32)
            path = os.path.join(tmp, "noise.csv")
            write_csv(path, {"t_s": t, "gust_w_mps": x, "a_pilot_z_mps2": rng.standard_normal(len(t))})
            rc, out, err = run([path], env)
            m = re.search(r"max rho\^2 in band ([0-9.]+)", out)
            good = (rc == 3 and "too few coherent bins" in err and "Traceback" not in err
                    and m is not None and float(m.group(1)) < 0.6 and "tf_gain" not in out)
            tap(good, name, ["rc %d, max rho^2 %s; %s" % (rc, m.group(1) if m else "?", err.strip())]
                + ([] if good else [out]))
        except Exception:
            tap(False, name, [traceback.format_exc()])

        # (4) the plots
        name = "--plots --paper writes amplitude.png, phase.png, coherence.png (valid PNGs)"
        try:
            import matplotlib  # noqa: F401
            have_mpl = True
        except ImportError:
            have_mpl = False
        if not have_mpl:
            skip(name, "/usr/bin/python3 lacks matplotlib (apt-get install python3-matplotlib)")
        else:
            try:
                path = outs[(6.0, 2.5)][0]
                pdir = os.path.join(tmp, "plots")
                rc, out, err = run([path, "--plots", pdir, "--paper"], env)
                diag, good = [], rc == 0
                for png in ("amplitude.png", "phase.png", "coherence.png"):
                    p = os.path.join(pdir, png)
                    if not os.path.isfile(p):
                        good = False
                        diag.append("%s missing" % png)
                        continue
                    with open(p, "rb") as fh:
                        head = fh.read(24)
                    size = os.path.getsize(p)
                    wpx, hpx = struct.unpack(">II", head[16:24]) if len(head) == 24 else (0, 0)
                    ok_png = head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR" and size > 10000 \
                        and wpx >= 400 and hpx >= 300
                    good = good and ok_png
                    diag.append("%s: %d bytes, %dx%d, %s" % (png, size, wpx, hpx, "PNG" if ok_png else "NOT A PNG"))
                good = good and re.search(r"^paper tf2 K=65 a=10 ", out, re.M) is not None
                tap(good, name, diag + ([] if good else [out, err]))
            except Exception:
                tap(False, name, [traceback.format_exc()])

        # (5) CSV errors
        name = "missing column: exit 2, the message lists the available columns"
        try:
            path = os.path.join(tmp, "cols.csv")
            t = np.arange(1000) / 60.0
            write_csv(path, {"t_s": t, "foo": np.sin(t), "bar": np.cos(t)})
            rc1, _, err1 = run([path], env)
            rc2, _, err2 = run([path, "--input", "foo", "--output", "nope"], env)
            good = (rc1 == 2 and "available columns: t_s, foo, bar" in err1 and "gust_w_mps" in err1
                    and rc2 == 2 and "'nope'" in err2 and "available columns: t_s, foo, bar" in err2
                    and "Traceback" not in err1 + err2)
            tap(good, name, [err1.strip(), err2.strip()])
        except Exception:
            tap(False, name, [traceback.format_exc()])

        name = "non-uniform time step: exit 2 with a clear message"
        try:
            path = os.path.join(tmp, "jitter.csv")
            t = np.arange(6000) / 60.0
            t[3000:] += 0.004                       # one step 24 % long
            write_csv(path, {"t_s": t, "gust_w_mps": np.sin(t), "a_pilot_z_mps2": np.cos(t)})
            rc, _, err = run([path], env)
            # while a uniform log printed with 6 decimals (1e-6 s, 6e-5 of the step) is accepted
            path2 = os.path.join(tmp, "sixdigits.csv")
            t2, x2, y2 = synth([6.0], [1.0, 5.0, 6.25], T=100.0, seed=51)
            np.savetxt(path2, np.column_stack([t2, x2, y2]), delimiter=",", comments="",
                       header="t_s,gust_w_mps,a_pilot_z_mps2", fmt=("%.6f", "%.9g", "%.9g"))
            rc2, _, err2 = run([path2, "--forms", "tf2"], env)
            good = rc == 2 and "not uniform" in err and "Traceback" not in err and rc2 == 0
            tap(good, name + "; a uniform log printed with %.6f is accepted", [err.strip(), "%%.6f log: rc %d %s"
                                                                             % (rc2, err2.strip())])
        except Exception:
            tap(False, name, [traceback.format_exc()])

        name = "default input candidates skip a constant host_gust_B_w and take gust_B_w"
        try:
            t, x, y = synth([6.0], [1.0, 5.0, 6.25], T=300.0, seed=41)
            path = os.path.join(tmp, "hostlike.csv")
            write_csv(path, {"t_s": t, "host_gust_B_w": 0 * x, "gust_B_w": x, "a_pilot_z_mps2": y})
            rc, out, err = run([path, "--forms", "tf2"], env)
            f = fit_values(out, "tf2") or {}
            good = rc == 0 and re.search(r"^  input   gust_B_w ", out, re.M) and abs(f.get("K", 0) / 6 - 1) < 0.1
            tap(bool(good), name, ["rc %d K %s" % (rc, f.get("K"))] + ([] if good else [out, err]))
        except Exception:
            tap(False, name, [traceback.format_exc()])

        # (6) the plugin.conf snippet
        name = "plugin.conf snippet parses with tf_gain and tf_pole_radps = the fitted values"
        try:
            path, out = outs[(65.0, 10.0)]
            f = fit_values(out, "tf2")
            cp = configparser.ConfigParser(comment_prefixes=(";", "#"), inline_comment_prefixes=None)
            cp.read_string(snippet(out))
            g, a = float(cp["augmentation"]["tf_gain"]), float(cp["augmentation"]["tf_pole_radps"])
            good = abs(g / f["K"] - 1) < 1e-4 and abs(a / f["a"] - 1) < 1e-4 and g > 0
            diag = ["tf_gain = %g, tf_pole_radps = %g (fit K=%g a=%g)" % (g, a, f["K"], f["a"])]
            # and the plugin's own parser accepts it, when it is built
            host, so, conf = (os.path.join(BUILD, "gustcue-host"), os.path.join(BUILD, "gustcue.so"),
                              os.environ.get("GUSTCUE_FIT_TEST_CONF", os.path.join(TOP, "plugin.conf")))
            if all(os.path.isfile(p) for p in (host, so, conf)):
                keys = {ln.split("=")[0].strip(): ln for ln in snippet(out).splitlines()
                        if "=" in ln and not ln.lstrip().startswith(";")}
                sect, lines = None, []
                with open(conf) as fh:
                    for ln in fh.read().splitlines():
                        m = re.match(r"\s*\[(\w+)\]", ln)
                        if m:
                            sect = m.group(1)
                        k = ln.split("=")[0].strip() if "=" in ln and not ln.lstrip().startswith((";", "#")) else None
                        lines.append(keys[k] if sect == "augmentation" and k in keys else ln)
                c2 = os.path.join(tmp, "fitted.conf")
                with open(c2, "w") as fh:
                    fh.write("\n".join(lines) + "\n")
                def fly(c):
                    return subprocess.run([host, "--plugin", so, "--conf", c, "--duration", "0.5", "--quiet"],
                                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=60)
                base = fly(conf)
                if base.returncode != 0:
                    # the tree's plugin.conf and the built plugin disagree (edited since the build): only
                    # a conf the built plugin accepts can show that the two fitted lines are accepted
                    diag.append("(the tree's plugin.conf is refused by %s, rc %d: %s; the plugin's own parser "
                                "was not tried)" % (so, base.returncode, base.stdout.strip()))
                else:
                    p = fly(c2)
                    good = good and p.returncode == 0 and all(v in lines for v in keys.values()) and len(keys) == 2
                    diag.append("gustcue-host accepts plugin.conf with the fitted lines: rc %d %s"
                                % (p.returncode, p.stdout.strip()))
            else:
                diag.append("(%s not built: the plugin's own parser was not tried)" % host)
            tap(good, name, diag + ([] if good else [snippet(out)]))
        except Exception:
            tap(False, name, [traceback.format_exc()])

        name = "--updraft negates the input: K < 0 from the (6, 2.5) data, and the snippet says so"
        try:
            path = outs[(6.0, 2.5)][0]
            rc, out, err = run([path, "--forms", "tf2", "--updraft"], env)
            f = fit_values(out, "tf2") or {}
            sn = snippet(out)
            good = rc == 0 and abs(f.get("K", 0) / -6.0 - 1) < TOL_K and "updraft" in sn and "tf_gain = -" in sn
            tap(good, name, ["K = %s" % f.get("K")] + ([] if good else [out, err]))
        except Exception:
            tap(False, name, [traceback.format_exc()])

        # (7) the installed package gives the same command
        name = "pip install ./tools into a venv: its gustcue-fit (the installed gustcue_tools) prints what " \
            "tools/gustcue-fit does"
        try:
            path, out = outs[(65.0, 10.0)]
            venv, why = install_tools(tmp)
            if venv is None:
                skip(name, why)
            else:
                p = subprocess.run([os.path.join(venv, "bin", "gustcue-fit"), path, "--forms", "tf2"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, timeout=120)
                loc = subprocess.run([os.path.join(venv, "bin", "python"), "-c",
                                      "import gustcue_tools.fit as f, os; print(os.path.realpath(f.__file__))"],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp, timeout=60)
                where = loc.stdout.strip()
                good = p.returncode == 0 and p.stdout == out and where.startswith(os.path.realpath(venv) + os.sep)
                tap(good, name, ["gustcue_tools.fit from %s; rc %d" % (where, p.returncode)]
                    + ([] if good else [p.stdout, p.stderr, "tools/gustcue-fit printed:", out]))
        except Exception:
            tap(False, name, [traceback.format_exc()])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("1..%d" % _n)
    return 1 if _failed else 0


if __name__ == "__main__":
    sys.exit(main())
