#!/usr/bin/env python3
"""The station of real scale, offline: generates it with `goniobias example --station-scale`, runs
`goniobias estimate` on it under /usr/bin/time -v (peak RSS, wall time, rows/s) and scores the
report against the truth: sensors ok and within 4 sigma, sensor sigma / combined CRLB, ok passes
beyond 4 sigma, manoeuvre splits of straight legs (docs/sensors.md "Station scale").

Usage: bench/station_scale.py [--build-dir build] [--sensors 100] [--channels-per-sensor 2]
       [--passes-per-sensor 12] [--days 30] [--seed 1] [--out DIR] [--keep] [-- ESTIMATE_ARGS...]
"""
import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time


def run_timed(cmd, stdout_path):
    """Runs cmd under /usr/bin/time -v; returns (exit code, peak RSS in MB, wall s, CPU s, stderr)."""
    with open(stdout_path, "w") as out:
        p = subprocess.run(["/usr/bin/time", "-v"] + cmd, stdout=out, stderr=subprocess.PIPE,
                           text=True)
    rss_kb = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", p.stderr)
    cpu_s = sum(float(m) for m in re.findall(r"(?:User|System) time \(seconds\): ([\d.]+)", p.stderr))
    wall_s = 0.0
    if wall:
        for part in wall.group(1).split(":"):
            wall_s = wall_s * 60.0 + float(part)
    return (p.returncode, (int(rss_kb.group(1)) / 1024.0 if rss_kb else math.nan), wall_s, cpu_s,
            p.stderr)


def score(report, truth):
    sensors_truth = truth["sensors"]
    res = {"sensors": len(report["sensors"]), "sensors_ok": 0, "sensors_ok_within_4_sigma": 0,
           "sensors_inconsistent": 0, "sensors_step_detected": 0, "sensors_other": 0}
    # Pass k of a channel is its leg k (legs are in time order; a manoeuvre split would break
    # this and is counted). Information of each sensor's legs: all of them, and those whose pass
    # came out ok (what the sensor could use).
    legs_of = {}
    for leg in truth["legs"]:
        legs_of.setdefault(leg["channel_id"], []).append(leg)
    info_all, info_ok = {}, {}
    for ch in report["channels"]:
        sid = ch["sensor_id"]
        for k, leg in enumerate(legs_of.get(ch["channel_id"], [])):
            c = leg["crlb_sigma_s_beta_arcsec"]
            if c:
                info_all[sid] = info_all.get(sid, 0.0) + 1.0 / (c * c)
        for p in ch["passes"]:
            legs = legs_of.get(ch["channel_id"], [])
            if p["status"] == "ok" and p["pass_index"] < len(legs):
                c = legs[p["pass_index"]]["crlb_sigma_s_beta_arcsec"]
                info_ok[sid] = info_ok.get(sid, 0.0) + 1.0 / (c * c)
    ratios, ratios_all, sensor_z = [], [], []
    for s in report["sensors"]:
        status = s["status"]
        t = sensors_truth[s["sensor_id"]]
        if status == "ok":
            res["sensors_ok"] += 1
            z = (s["s_beta_arcsec"] - t["s_beta_arcsec"]) / s["sigma_s_beta_arcsec"]
            sensor_z.append(z)
            res["sensors_ok_within_4_sigma"] += abs(z) <= 4.0
            sid = s["sensor_id"]
            if info_ok.get(sid):
                ratios.append(s["sigma_s_beta_arcsec"] * math.sqrt(info_ok[sid]))
            if info_all.get(sid):
                ratios_all.append(s["sigma_s_beta_arcsec"] * math.sqrt(info_all[sid]))
        elif status == "inconsistent":
            res["sensors_inconsistent"] += 1
        elif status == "step_detected":
            res["sensors_step_detected"] += 1
        else:
            res["sensors_other"] += 1
    res["sensor_sigma_over_crlb_ok_legs"] = [min(ratios), max(ratios)] if ratios else None
    res["sensor_sigma_over_crlb_all_legs"] = [min(ratios_all), max(ratios_all)] if ratios_all else None
    res["sensor_z_rms"] = math.sqrt(sum(z * z for z in sensor_z) / len(sensor_z)) if sensor_z else None
    passes = ok = beyond = splits = 0
    pass_z, statuses = [], {}
    worst = None
    for ch in report["channels"]:
        want = sensors_truth[ch["sensor_id"]]["s_beta_arcsec"]
        for p in ch["passes"]:
            passes += 1
            statuses[p["status"]] = statuses.get(p["status"], 0) + 1
            splits += p["end"] == "manoeuvre"
            if p["status"] != "ok":
                continue
            ok += 1
            z = (p["s_beta_arcsec"] - want) / p["sigma_s_beta_arcsec"]
            pass_z.append(z)
            beyond += abs(z) > 4.0
            if worst is None or abs(z) > abs(worst[0]):
                worst = (z, ch["channel_id"], p["pass_index"])
    res.update({"passes": passes, "passes_ok": ok, "passes_ok_beyond_4_sigma": beyond,
                "manoeuvre_splits": splits, "pass_statuses": statuses,
                "pass_z_mean": sum(pass_z) / len(pass_z) if pass_z else None,
                "pass_z_rms": math.sqrt(sum(z * z for z in pass_z) / len(pass_z)) if pass_z else None,
                "worst_pass": {"z": worst[0], "channel_id": worst[1], "pass_index": worst[2]}
                if worst else None})
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.path.join(os.path.dirname(__file__), "..", "build"))
    ap.add_argument("--sensors", type=int, default=100)
    ap.add_argument("--channels-per-sensor", type=int, default=2)
    ap.add_argument("--passes-per-sensor", type=int, default=12)
    ap.add_argument("--days", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", help="folder for the CSV, truth, report and result (default: temp)")
    ap.add_argument("--keep", action="store_true", help="keep the CSV and the report")
    ap.add_argument("estimate_args", nargs="*", help="extra `goniobias estimate` arguments")
    a = ap.parse_args()
    exe = os.path.join(a.build_dir, "service", "goniobias")
    if not os.path.exists(exe):
        exe = os.path.join(a.build_dir, "goniobias")
    out = a.out or tempfile.mkdtemp(prefix="goniobias_station_scale_")
    os.makedirs(out, exist_ok=True)
    csv, truth_path = os.path.join(out, "station.csv"), os.path.join(out, "truth.json")
    report_path = os.path.join(out, "report.json")
    t = time.monotonic()
    subprocess.run([exe, "example", "--station-scale", "--sensors", str(a.sensors),
                    "--channels-per-sensor", str(a.channels_per_sensor), "--passes-per-sensor",
                    str(a.passes_per_sensor), "--days", str(a.days), "--seed", str(a.seed),
                    "-o", csv, "--truth-out", truth_path], check=True)
    generate_s = time.monotonic() - t
    with open(csv) as f:
        rows = sum(1 for line in f if line and line[0] != "#") - 1  # minus the header
    cmd = [exe, "estimate", "--input", csv] + a.estimate_args
    code, rss_mb, wall_s, cpu_s, err = run_timed(cmd, report_path)
    if code != 0:
        sys.exit(f"estimate exited {code}: {err[-2000:]}")
    with open(report_path) as f:
        report = json.load(f)
    with open(truth_path) as f:
        truth = json.load(f)
    result = {"command": " ".join(cmd), "rows": rows, "generate_s": generate_s,
              "estimate_wall_s": wall_s, "estimate_cpu_s": cpu_s, "estimate_peak_rss_mb": rss_mb,
              "rows_per_s": rows / wall_s if wall_s > 0 else None,
              "bytes_per_row": rss_mb * 1024 * 1024 / rows if rows else None,
              "load_average_1min": os.getloadavg()[0]}
    result.update(score(report, truth))
    with open(os.path.join(out, "result.json"), "w") as f:
        json.dump(result, f, indent=2)
    print(json.dumps(result, indent=2))
    if not a.keep:
        for p in (csv, report_path):
            os.remove(p)


if __name__ == "__main__":
    main()
