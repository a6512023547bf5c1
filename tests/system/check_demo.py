#!/usr/bin/env python3
"""Runs triton-demo (the real triton-sim, triton-vehicle and triton-gateway processes) and
checks its JSON report: the result, the phases in order with consistent times, the docking
figures against the paper's tolerances, the process exits and memory.

  check_demo.py --bin-dir DIR --root DIR [--scenario tank] [--abort-in PHASE]
                [--intervention] [--link-loss-in PHASE --expect-failsafe ACTION]

With --link-loss-in the surface (the gateway) is lost when PHASE begins: the vehicle's
link-loss failsafe must take ACTION (docs/acoustic.md's table), hold without leaving the
seat (docked) or drifting (free-swimming), and finish the mission after the operator's resume.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

ap = argparse.ArgumentParser()
ap.add_argument("--bin-dir", required=True)
ap.add_argument("--root", required=True)
ap.add_argument("--scenario", default="tank")
ap.add_argument("--abort-in", default="")
ap.add_argument("--intervention", action="store_true")
ap.add_argument("--link-loss-in", default="")
ap.add_argument("--expect-failsafe", default="")
args = ap.parse_args()

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


tmp = tempfile.mkdtemp(prefix="triton-demo-check-")
report_path = os.path.join(tmp, "report.json")
record_path = os.path.join(tmp, "surface.mcap")
argv = [os.path.join(args.bin_dir, "triton-demo"), "--bin-dir", args.bin_dir, "--root", args.root,
        "--scenario", args.scenario, "--rate", "0", "--headless", "--report", report_path,
        "--record", record_path]
if args.abort_in:
    argv += ["--abort-in", args.abort_in]
if args.link_loss_in:
    argv += ["--link-loss-in", args.link_loss_in, "--link-loss-s", "10"]
argv += ["--intervention" if args.intervention else "--docking-only"]
run = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                     timeout=600)
print(run.stdout)
check(run.returncode == 0, f"triton-demo exit 0 (got {run.returncode})")
with open(report_path) as f:
    r = json.load(f)

# The gateway's recording: a complete MCAP file (magic at both ends; its content is checked
# message by message by the gateway's own tests).
check(r["recording"] == record_path, "the report names the recording")
with open(record_path, "rb") as f:
    mcap = f.read()
magic = b"\x89MCAP0\r\n"
if args.link_loss_in:
    # The gateway killed at the loss leaves a file cut at its last flush; the one restarted
    # after the outage closes its own.
    check(len(mcap) > 10000 and mcap.startswith(magic),
          f"the recording up to the loss is an MCAP file ({len(mcap)} bytes)")
    with open(record_path.replace(".mcap", ".after-outage.mcap"), "rb") as f:
        mcap = f.read()
check(len(mcap) > 10000 and mcap.startswith(magic) and mcap.endswith(magic),
      f"the recording is a closed MCAP file ({len(mcap)} bytes)")

names = [p["name"] for p in r["phases"]]
check(names[0] == "NAV_INIT", f"the mission begins in NAV_INIT: {names}")
for a, b in zip(r["phases"], r["phases"][1:]):
    check(a["end_s"] == b["start_s"], f"{a['name']} ends when {b['name']} begins")
for p in r["phases"]:
    check(0 <= p["start_s"] <= p["end_s"] <= r["sim_time_s"], f"{p['name']} times in order")
check(r["collisions"] == 0, "no collision")
check(r["wall_time_s"] > 0 and r["sim_time_s"] > 0, "sim and wall time reported")
for p in r["processes"]:
    check(p["exit"] == 0, f"{p['name']} stopped cleanly")
    check(0 < p["peak_rss_kib"] < 1024 * 1024, f"{p['name']} peak RSS {p['peak_rss_kib']} KiB")

if args.link_loss_in:
    ll = r["link_loss"]
    check(ll is not None and ll["phase"] == args.link_loss_in,
          f"the surface was lost in {args.link_loss_in}: {ll}")
    check(ll["action"] == args.expect_failsafe == ll["expected_action"],
          f"failsafe {ll['action']!r}, expected {args.expect_failsafe!r} (the table: "
          f"{ll['expected_action']!r})")
    check(10 <= ll["silent_at_failsafe_s"] < 10.5,
          f"it acted after {ll['silent_at_failsafe_s']} s of silence (link_loss_s 10)")
    check(ll["held_s"] is not None and ll["held_s"] >= 19, f"held {ll['held_s']} s")
    if ll["docked_at_loss"]:
        check(ll["stayed_docked"], "seated throughout the hold")
    check(ll["moved_m"] < (0.05 if ll["docked_at_loss"] else 0.3),
          f"moved {ll['moved_m']} m while held")
    check(ll["resumed"], "the operator resumed once the surface was back")
else:
    check(r["link_loss"] is None, "no link loss")

if args.abort_in:
    check(r["operator_abort_in"] == args.abort_in, "the operator aborted")
    check(r["result"].startswith("aborted by the operator in " + args.abort_in), r["result"])
    check(names[-1] == "ABORT" and args.abort_in in names, f"{args.abort_in} then ABORT: {names}")
    check(not r["docking"]["docked"], "not docked after an abort before the push")
else:
    check(r["result"] == "success", f"result success (got {r['result']!r})")
    order = (["NAV_INIT", "CENTER", "DOCK_APPROACH", "DOCK_PUSH", "DETECT", "ARM_INIT",
              "VALVE_TURN", "CONNECTOR_UNPLUG", "UNDOCK", "REDOCK", "CONNECTOR_PLUG", "ARM_PARK",
              "UNDOCK", "DONE"] if args.intervention else
             ["NAV_INIT", "CENTER", "DOCK_APPROACH", "DOCK_PUSH", "UNDOCK", "DONE"])
    seen = [n for n in names if n in order]
    check(seen == order, f"phases {names} follow {order}")
    d = r["docking"]
    check(d["docked"] and d["seated"], "docked and the probes seated")
    check(0 < d["time_s"] < 300, f"docking time {d['time_s']} s")
    e, y = d["pre_dock_error_true_m"], d["pre_dock_yaw_error_true_rad"]
    # The paper's sigmas are 2.07 / 3.76 / 1.9 cm and 0.76 deg; one trial stays within 3 sigma.
    check(abs(e["x"]) < 0.062 and abs(e["y"]) < 0.113 and abs(e["z"]) < 0.057,
          f"true pre-dock error {e} within the paper's 3 sigma")
    check(abs(y) < math.radians(2.3), f"true pre-dock yaw error {math.degrees(y):.2f} deg")
    est = d["pre_dock_error_estimated_m"]
    check(all(abs(est[k]) < 0.2 for k in "xyz"), f"estimated pre-dock error {est} is small")

if args.intervention:
    check(r["mission"] == "intervention", "the intervention mission ran")
    check(r["valve"]["turned"], f"valve turned, true angle {r['valve']['angle_true_rad']} rad")
    check(r["connector"]["unplugged"] and r["connector"]["plugged"],
          f"hot stab unplugged and plugged back: {r['connector']}")
    wps = r["arm"]["waypoint_errors_true_m"]
    # The demo scores a waypoint from the telemetry that reaches the surface: while the surface
    # is lost none does, and a loss as VALVE_TURN begins hides its first two (valve_pre and
    # valve_manipulation, reached within the loss's first seconds).
    lost = r.get("link_loss") is not None
    least = 7 if lost else 9
    check(len(wps) >= least, f"every grasp waypoint scored that the surface saw ({len(wps)}, "
          f"at least {least})")
    # docs/manipulation.md: the arm reaches its waypoints to 1-2 cm (the 2 mm goal is not
    # met); a waypoint 5 cm off would be a miss.
    check(all(0 <= w["error_true_m"] < 0.05 for w in wps),
          "true waypoint errors below 5 cm: " +
          ", ".join(f"{w['name']} {1000 * w['error_true_m']:.1f} mm" for w in wps))

print(f"{len(failures)} failed" if failures else "all checks passed")
sys.exit(1 if failures else 0)
