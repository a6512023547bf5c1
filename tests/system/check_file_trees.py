#!/usr/bin/env python3
"""Two trees of numbers: the simulator and the vehicle never read the same file.

Runs the real triton-sim (every scenario, nominal and as-built world) and triton-vehicle
(--check: every config, calibration and model file it would use, with and without the
acoustic link) under strace, lists every file under the source tree each side opened, and
fails on an overlap, on a simulator file under config/vehicle/, or on a vehicle file under
config/sim/ or config/scenarios/.
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile

OPEN_RE = re.compile(r'^\d+\s+(?:openat|open)\((?:AT_FDCWD, )?"([^"]+)".*\)\s+=\s+(\d+)')


def opened(cmd, root, cwd):
    """Files under root that cmd opened successfully (strace -f), relative to root."""
    with tempfile.NamedTemporaryFile(suffix=".strace", delete=False) as t:
        trace = t.name
    try:
        r = subprocess.run(["strace", "-f", "-qq", "-e", "trace=open,openat", "-o", trace] + cmd,
                           cwd=cwd, capture_output=True, text=True, timeout=120)
        if r.returncode != 0:
            sys.exit("FAIL: %s exited %d:\n%s%s" % (" ".join(cmd), r.returncode, r.stdout,
                                                    r.stderr))
        files = set()
        with open(trace) as f:
            for line in f:
                m = OPEN_RE.match(line)
                if not m:
                    continue
                p = os.path.realpath(os.path.join(cwd, m.group(1)))
                if p.startswith(root + os.sep) and os.path.isfile(p):
                    files.add(os.path.relpath(p, root))
        return files
    finally:
        os.unlink(trace)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin-dir", required=True)
    ap.add_argument("--root", required=True)
    a = ap.parse_args()
    root = os.path.realpath(a.root)
    any_port = "tcp://127.0.0.1:*"
    sim_files, vehicle_files = set(), set()
    for scenario in ("tank", "tank_currents", "sea"):
        for world in ("nominal", "as-built"):
            sim_files |= opened([
                os.path.join(a.bin_dir, "triton-sim"), "--root", root, "--scenario",
                "config/scenarios/%s.pbtxt" % scenario, "--world", world, "--rate", "0",
                "--duration", "0.3", "--set", "hw_bind=" + any_port, "--set",
                "actuator_bind=" + any_port, "--set", "truth_bind=" + any_port, "--set",
                "surface_bind=" + any_port
            ], root, root)
    vehicle = [os.path.join(a.bin_dir, "triton-vehicle"), "--config",
               os.path.join(root, "config/vehicle.pbtxt"), "--set", "config_root=" + root,
               "--check"]
    for extra in ([], ["--acoustic", os.path.join(root, "config/acoustic/vehicle_link.pbtxt")]):
        vehicle_files |= opened(vehicle + extra, root, root)

    print("simulator opened:\n  " + "\n  ".join(sorted(sim_files)))
    print("vehicle opened:\n  " + "\n  ".join(sorted(vehicle_files)))
    bad = []
    for need, side, files in (("config/scenarios/tank.pbtxt", "simulator", sim_files),
                              ("config/sim/front_camera.yaml", "simulator", sim_files),
                              ("config/vehicle/front_camera.yaml", "vehicle", vehicle_files),
                              ("config/vehicle/stereo_camera.yaml", "vehicle", vehicle_files),
                              ("config/vehicle/control.pbtxt", "vehicle", vehicle_files)):
        if need not in files:
            bad.append("the %s did not open %s (is the trace working?)" % (side, need))
    for f in sorted(sim_files & vehicle_files):
        bad.append("both sides read " + f)
    for f in sorted(sim_files):
        if f.startswith("config/vehicle/") or f == "config/vehicle.pbtxt":
            bad.append("the simulator reads the vehicle's belief " + f)
    for f in sorted(vehicle_files):
        if f.startswith("config/sim/") or f.startswith("config/scenarios/"):
            bad.append("the vehicle reads the simulator's truth " + f)
    if bad:
        print("FAIL:\n  " + "\n  ".join(bad))
        return 1
    print("OK: %d simulator files, %d vehicle files, no file read by both" %
          (len(sim_files), len(vehicle_files)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
