#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-2.0-or-later
"""Independent block-1 reference: JSBSim's B747 response to a vertical gust step at the pilot station.

Runs inside a venv that has the PyPI package `jsbsim` (1.3.3 tested; it ships the B747 model). Sets up
the B747 at 21,000 ft, 400 KTAS, clean (gear up, flaps 0, speedbrake 0), wings level, heading north,
at 47 N 122 W (the model's own reset00 position), all four engines running; trims it in straight and
level flight (JSBSim's full trim, mode 1) and prints alpha, elevator, pitch trim, throttle and whether
the trim converged (exit status 2 if it did not). Then it flies at the model's rate (120 Hz) with the
controls fixed: 1 s without gust, then a vertical gust step of W m/s UP (an updraft: JSBSim's
atmosphere/gust-down-fps = -W / 0.3048; turb-type 0, so there is no other wind) held for 4 s more.

CSV (--out FILE), one row per JSBSim frame, t_s = k/120 s from the end of the trim, the step at
t_s = 1.0 (the first row with the gust is t_s = 1.0):
  t_s               time, s
  a_pilot_z_mps2    pilot-station heave ACCELERATION, body z (down), m/s^2 (see below)
  da_pilot_z_mps2   its change from the last pre-step row (t_s = 1 - 1/120), m/s^2
  a_cg_z_mps2       c.g. heave acceleration, body z (down), m/s^2, same convention
  alt_m             altitude above sea level, m
  tas_mps           true airspeed, m/s

What JSBSim's accelerations/a-pilot-z-ft_sec2 is (FGAuxiliary, JSBSim 1.3): vPilotAccel = vBodyAccel
+ pqr_i_dot x r_eye + pqr_i x (pqr_i x r_eye), with vBodyAccel = (aerodynamic + propulsive + ground
forces) / mass (FGAccelerations). It contains no gravity: it is the SPECIFIC FORCE at the eye point
(what an accelerometer there reads), body axes, ft/s^2. Checked at run time on the trimmed state (and
printed): in level flight it reads -32.09 ft/s^2 (about -g cos theta), not 0; should a JSBSim version
read about 0 there (gravity included), the script uses it as it is. The eye point of the B747 model is 1019 in
(84.9 ft) ahead of, 162 in (13.5 ft) above and 21 in left of the c.g.

Our model's quantity is the pilot-station heave ACCELERATION a = f + g_B (body z down), so this
script adds gravity in body axes, g_B,z = g cos(theta) cos(phi) with JSBSim's local gravity
(accelerations/gravity-ft_sec2). In level flight the result is not exactly 0 (about +0.016 m/s^2 here:
JSBSim's acceleration is inertial, so the Earth's rotation and curvature show up), which is why the
comparison quantity is the CHANGE da_pilot_z_mps2. For a 1 m/s updraft the gravity term changes by
less than 2e-3 m/s^2 over these 5 s (theta drops by about 0.27 deg), so da is within 0.5 % of the
jump also the change of the specific force.

One-frame alignment: in a JSBSim frame the models run in the order Propagate, ..., Auxiliary,
Propulsion, Aerodynamics, ..., Accelerations, so a-pilot-z read after a frame was computed from the
previous frame's forces and angular accelerations. Row k therefore takes a-pilot-z read after frame
k+1 (the state and forces of time k/120), while the c.g. value is forces/fbz-total-lbs / mass read
after frame k (the current forces). Without this the step would appear one frame late at the pilot
(and the pilot and c.g. columns would be a frame apart).
"""

import argparse
import math
import os
import sys

FT = 0.3048          # m per ft
KT = 1852.0 / 3600.0  # m/s per kt


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--w", type=float, default=1.0,
                    help="updraft step, m/s (positive = air moving UP; default 1.0)")
    ap.add_argument("--out", metavar="FILE", help="CSV output file ('-' for stdout)")
    ap.add_argument("--alt-ft", type=float, default=21000.0, help="altitude, ft (default 21000)")
    ap.add_argument("--ktas", type=float, default=400.0, help="true airspeed, kt (default 400)")
    ap.add_argument("--pre", type=float, default=1.0, help="time before the step, s (default 1)")
    ap.add_argument("--post", type=float, default=4.0, help="time after the step, s (default 4)")
    ap.add_argument("--root", help="JSBSim root directory (default: the package's own data)")
    args = ap.parse_args()

    os.environ.setdefault("JSBSIM_DEBUG", "0")  # no start-up banner
    try:
        import jsbsim
    except ImportError as e:
        print("jsbsim_gust_step: cannot import jsbsim: %s" % e, file=sys.stderr)
        return 3

    fdm = jsbsim.FGFDMExec(args.root)  # None: the data shipped with the Python package
    fdm.set_debug_level(0)
    if not fdm.load_model("B747"):
        print("jsbsim_gust_step: cannot load the B747 model", file=sys.stderr)
        return 3
    dt = fdm.get_delta_t()

    # Initial conditions: straight and level, north, clean, engines running, still air.
    fdm["ic/lat-geod-deg"] = 47.0
    fdm["ic/long-gc-deg"] = -122.0
    fdm["ic/h-sl-ft"] = args.alt_ft
    fdm["ic/vt-kts"] = args.ktas
    fdm["ic/psi-true-deg"] = 0.0
    fdm["ic/phi-deg"] = 0.0
    fdm["ic/gamma-deg"] = 0.0
    fdm["ic/beta-deg"] = 0.0
    fdm["gear/gear-cmd-norm"] = 0.0
    fdm["fcs/flap-cmd-norm"] = 0.0
    fdm["fcs/speedbrake-cmd-norm"] = 0.0
    fdm["propulsion/set-running"] = -1  # all engines
    fdm["atmosphere/turb-type"] = 0     # no turbulence model; only the gust set below
    for axis in ("north", "east", "down"):
        fdm["atmosphere/gust-%s-fps" % axis] = 0.0
    if not fdm.run_ic():
        print("jsbsim_gust_step: run_ic failed", file=sys.stderr)
        return 3

    trim_ok = True
    trim_msg = ""
    try:
        fdm.do_trim(1)  # full trim: udot = vdot = wdot = pdot = qdot = rdot = 0
    except Exception as e:  # jsbsim.TrimFailureError (a RuntimeError) when it does not converge
        trim_ok = False
        trim_msg = str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__
    if fdm["simulation/trim-completed"] < 0.5:
        trim_ok = False

    ne = 4  # the B747 model's four GE CF6-80C2 engines
    thr = [fdm["fcs/throttle-cmd-norm[%d]" % i] for i in range(ne)]
    print("JSBSim %s, model B747, dt %.6f s (%.0f Hz)" % (jsbsim.__version__, dt, 1.0 / dt))
    print("trim: %s%s" % ("converged" if trim_ok else "FAILED", (" (" + trim_msg + ")") if trim_msg else ""))
    print("trim: alt %.1f ft, TAS %.2f kt, Mach %.4f, alpha %.3f deg, theta %.3f deg, gamma %.4f deg"
          % (fdm["position/h-sl-ft"], fdm["velocities/vtrue-kts"], fdm["velocities/mach"],
             fdm["aero/alpha-deg"], fdm["attitude/theta-deg"], fdm["flight-path/gamma-deg"]))
    print("trim: elevator %.3f deg (pitch-trim-cmd %.4f, elevator-cmd %.4f), throttle %s, weight %.0f lb"
          % (fdm["fcs/elevator-pos-deg"], fdm["fcs/pitch-trim-cmd-norm"], fdm["fcs/elevator-cmd-norm"],
             " ".join("%.4f" % x for x in thr), fdm["inertia/weight-lbs"]))
    if not trim_ok:
        return 2

    mass = fdm["inertia/mass-slugs"]
    wd_fps = -args.w / FT  # updraft: gust-down negative
    n_pre = int(round(args.pre / dt))
    n_tot = n_pre + int(round(args.post / dt))

    def g_body_z():
        return (fdm["accelerations/gravity-ft_sec2"] * math.cos(fdm["attitude/theta-rad"])
                * math.cos(fdm["attitude/phi-rad"]))

    # What a-pilot-z is, checked on the trimmed state: specific force (about -g cos theta, no gravity in
    # it: add g_B) or acceleration (about 0: use as it is).
    apz_trim = fdm["accelerations/a-pilot-z-ft_sec2"]
    is_specific_force = abs(apz_trim + g_body_z()) < abs(apz_trim)
    add_g = 1.0 if is_specific_force else 0.0

    # Row k (state at t = k dt): quantities read after frame k (k = 0: the trimmed state), a-pilot-z read
    # after frame k + 1 (see the module docstring). The gust is set before frame n_pre, so the forces
    # of time n_pre dt = pre already see it.
    rows = []
    pending = None  # row k waiting for its a-pilot-z
    for k in range(n_tot + 2):
        if k > 0:
            if k == n_pre:
                fdm["atmosphere/gust-down-fps"] = wd_fps
            if not fdm.run():
                print("jsbsim_gust_step: run() failed at frame %d" % k, file=sys.stderr)
                return 3
        apz_fps2 = fdm["accelerations/a-pilot-z-ft_sec2"]
        if pending is not None:
            # a-pilot-z now describes time pending's t; its gravity is that of the same time (theta
            # changes by far less than 1e-6 rad in one frame, so the current theta is used).
            pending["a_pilot"] = (apz_fps2 + add_g * pending["gz"]) * FT
            rows.append(pending)
            pending = None
        if k <= n_tot:
            gz = g_body_z()
            pending = {
                "t": k * dt,
                "gz": gz,
                "a_cg": (fdm["forces/fbz-total-lbs"] / mass + gz) * FT,  # force/mass: always specific
                "alt": fdm["position/h-sl-ft"] * FT,
                "tas": fdm["velocities/vtrue-fps"] * FT,
            }

    a0 = rows[n_pre - 1]["a_pilot"] if n_pre > 0 else rows[0]["a_pilot"]
    c0 = rows[n_pre - 1]["a_cg"] if n_pre > 0 else rows[0]["a_cg"]
    for r in rows:
        r["da"] = r["a_pilot"] - a0

    print("a-pilot-z in trimmed level flight: %.4f ft/s^2 = %.4f m/s^2 (-g cos theta = %.4f m/s^2): %s,"
          " heave acceleration a = %.4f m/s^2"
          % (apz_trim, apz_trim * FT, -rows[0]["gz"] * FT,
             "SPECIFIC FORCE (no gravity), so a = f + g_B" if is_specific_force
             else "ACCELERATION (gravity already in), used as it is", rows[0]["a_pilot"]))

    if args.out:
        out = sys.stdout if args.out == "-" else open(args.out, "w")
        out.write("t_s,a_pilot_z_mps2,da_pilot_z_mps2,a_cg_z_mps2,alt_m,tas_mps\n")
        for r in rows:
            out.write("%.6f,%.7f,%.7f,%.7f,%.4f,%.5f\n" % (r["t"], r["a_pilot"], r["da"], r["a_cg"], r["alt"], r["tas"]))
        if out is not sys.stdout:
            out.close()

    def at(tau):
        k = n_pre + int(round(tau / dt))
        return rows[min(k, len(rows) - 1)]

    jump = at(0.0)["da"]
    print("gust step: %.3f m/s updraft (gust-down-fps %.4f) at t = %.4f s" % (args.w, wd_fps, n_pre * dt))
    print("jump right after the step: da_pilot_z %.4f m/s^2 (%.4f (m/s^2)/(m/s)), c.g. %.4f m/s^2"
          % (jump, jump / args.w if args.w else float("nan"), at(0.0)["a_cg"] - c0))
    print("  after step (s)   da_pilot_z (m/s^2)   / jump   da_cg_z (m/s^2)")
    for tau in (0.0, 1.0 / 120, 0.1, 0.2, 0.5, 1.0, 1.5, 2.0, 3.0, args.post):
        if tau > args.post + 1e-9:
            continue
        r = at(tau)
        print("  %14.4f   %18.4f   %6.3f   %15.4f" % (tau, r["da"], r["da"] / jump if jump else float("nan"), r["a_cg"] - c0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
