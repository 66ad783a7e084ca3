#!/usr/bin/env python3
"""The station of real scale, offline and live: generates it with `goniobias example
--station-scale`, runs `goniobias estimate` on it under /usr/bin/time -v (peak RSS, wall time,
rows/s) and scores the report against the truth: sensors ok and within 4 sigma, sensor sigma /
combined CRLB, ok passes and channels beyond 4 sigma, manoeuvre splits of straight legs
(docs/sensors.md "Station scale").

With --live the same file also goes through the service: `goniobias serve --store-dir DIR` (its CPU
time and peak RSS from wait4; passes binned at 2048 like `estimate`, a reader history deep enough
for a loaded machine) fed by `goniobias replay` (--speed X, default 20000; 0: as fast as possible;
in batches of --replay-batch samples per channel), watched by `goniobias monitor --json --sensors
--until-shutdown`. Once the service has taken in every sample sent (received, and accepted or
refused; or nothing more for --live-stall-s) it is stopped with SIGTERM (the drain closes each
channel's last pass). The live answers are each sensor's latest SensorBiasEstimates sample and
every pass the store holds (`goniobias history --json`); they are scored against the truth as the
offline report is, and set against it: sensors and passes with the same status and the same S_beta
and sigma (bit for bit), samples sent / accepted / lost (seq_gaps) / refused (queue_overflow, ...),
replay and service throughput. Written to result.json under "live".

Usage: bench/station_scale.py [--build-dir build] [--sensors 100] [--channels-per-sensor 2]
       [--passes-per-sensor 12] [--days 30] [--seed 1] [--out DIR] [--keep]
       [--live [--speed 20000] [--replay-batch 50] [--domain 97] [--http-port 18097]
        [--sample-history-depth 4096] [--live-stall-s 60]] [-- ESTIMATE_ARGS...]
"""
import argparse
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

RAD_TO_ARCSEC = 206264.80624709636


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


def metric(text, name):
    """The value of the Prometheus sample `name` (labels included in `name`), or None."""
    for line in text.splitlines():
        if line.startswith(name + " "):
            return float(line[len(name) + 1:])
    return None


def http_get(port, path):
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}{path}", timeout=5) as r:
            return r.read().decode()
    except OSError:
        return ""


def json_lines(path):
    out = []
    with open(path) as f:
        for line in f:
            try:
                out.append(json.loads(line))
            except ValueError:
                pass  # a partly written last line
    return out


def same_number(a, b):
    """Bit for bit, a failed estimate's NaN (null in JSON) equal to another's."""
    if a is None or b is None or (isinstance(a, float) and math.isnan(a)):
        return (a is None or math.isnan(a)) and (b is None or math.isnan(b))
    return a == b


def run_live(a, exe, out, csv, rows, report, truth):
    """The file through replay -> serve --store-dir -> monitor; returns the "live" result."""
    store = os.path.join(out, "store")
    if os.path.exists(store):
        subprocess.run(["rm", "-rf", store], check=True)
    n_channels = a.sensors * a.channels_per_sensor
    max_pass_bins = 2048  # `estimate`'s default (the service's is 512)
    if "--max-pass-bins" in a.estimate_args:
        max_pass_bins = int(a.estimate_args[a.estimate_args.index("--max-pass-bins") + 1])
    # The reader keeps sample_history_depth / 8 batches per channel: deep enough that the ingest
    # thread of a loaded machine does not fall behind it (best-effort input, KEEP_LAST).
    config = {"passes": {"max_pass_bins": max_pass_bins},
              "pool": {"max_channels": n_channels + 16},
              "dds": {"sample_history_depth": a.sample_history_depth},
              "status": {"period_ms": 1000}}
    config_path = os.path.join(out, "serve.json")
    with open(config_path, "w") as f:
        json.dump(config, f)
    dom, port = str(a.domain), str(a.http_port)
    logs = {k: open(os.path.join(out, k), "w") for k in
            ("serve.err", "monitor.out", "monitor.err", "replay.out", "replay.err")}
    serve_cmd = [exe, "serve", "--config", config_path, "--domain", dom, "--store-dir", store,
                 "--http-port", port, "--log-level", "info"]
    serve = subprocess.Popen(serve_cmd, stdout=subprocess.DEVNULL, stderr=logs["serve.err"])
    monitor = subprocess.Popen([exe, "monitor", "--domain", dom, "--json", "--status", "--sensors",
                                "--until-shutdown", "--duration-s", "86400"],
                               stdout=logs["monitor.out"], stderr=logs["monitor.err"])
    pace = ["--speed", str(a.speed)] if a.speed else ["--as-fast-as-possible"]
    replay_cmd = [exe, "replay", "--input", csv, "--domain", dom, "--batch",
                  str(a.replay_batch), "--wait-match-s", "30", "--progress-s", "30"] + pace
    t = time.monotonic()
    code = subprocess.run(replay_cmd, stdout=logs["replay.out"], stderr=logs["replay.err"]).returncode
    replay_s = time.monotonic() - t
    logs["replay.out"].close()
    with open(os.path.join(out, "replay.out")) as f:
        summary = json.load(f)
    if code != 0:
        print(f"replay exited {code}", file=sys.stderr)
    sent = summary["samples_sent"]
    # Until the service has taken in every sample sent (received, and each accepted or refused),
    # or nothing more for live_stall_s.
    done, last_change = None, time.monotonic()
    while True:
        text = http_get(a.http_port, "/metrics")
        received = metric(text, "goniobias_samples_received_total")
        settled = (metric(text, "goniobias_samples_accepted_total") or 0.0) + sum(
            float(v) for v in re.findall(r'^goniobias_samples_rejected_total\{[^}]*\} (\S+)$', text,
                                         re.M))
        if (received, settled) != done:
            done, last_change = (received, settled), time.monotonic()
        if (received or 0) >= sent and settled >= received:
            break
        if time.monotonic() - last_change > a.live_stall_s:
            break
        time.sleep(0.5)
    caught_up_s = time.monotonic() - t - replay_s
    metrics = http_get(a.http_port, "/metrics")
    with open(os.path.join(out, "metrics.txt"), "w") as f:
        f.write(metrics)
    serve.send_signal(signal.SIGTERM)
    _, serve_status, usage = os.wait4(serve.pid, 0)
    serve.returncode = os.waitstatus_to_exitcode(serve_status)
    try:
        monitor.wait(timeout=120)
    except subprocess.TimeoutExpired:
        monitor.send_signal(signal.SIGINT)
        monitor.wait(timeout=30)
    for f in logs.values():
        f.close()
    with open(os.path.join(out, "serve.err")) as f:
        stop_line = next((line.split("serve: ", 1)[-1].strip() for line in f
                          if "stopped after drain" in line), None)

    # Live answers: each sensor's latest estimate (monitor), each pass as the store holds it.
    live_sensors, monitor_passes, channel_status, live_channels = {}, 0, {}, {}
    for j in json_lines(os.path.join(out, "monitor.out")):
        kind = j.get("type")
        if kind == "sensor_estimate":
            s = live_sensors.get(j["sensor_id"])
            if s is None or s["estimate_seq"] < j["estimate_seq"]:
                live_sensors[j["sensor_id"]] = j
        elif kind == "pass_estimate":
            monitor_passes += 1
        elif kind == "channel_status":
            channel_status[j["channel_id"]] = j
        elif kind == "estimate":
            c = live_channels.get(j["channel_id"])
            if c is None or c["estimate_seq"] < j["estimate_seq"]:
                live_channels[j["channel_id"]] = j
    stored = {}  # (channel_id, pass_index) -> stored pass
    channel_sensor = {ch["channel_id"]: ch["sensor_id"] for ch in report["channels"]}
    for sid in sorted({ch["sensor_id"] for ch in report["channels"]}):
        h = subprocess.run([exe, "history", "--sensor", sid, "--store", store, "--json"],
                           capture_output=True, text=True)
        if h.returncode != 0:
            continue
        for p in json.loads(h.stdout)["passes"]:
            stored[(p["channel_id"], p["pass_index"])] = p
    channels = {}
    for (cid, _), p in sorted(stored.items()):
        ch = channels.setdefault(cid, {"channel_id": cid, "sensor_id": channel_sensor.get(cid),
                                       "passes": []})
        ch["passes"].append({"pass_index": p["pass_index"], "status": p["status"], "end": p["end"],
                             "s_beta_arcsec": p["s_beta_arcsec"],
                             "sigma_s_beta_arcsec": p["sigma_arcsec"]})
    sensors = [dict(s, s_beta_arcsec=s["s_beta_rad"] * RAD_TO_ARCSEC,
                    sigma_s_beta_arcsec=s["sigma_s_beta_rad"] * RAD_TO_ARCSEC)
               for s in live_sensors.values()]
    live = score({"channels": list(channels.values()), "sensors": sensors}, truth)
    live.update(channel_score(
        [dict(c, sensor_id=channel_sensor.get(c["channel_id"], c["channel_id"].split("/")[0]),
              s_beta_arcsec=c["s_beta_rad"] * RAD_TO_ARCSEC,
              sigma_s_beta_arcsec=c["sigma_s_beta_rad"] * RAD_TO_ARCSEC)
         for c in live_channels.values()], truth))

    # Against offline, bit for bit.
    same_sensors, worst_sensor = 0, 0.0
    for s in report["sensors"]:
        ls = live_sensors.get(s["sensor_id"])
        if ls is None:
            continue
        same = (ls["status"] == s["status"] and same_number(ls["s_beta_rad"], s["s_beta_rad"]) and
                same_number(ls["sigma_s_beta_rad"], s["sigma_s_beta_rad"]))
        same_sensors += same
        if s["sigma_s_beta_rad"]:
            worst_sensor = max(worst_sensor,
                               abs(ls["s_beta_rad"] - s["s_beta_rad"]) / s["sigma_s_beta_rad"])
    same_passes = offline_passes = 0
    for ch in report["channels"]:
        for p in ch["passes"]:
            offline_passes += 1
            sp = stored.get((ch["channel_id"], p["pass_index"]))
            same_passes += sp is not None and sp["status"] == p["status"] and same_number(
                sp["s_beta_rad"], p["s_beta_rad"]) and same_number(sp["sigma_s_beta_rad"],
                                                                   p["sigma_s_beta_rad"])
    rejected = {}
    for line in metrics.splitlines():
        m = re.match(r'goniobias_samples_rejected_total\{reason="([a-z_]+)"\} (\S+)', line)
        if m and float(m.group(2)) > 0:
            rejected[m.group(1)] = float(m.group(2))
    cpu_s = usage.ru_utime + usage.ru_stime
    live.update({
        "replay_command": " ".join(replay_cmd), "serve_command": " ".join(serve_cmd),
        "serve_config": config, "serve_exit": serve.returncode,
        "samples_sent": sent, "samples_received": received,
        "samples_accepted": metric(metrics, "goniobias_samples_accepted_total"),
        "serve_stop_line": stop_line,
        "samples_rejected": rejected,
        "queue_overflow": metric(metrics, 'goniobias_samples_rejected_total{reason="queue_overflow"}'),
        "seq_gaps": sum(c.get("seq_gaps", 0) for c in channel_status.values()),
        "dds_samples_lost": metric(metrics, "goniobias_dds_samples_lost_total"),
        "estimates_deferred": metric(metrics, "goniobias_estimates_deferred_total"),
        "pass_records_seen_by_monitor": monitor_passes, "passes_in_store": len(stored),
        "sensors_as_offline": same_sensors, "sensors_offline": len(report["sensors"]),
        "passes_as_offline": same_passes, "passes_offline": offline_passes,
        "worst_sensor_abs_diff_over_sigma": worst_sensor,
        "replay_wall_s": replay_s, "replay_elapsed_s": summary.get("elapsed_s"),
        "replay_rows_per_s": rows / summary["elapsed_s"] if summary.get("elapsed_s") else None,
        # After the replay left: until the service had taken in (accepted or refused) every
        # sample. ~0: it kept up with the replay.
        "service_behind_replay_s": max(0.0, caught_up_s),
        "serve_cpu_s": cpu_s, "serve_peak_rss_mb": usage.ru_maxrss / 1024.0,
        "load_average_1min": os.getloadavg()[0]})
    return live


def channel_score(channels, truth):
    """Channels `ok` and those beyond 4 sigma of their sensor's truth (offline: the channel's
    passes combined; live: its latest window estimate on BiasEstimates)."""
    ok = beyond = 0
    for c in channels:
        if c["status"] != "ok":
            continue
        ok += 1
        want = truth["sensors"][c["sensor_id"]]["s_beta_arcsec"]
        beyond += abs(c["s_beta_arcsec"] - want) > 4.0 * c["sigma_s_beta_arcsec"]
    return {"channels": len(channels), "channels_ok": ok, "channels_ok_beyond_4_sigma": beyond}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\nUsage:")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.path.join(os.path.dirname(__file__), "..", "build"),
                    help="the build tree (default: the one beside bench/)")
    ap.add_argument("--sensors", type=int, default=100, help="sensors of the station")
    ap.add_argument("--channels-per-sensor", type=int, default=2,
                    help="channels (targets) per sensor")
    ap.add_argument("--passes-per-sensor", type=int, default=12,
                    help="straight legs per sensor, dealt to its channels in turn")
    ap.add_argument("--days", type=float, default=30.0, help="span of the passes in days")
    ap.add_argument("--seed", type=int, default=1, help="the generator's seed")
    ap.add_argument("--out", help="folder for the CSV, truth, report and result (default: temp)")
    ap.add_argument("--keep", action="store_true", help="keep the CSV and the report (and with --live the store)")
    ap.add_argument("--live", action="store_true",
                    help="also replay the file into `serve --store-dir` and score its answers")
    ap.add_argument("--speed", type=float, default=20000.0,
                    help="--live: replay --speed X, file seconds per wall second (default 20000: "
                         "the 30 days in ~130 s, ~22 k rows/s; 0: as fast as possible, which "
                         "overruns the service: queue_overflow)")
    ap.add_argument("--replay-batch", type=int, default=50,
                    help="--live: samples per batch message per channel (1: unbatched; the "
                         "best-effort input then overruns a loaded machine's socket buffers)")
    ap.add_argument("--domain", type=int, default=97, help="--live: DDS domain id")
    ap.add_argument("--http-port", type=int, default=18097, help="--live: serve's /metrics port")
    ap.add_argument("--sample-history-depth", type=int, default=4096,
                    help="--live: serve's dds.sample_history_depth (batches kept per channel: "
                         "this / 8)")
    ap.add_argument("--live-stall-s", type=float, default=60.0,
                    help="--live: stop the service when it received nothing new this long")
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
    result.update(channel_score(report["channels"], truth))
    if a.live:
        result["live"] = run_live(a, exe, out, csv, rows, report, truth)
    with open(os.path.join(out, "result.json"), "w") as f:
        json.dump(result, f, indent=2)
    print(json.dumps(result, indent=2))
    if not a.keep:
        for p in (csv, report_path):
            os.remove(p)
        if a.live:
            subprocess.run(["rm", "-rf", os.path.join(out, "store")], check=True)


if __name__ == "__main__":
    main()
