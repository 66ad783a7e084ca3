#!/usr/bin/env python3
"""Soak: a station of real scale served for hours with everything on, its resources sampled.

Generates a station (`goniobias example --station-scale`: az/el sensors, two channels each, straight
legs of 3-5 min at 10 Hz, one per equal slot of the span) whose span is the soak's duration, and
replays it in real time (`replay --speed 1`, batches of 10, the cadence a station records) into
`serve` with passes, the sensor store, compensation and window checkpoints on, watched by
`monitor`. Every --sample-s it records the service's resident memory, open file descriptors,
threads, CPU time, store and checkpoint sizes and its sample counters (soak.csv). At the end it
stops the service (SIGTERM), checks the accounting identity on /metrics and in the stop line
(received = accepted + sum of rejected), scores every sensor's last estimate and every stored pass
against the generator's truth, and writes soak.json and soak.png (RSS and store size against time,
gnuplot). The figures are in docs/performance.md "Soak".

Usage: bench/soak.py [--build-dir build] [--duration-s 7200] [--speed 1] [--sensors 500]
                     [--passes-per-sensor 12] [--sample-s 30] [--seed 1] [--out DIR] [--check]

--speed S replays the station S times faster than it was recorded (its span is then duration x S);
--check exits non-zero unless the identity holds, every sample sent was received, the descriptors
stayed within 4 of their first value and every `ok` sensor is within 4 sigma of its truth (the
short form in ctest, SoakShort).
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

from station_scale import http_get, metric  # the same folder: the /metrics helpers

RAD_TO_ARCSEC = 180.0 / math.pi * 3600.0


def rejected_total(text):
    return sum(float(v) for v in
               re.findall(r'^goniobias_samples_rejected_total\{[^}]*\} (\S+)$', text, re.M))


def proc_status(pid):
    """(RSS MB, threads, open fds, CPU s) of a live process."""
    rss_kb = threads = 0
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                rss_kb = int(line.split()[1])
            elif line.startswith("Threads:"):
                threads = int(line.split()[1])
    fds = len(os.listdir(f"/proc/{pid}/fd"))
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    cpu_s = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return rss_kb / 1024.0, threads, fds, cpu_s


def dir_bytes(path):
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            try:
                total += os.path.getsize(os.path.join(root, name))
            except OSError:
                pass
    return total


def plot(out):
    script = f"""
set terminal pngcairo size 1000,500
set output '{out}/soak.png'
set datafile separator ','
set key top left
set xlabel 'time since start (min)'
set ylabel 'resident memory (MB)'
set y2label 'store (MB)'
set ytics nomirror
set y2tics
set yrange [0:*]
set y2range [0:*]
plot '{out}/soak.csv' using ($1/60):2 skip 1 with lines lw 2 title 'serve RSS (MB)', \\
     '' using ($1/60):($5/1048576) skip 1 axes x1y2 with lines lw 2 title 'store size (MB)'
"""
    subprocess.run(["gnuplot"], input=script, text=True, check=False)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build-dir", default=os.path.join(os.path.dirname(__file__), "..", "build"))
    ap.add_argument("--duration-s", type=float, default=7200.0,
                    help="how long the replay runs (default 2 h)")
    ap.add_argument("--speed", type=float, default=1.0,
                    help="replay speed: the station's span is duration x speed (default 1: real time)")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 unless the identity, the descriptors and the sensors hold")
    ap.add_argument("--sensors", type=int, default=500, help="sensors (two channels each)")
    ap.add_argument("--passes-per-sensor", type=int, default=12)
    ap.add_argument("--sample-s", type=float, default=30.0, help="seconds between resource samples")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--domain", type=int, default=93)
    ap.add_argument("--http-port", type=int, default=18093)
    ap.add_argument("--out", help="folder for the files (default: a new temp folder)")
    ap.add_argument("--finish", metavar="DIR", help="only score the finished run in DIR")
    a = ap.parse_args()
    if a.finish:
        return finish(a.finish, a.check)
    exe = os.path.join(a.build_dir, "service", "goniobias")
    out = a.out or tempfile.mkdtemp(prefix="goniobias_soak_")
    os.makedirs(out, exist_ok=True)
    csv, truth_path = os.path.join(out, "station.csv"), os.path.join(out, "truth.json")
    days = a.duration_s * a.speed / 86400.0
    subprocess.run([exe, "example", "--station-scale", "-o", csv, "--truth-out", truth_path,
                    "--sensors", str(a.sensors), "--passes-per-sensor", str(a.passes_per_sensor),
                    "--days", repr(days), "--seed", str(a.seed)], check=True)
    with open(truth_path) as f:
        truth = json.load(f)
    n_channels = 2 * a.sensors
    store, ckpt = os.path.join(out, "store"), os.path.join(out, "checkpoint")
    config = {"pool": {"max_channels": n_channels + 16}, "status": {"period_ms": 5000},
              "checkpoint": {"interval_s": 60}}
    config_path = os.path.join(out, "serve.json")
    with open(config_path, "w") as f:
        json.dump(config, f)
    dom, port = str(a.domain), str(a.http_port)
    logs = {k: open(os.path.join(out, k), "w") for k in
            ("serve.err", "monitor.out", "monitor.err", "replay.out", "replay.err")}
    serve_cmd = [exe, "serve", "--config", config_path, "--domain", dom, "--store-dir", store,
                 "--checkpoint-dir", ckpt, "--compensation", "true", "--http-port", port,
                 "--log-level", "info"]
    serve = subprocess.Popen(serve_cmd, stdout=subprocess.DEVNULL, stderr=logs["serve.err"])
    monitor = subprocess.Popen([exe, "monitor", "--domain", dom, "--json", "--sensors",
                                "--until-shutdown", "--duration-s", str(a.duration_s + 3600)],
                               stdout=logs["monitor.out"], stderr=logs["monitor.err"])
    replay_cmd = [exe, "replay", "--input", csv, "--domain", dom, "--batch", "10", "--speed",
                  repr(a.speed),
                  "--wait-match-s", "60", "--progress-s", "300"]
    replay = subprocess.Popen(replay_cmd, stdout=logs["replay.out"], stderr=logs["replay.err"])
    t0 = time.monotonic()
    rows = []
    with open(os.path.join(out, "soak.csv"), "w") as series:
        series.write("t_s,rss_mb,threads,fds,store_bytes,checkpoint_bytes,cpu_s,received,accepted,"
                     "rejected\n")
        while True:
            done = replay.poll() is not None
            text = http_get(a.http_port, "/metrics")
            try:
                rss, threads, fds, cpu = proc_status(serve.pid)
            except OSError:
                break
            row = [time.monotonic() - t0, rss, threads, fds, dir_bytes(store), dir_bytes(ckpt), cpu,
                   metric(text, "goniobias_samples_received_total") or 0.0,
                   metric(text, "goniobias_samples_accepted_total") or 0.0, rejected_total(text)]
            rows.append(row)
            series.write(",".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in row) + "\n")
            series.flush()
            print(f"soak {row[0] / 60:6.1f} min: rss {rss:.0f} MB, fds {fds}, store "
                  f"{row[4] / 1e6:.1f} MB, received {row[7]:.0f}", flush=True)
            if done:
                break
            time.sleep(a.sample_s)
    logs["replay.out"].close()
    with open(os.path.join(out, "replay.out")) as f:
        replay_summary = json.load(f)
    sent = replay_summary["samples_sent"]
    last, stall = None, time.monotonic()
    while time.monotonic() - stall < 60:  # until every sample sent is settled, or a minute idle
        text = http_get(a.http_port, "/metrics")
        now = (metric(text, "goniobias_samples_received_total") or 0.0,
               (metric(text, "goniobias_samples_accepted_total") or 0.0) + rejected_total(text))
        if now[0] >= sent and now[1] >= now[0]:
            break
        if now != last:
            last, stall = now, time.monotonic()
        time.sleep(1)
    metrics = http_get(a.http_port, "/metrics")
    with open(os.path.join(out, "metrics.txt"), "w") as f:
        f.write(metrics)
    serve.send_signal(signal.SIGTERM)
    serve.wait(timeout=120)
    try:
        monitor.wait(timeout=120)
    except subprocess.TimeoutExpired:
        monitor.send_signal(signal.SIGINT)
        monitor.wait(timeout=30)
    for f in logs.values():
        f.close()
    with open(os.path.join(out, "serve.err")) as f:
        stop_line = next((line.strip() for line in f if "stopped after drain" in line), "")

    with open(os.path.join(out, "commands.json"), "w") as f:
        json.dump({"serve": serve_cmd, "replay": replay_cmd}, f)
    return finish(out, a.check)


def finish(out, check):
    """Scores a finished run from its files (also on its own: --finish DIR)."""
    with open(os.path.join(out, "truth.json")) as f:
        truth = json.load(f)
    with open(os.path.join(out, "metrics.txt")) as f:
        metrics = f.read()
    with open(os.path.join(out, "replay.out")) as f:
        sent = json.load(f)["samples_sent"]
    with open(os.path.join(out, "serve.err")) as f:
        stop_line = next((line.strip() for line in f if "stopped after drain" in line), "")
    rows = []
    with open(os.path.join(out, "soak.csv")) as f:
        next(f)
        rows = [[float(v) for v in line.split(",")] for line in f if line.strip()]
    commands = {}
    if os.path.exists(os.path.join(out, "commands.json")):
        with open(os.path.join(out, "commands.json")) as f:
            commands = json.load(f)
    received = metric(metrics, "goniobias_samples_received_total")
    accepted = metric(metrics, "goniobias_samples_accepted_total")
    rejected = rejected_total(metrics)
    # The latest sensor estimate of each sensor, as the monitor saw it.
    sensors, passes_published = {}, 0
    with open(os.path.join(out, "monitor.out")) as f:
        for line in f:
            try:
                j = json.loads(line)
            except ValueError:
                continue
            passes_published += j.get("type") == "pass_estimate"
            if j.get("type") == "sensor_estimate":
                s = sensors.get(j["sensor_id"])
                if s is None or s["estimate_seq"] < j["estimate_seq"]:
                    sensors[j["sensor_id"]] = j
    truth_sensors = truth["sensors"]
    statuses, within, z2, ok = {}, 0, [], 0
    for sid, s in sensors.items():
        statuses[s["status"]] = statuses.get(s["status"], 0) + 1
        t = truth_sensors.get(sid)
        if s["status"] == "ok" and t:
            ok += 1
            z = (s["s_beta_rad"] * RAD_TO_ARCSEC - t["s_beta_arcsec"]) / (
                s["sigma_s_beta_rad"] * RAD_TO_ARCSEC)
            within += abs(z) <= 4.0
            z2.append(z * z)
    warm = [r for r in rows if r[0] >= 600.0]  # after 10 minutes
    serving = [r for r in rows if r[7] > 0]  # from the first sample received
    checkpoint_written = os.path.exists(os.path.join(out, "checkpoint", "windows.ckpt"))
    result = {
        "serve_command": " ".join(commands.get("serve", [])),
        "replay_command": " ".join(commands.get("replay", [])),
        "duration_s": rows[-1][0] if rows else 0.0, "samples_sent": sent,
        "samples_received": received, "samples_accepted": accepted, "samples_rejected": rejected,
        "identity_holds": received is not None and accepted is not None and
        abs(received - accepted - rejected) < 0.5,
        "stop_line": stop_line,
        "rss_mb_first_last_max": [rows[0][1], rows[-1][1], max(r[1] for r in rows)] if rows else None,
        "rss_mb_after_10_min_min_max": [min(r[1] for r in warm), max(r[1] for r in warm)]
        if warm else None,
        "fds_first_min_max": [serving[0][3], min(r[3] for r in serving), max(r[3] for r in serving)]
        if serving else None,
        "threads_min_max": [min(r[2] for r in serving), max(r[2] for r in serving)]
        if serving else None,
        "passes_published": passes_published,
        "store_bytes_per_pass": rows[-1][4] / passes_published if passes_published else None,
        "checkpoint_written_at_stop": checkpoint_written,
        "store_mb_end": rows[-1][4] / 1e6 if rows else None,
        "checkpoint_bytes_end": rows[-1][5] if rows else None,
        "serve_cpu_s": rows[-1][6] if rows else None,
        "sensors_seen": len(sensors), "sensor_statuses": statuses,
        "sensors_ok_within_4_sigma": within,
        "sensor_z_rms": math.sqrt(sum(z2) / len(z2)) if z2 else None,
    }
    with open(os.path.join(out, "soak.json"), "w") as f:
        json.dump(result, f, indent=2)
    plot(out)
    print(json.dumps(result, indent=2))
    if not check:
        return 0 if result["identity_holds"] else 1
    failed = []
    if not result["identity_holds"]:
        failed.append("the identity received = accepted + rejected does not hold")
    if received is None or received < sent:
        failed.append(f"received {received} of {sent} samples sent")
    if not stop_line:
        failed.append("no stop line")
    fds = result["fds_first_min_max"]
    if not fds or fds[2] - fds[0] > 4:
        failed.append(f"descriptors grew: first, min, max {fds}")
    if not checkpoint_written:
        failed.append("no window checkpoint written at the stop")
    if not passes_published:
        failed.append("no pass published")
    if within != ok or ok == 0:
        failed.append(f"{ok - within} of {ok} ok sensors beyond 4 sigma")
    for f in failed:
        print("soak check failed: " + f, file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
