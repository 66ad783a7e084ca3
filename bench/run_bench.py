#!/usr/bin/env python3
"""goniobias benchmarks: one entry point for every table of docs/performance.md.

Each figure is measured beside its ceiling in the same run on the same machine (absolute times on
a shared 2-core VM drift; ratios hold):
  compute     ns per triple solve, us per window fit, per-sample ingest (Google Benchmark)
  accuracy    Monte Carlo grid: RMSE / sqrt(CRLB) and NEES per cell, triples and fit
  throughput  samples/s delivered to the estimator vs a bare Fast DDS subscriber of the same type
              and QoS (the ceiling), K = 10 .. 10,000 channels, SHM and UDP loopback, single and
              batched samples
  latency     sample write -> estimate publication, p50/p99, at a fixed sustainable load, beside
              the bare write -> receive latency
  memory      resident memory of the service vs channel count, bytes per channel
  security    the secure DDS profile (docs/security.md) beside the plain one in the same run:
              throughput at 1,000 channels single and batched, and write -> estimate latency;
              uses a fresh test PKI (scripts/make-test-pki.sh)

Usage: bench/run.sh [--quick] [--only compute,accuracy,throughput,latency,memory,security]
                    [--out DIR]
--quick is the CI smoke run (tiny sizes, seconds): it keeps the harness from rotting; its
numbers mean nothing.
"""
import argparse
import json
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
QOS_FILE = os.path.join(ROOT, "deploy", "qos", "goniobias_qos.xml")  # --qos-file overrides


def log(msg):
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_domain():
    # A domain of our own, away from 0 (the default) and from other runs on this host.
    return 100 + random.Random(os.getpid()).randrange(0, 100)


def metrics(port):
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=5) as r:
        text = r.read().decode()
    out = {}
    for line in text.splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, value = line.rsplit(" ", 1)
        out[name] = float(value)
    return out


def wait_healthy(port, proc, timeout_s=30):
    end = time.time() + timeout_s
    while time.time() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"service exited early with {proc.returncode}")
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=1) as r:
                if r.status == 200:
                    return
        except OSError:
            pass
        time.sleep(0.05)
    raise RuntimeError("service not healthy in time")


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    tick = os.sysconf("SC_CLK_TCK")
    return (int(fields[11]) + int(fields[12])) / tick  # utime + stime


def rss_bytes(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


class Service:
    """goniobias serve as a child process with its HTTP endpoint on an ephemeral port."""

    def __init__(self, exe, domain, profile, channels, extra=()):
        self.port = free_port()
        cmd = [exe, "serve", "--domain", str(domain), "--profile", profile, "--qos-file", QOS_FILE,
               "--max-channels", str(max(channels, 10)), "--http-port", str(self.port),
               "--log-level", "warn", *extra]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                     text=True)
        wait_healthy(self.port, self.proc)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode


def security_args(pki, identity):
    """The six --security-* flags of `identity` in a test PKI (empty without a PKI)."""
    if not pki:
        return []
    return ["--security-identity-ca", f"{pki}/ca_cert.pem",
            "--security-cert", f"{pki}/{identity}_cert.pem",
            "--security-key", f"{pki}/{identity}_key.pem",
            "--security-permissions-ca", f"{pki}/ca_cert.pem",
            "--security-governance", f"{pki}/governance.p7s",
            "--security-permissions", f"{pki}/permissions.p7s"]


def tb_security(pki, identity):
    """transport_bench's flags for the same (empty without a PKI)."""
    return ["--pki", pki, "--identity", identity] if pki else []


def run_json(cmd, timeout):
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}): {p.stderr.strip()[-400:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def bench_compute(bld, out, quick):
    results = {}
    for prog in ["triple_benchmark", "fit_benchmark"]:
        exe = os.path.join(bld, "bench", prog)
        if not os.path.exists(exe):
            log(f"compute: {prog} not built, skipped")
            continue
        path = os.path.join(out, f"{prog}.json")
        args = [exe, f"--benchmark_out={path}", "--benchmark_out_format=json"]
        args += ["--benchmark_min_time=0.01"] if quick else ["--benchmark_repetitions=5",
                                                            "--benchmark_report_aggregates_only=true"]
        log(f"compute: {prog}")
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
        with open(path) as f:
            data = json.load(f)
        for b in data["benchmarks"]:
            if quick or b.get("aggregate_name") == "median":
                name = b["run_name"] if "run_name" in b else b["name"]
                results[name] = {"real_time": b["real_time"], "cpu_time": b["cpu_time"],
                                 "time_unit": b["time_unit"]}
    return results


def bench_accuracy(bld, out, quick):
    exe = os.path.join(bld, "bench", "accuracy_grid")
    if not os.path.exists(exe):
        log("accuracy: accuracy_grid not built, skipped")
        return None
    acc_dir = os.path.join(out, "accuracy")
    os.makedirs(acc_dir, exist_ok=True)
    log("accuracy: Monte Carlo grid" + (" (quick)" if quick else " (full: minutes)"))
    subprocess.run([exe, acc_dir, *(["--quick"] if quick else [])], check=True)
    plot = os.path.join(ROOT, "bench", "plot_accuracy.py")
    if os.path.exists(plot):
        subprocess.run([sys.executable, plot, acc_dir], check=True)
    return {"dir": acc_dir}


def bench_throughput(exe, tb, out, quick, ks=None, profiles=None, batches=None, pki=None,
                     rate_hz=0, recompute_every=1000000, seconds=None, passes=None,
                     compensation=None, state=None):
    """rate_hz: total samples/s of the load generator (0 = as fast as write() returns);
    recompute_every: the service's count cadence (the default 1000000 leaves estimation to the
    once-a-second wall clock; 32 is the service's own default, the overload case); passes: force
    the service's passes and sensors on or off (None: the service's default); compensation:
    "on" republishes every accepted sample on CorrectedAngleSamples (one more message per input
    message; None/"off": the service's default, off); state: "on" gives the service a sensor
    store (store.dir) and a window checkpoint (checkpoint.dir, every 2 s instead of 60 so that
    a run includes writes) in a fresh directory under `out`."""
    rows = []
    ks = ks or ([10, 100] if quick else [10, 100, 1000, 10000])
    profiles = profiles or ["goniobias_shm", "goniobias_udp_loopback"]
    batches = batches or [1, 32]
    seconds = seconds or (2.0 if quick else 8.0)
    for profile in profiles:
        for batch in batches:
            for k in ks:
                domain = test_domain()
                log(f"throughput: {profile} batch={batch} K={k}{' secure' if pki else ''}")
                # Estimation on the wall clock (each channel once a second), not every 32
                # samples: at these per-channel rates the count cadence would spend the cores on
                # fits (docs/performance.md); ingest is what is measured here.
                # passes None: the service's default (passes and sensors on); "on"/"off" forces it.
                pass_args = [] if passes is None else ["--passes", "true" if passes == "on" else "false"]
                if passes == "on":
                    # Sensors of 8 channels each (the bench's ids carry no sensor prefix): the
                    # combiners and the worker choice by sensor are exercised too.
                    map_path = os.path.join(out, f"sensor_map_{k}.json")
                    with open(map_path, "w") as f:
                        json.dump({f"bench-{c:05d}": f"SENSOR-{c // 8}" for c in range(k)}, f)
                    pass_args += ["--sensor-map", map_path]
                comp_args = [] if compensation is None else [
                    "--compensation", "true" if compensation == "on" else "false"]
                state_args = []
                if state == "on":
                    state_dir = os.path.join(out, f"state_{profile}_{batch}_{k}_{domain}")
                    os.makedirs(state_dir, exist_ok=True)
                    cfg_path = os.path.join(state_dir, "config.json")
                    with open(cfg_path, "w") as f:
                        json.dump({"checkpoint": {"dir": state_dir, "interval_s": 2},
                                   "store": {"dir": state_dir}}, f)
                    state_args = ["--config", cfg_path]
                svc = Service(exe, domain, profile, k,
                              extra=["--recompute-every", str(recompute_every),
                                     "--estimate-period-ms", "1000",
                                     *pass_args, *comp_args, *state_args,
                                     *security_args(pki, "service")])
                try:
                    before = metrics(svc.port)
                    cpu0 = cpu_seconds(svc.proc.pid)
                    common = ["--domain", str(domain), "--channels", str(k), "--batch", str(batch),
                              "--profile", profile, "--qos-file", QOS_FILE]
                    sub = subprocess.Popen([tb, "sub", *common, "--duration-s", str(seconds + 3),
                                            *tb_security(pki, "service")],
                                           stdout=subprocess.PIPE, text=True)
                    pub = run_json([tb, "pub", *common, "--duration-s", str(seconds),
                                    "--rate-hz", str(rate_hz), "--wait-readers", "2",
                                    *tb_security(pki, "sensor_A")],
                                   timeout=seconds + 60)
                    cpu1 = cpu_seconds(svc.proc.pid)
                    time.sleep(1.0)  # let queues drain before reading totals
                    after = metrics(svc.port)
                    bare = json.loads(sub.communicate(timeout=seconds + 30)[0].strip().splitlines()[-1])
                finally:
                    rc = svc.stop()
                key = "goniobias_samples_accepted_total"
                delivered = after.get(key, 0) - before.get(key, 0)
                overflow = after.get('goniobias_samples_rejected_total{reason="queue_overflow"}', 0)
                row = {"profile": profile, "secure": bool(pki), "batch": batch, "channels": k,
                       "passes": passes or "default",
                       "compensation": compensation or "default",
                       "state": state or "off",
                       "store_writes": after.get("goniobias_store_writes_total", 0),
                       # Messages in (the load generator's writes) and out on CorrectedAngleSamples.
                       "input_messages": pub.get("messages", -(-pub["samples"] // batch)),
                       "corrected_messages": after.get(
                           "goniobias_corrected_messages_published_total", 0)
                       - before.get("goniobias_corrected_messages_published_total", 0),
                       "corrected_samples": after.get(
                           "goniobias_corrected_samples_published_total", 0)
                       - before.get("goniobias_corrected_samples_published_total", 0),
                       "corrected_failed": after.get("goniobias_corrected_samples_failed_total", 0),
                       "pub_samples": pub["samples"], "pub_seconds": pub["seconds"],
                       "bare_samples": bare["samples"], "service_samples": delivered,
                       "service_queue_overflow": overflow,
                       "rate_hz": rate_hz, "recompute_every": recompute_every,
                       "estimates": after.get("goniobias_estimates_total", 0),
                       # Absent (None) from a service without the overload shedding.
                       "estimates_deferred": after.get("goniobias_estimates_deferred_total"),
                       "bare_per_s": bare["samples"] / pub["seconds"],
                       "service_per_s": delivered / pub["seconds"],
                       "ratio": delivered / bare["samples"] if bare["samples"] else None,
                       "service_cpu_percent": 100.0 * (cpu1 - cpu0) / pub["seconds"],
                       "service_exit_code": rc}
                rows.append(row)
                log(f"  bare {row['bare_per_s']:.0f}/s service {row['service_per_s']:.0f}/s "
                    f"ratio {row['ratio'] if row['ratio'] is None else round(row['ratio'], 3)} "
                    f"cpu {row['service_cpu_percent']:.0f}% overflow {overflow} "
                    f"estimates {row['estimates']} deferred {row['estimates_deferred']}"
                    f" in_msgs {row['input_messages']} corrected_msgs {row['corrected_messages']}"
                    f" corrected {row['corrected_samples']} failed {row['corrected_failed']}")
    return rows


def bench_latency(exe, tb, out, quick, cases=None, pki=None):
    rows = []
    k = 100 if quick else 1000
    seconds = 3.0 if quick else 10.0
    for profile, rate in cases or [("goniobias_shm", 20000), ("goniobias_udp_loopback", 20000)]:
        domain = test_domain()
        log(f"latency: {profile} K={k} at {rate} samples/s{' secure' if pki else ''}")
        # Count cadence only (the wall-clock sweep re-publishes channels whose newest sample is up
        # to a period old: correct, but not the latency of the pool).
        svc = Service(exe, domain, profile, k,
                      extra=["--recompute-every", "16", "--estimate-period-ms", "0",
                             *security_args(pki, "service")])
        try:
            common = ["--domain", str(domain), "--channels", str(k), "--profile", profile,
                      "--qos-file", QOS_FILE]
            est = subprocess.Popen([tb, "est", *common, "--duration-s", str(seconds + 4),
                                    *tb_security(pki, "consumer")],
                                   stdout=subprocess.PIPE, text=True)
            sub = subprocess.Popen([tb, "sub", *common, "--duration-s", str(seconds + 2),
                                    *tb_security(pki, "service")],
                                   stdout=subprocess.PIPE, text=True)
            run_json([tb, "pub", *common, "--duration-s", str(seconds), "--rate-hz", str(rate),
                      "--wait-readers", "2", "--wait-timeout-s", "90",
                      *tb_security(pki, "sensor_A")], timeout=seconds + 120)
            bare = json.loads(sub.communicate(timeout=seconds + 30)[0].strip().splitlines()[-1])
            e = json.loads(est.communicate(timeout=seconds + 30)[0].strip().splitlines()[-1])
        finally:
            svc.stop()
        row = {"profile": profile, "secure": bool(pki), "channels": k, "rate_hz": rate,
               "bare": bare["latency"],
               "estimate": e["latency"], "estimates": e["samples"]}
        if bare["latency"] and e["latency"]:
            row["pool_added_p99_us"] = e["latency"]["p99_us"] - bare["latency"]["p99_us"]
            row["pool_added_p50_us"] = e["latency"]["p50_us"] - bare["latency"]["p50_us"]
        rows.append(row)
        log(f"  {row}")
    return rows


def bench_memory(exe, tb, out, quick):
    rows = []
    ks = [10, 100] if quick else [10, 100, 1000, 10000]
    for k in ks:
        domain = test_domain()
        log(f"memory: K={k}")
        svc = Service(exe, domain, "goniobias_shm", k)
        try:
            # Fill every channel's window (256 samples) with batched samples at a modest pace.
            samples = k * 300
            rate = min(200000, samples)
            run_json([tb, "pub", "--domain", str(domain), "--channels", str(k), "--batch", "32",
                      "--profile", "goniobias_shm", "--qos-file", QOS_FILE, "--duration-s", str(max(1.5, samples / rate)),
                      "--rate-hz", str(rate), "--wait-readers", "1"], timeout=120)
            time.sleep(1.5)
            m = metrics(svc.port)
            rows.append({"channels": k, "rss_bytes": rss_bytes(svc.proc.pid),
                         "samples_accepted": m.get("goniobias_samples_accepted_total", 0)})
        finally:
            svc.stop()
        log(f"  {rows[-1]}")
    if len(rows) >= 2:
        a, b = rows[0], rows[-1]
        per = (b["rss_bytes"] - a["rss_bytes"]) / (b["channels"] - a["channels"])
        for r in rows:
            r["bytes_per_channel_vs_smallest"] = per
    return rows


def bench_security(exe, tb, out, quick):
    """Plain and secure profiles in the same run: throughput at 1,000 channels, single samples and
    batches of 32, over UDP loopback, and write -> estimate latency at a fixed load."""
    pki = os.path.join(out, "pki")
    subprocess.run([os.path.join(ROOT, "scripts", "make-test-pki.sh"), pki], check=True,
                   stdout=subprocess.DEVNULL)
    ks = [100] if quick else [1000]
    profile = ["goniobias_udp_loopback"]
    rows = {"throughput": [], "latency": []}
    for secure in (False, True):
        rows["throughput"] += bench_throughput(exe, tb, out, quick, ks, profile, [1, 32],
                                               pki if secure else None)
    for secure in (False, True):
        rows["latency"] += bench_latency(exe, tb, out, quick, [("goniobias_udp_loopback", 5000)],
                                         pki if secure else None)
    # secure / plain per (batch): service and bare throughput; added latency p50/p99.
    ratios = []
    for batch in (1, 32):
        plain = next(r for r in rows["throughput"] if r["batch"] == batch and not r["secure"])
        sec = next(r for r in rows["throughput"] if r["batch"] == batch and r["secure"])
        ratios.append({"batch": batch, "channels": plain["channels"],
                       "service_secure_over_plain":
                           sec["service_per_s"] / plain["service_per_s"] if plain["service_per_s"] else None,
                       "bare_secure_over_plain":
                           sec["bare_per_s"] / plain["bare_per_s"] if plain["bare_per_s"] else None})
    lp = next(r for r in rows["latency"] if not r["secure"])
    ls = next(r for r in rows["latency"] if r["secure"])
    added = {}
    for kind in ("bare", "estimate"):
        if lp.get(kind) and ls.get(kind):
            added[kind] = {q: ls[kind][q] - lp[kind][q] for q in ("p50_us", "p99_us")}
    rows["ratios"] = ratios
    rows["added_latency_us"] = added
    log(f"security: ratios {ratios} added latency {added}")
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="CI smoke run: tiny sizes, seconds")
    ap.add_argument("--only", default="compute,accuracy,throughput,latency,memory,security")
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build-bench"))
    ap.add_argument("--out", default=None, help="results folder (default BUILD_DIR/bench-results)")
    ap.add_argument("--qos-file", default=QOS_FILE, help="XML QoS profiles for every participant")
    ap.add_argument("--channels", default="", help="throughput channel counts, e.g. 1000,10000")
    ap.add_argument("--batches", default="", help="throughput samples per message, e.g. 32")
    ap.add_argument("--profiles", default="", help="throughput transports, e.g. goniobias_shm")
    ap.add_argument("--rate-hz", type=float, default=0,
                    help="throughput: total samples/s offered (0 = as fast as possible)")
    ap.add_argument("--recompute-every", type=int, default=1000000,
                    help="throughput: the service's count cadence (32 = its default)")
    ap.add_argument("--seconds", type=float, default=0, help="throughput: seconds per run")
    ap.add_argument("--passes", choices=["on", "off"], default=None,
                    help="throughput: force the service's passes and sensors on or off "
                         "(default: the service's default, on)")
    ap.add_argument("--compensation", choices=["on", "off"], default=None,
                    help="throughput: republish every accepted sample corrected on "
                         "CorrectedAngleSamples (default: the service's default, off)")
    ap.add_argument("--state", choices=["on", "off"], default=None,
                    help="throughput: give the service a sensor store and a window checkpoint "
                         "(every 2 s) in a fresh directory (default: off, the service's default)")
    args = ap.parse_args()
    globals()["QOS_FILE"] = os.path.abspath(args.qos_file)
    out = args.out or os.path.join(args.build_dir, "bench-results")
    os.makedirs(out, exist_ok=True)
    exe = os.path.join(args.build_dir, "service", "goniobias")
    tb = os.path.join(args.build_dir, "bench", "dds", "transport_bench")
    only = set(args.only.split(","))
    machine = {"nproc": os.cpu_count(), "cpu": next((l.split(":", 1)[1].strip() for l in
               open("/proc/cpuinfo") if l.startswith("model name")), "?"),
               "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "quick": args.quick}
    results = {"machine": machine}
    if "compute" in only:
        results["compute"] = bench_compute(args.build_dir, out, args.quick)
    if "accuracy" in only:
        results["accuracy"] = bench_accuracy(args.build_dir, out, args.quick)
    if "throughput" in only:
        ks = [int(k) for k in args.channels.split(",") if k]
        batches = [int(b) for b in args.batches.split(",") if b]
        profiles = [p for p in args.profiles.split(",") if p]
        results["throughput"] = bench_throughput(exe, tb, out, args.quick, ks, profiles, batches,
                                                 rate_hz=args.rate_hz,
                                                 recompute_every=args.recompute_every,
                                                 seconds=args.seconds or None,
                                                 passes=args.passes,
                                                 compensation=args.compensation,
                                                 state=args.state)
    if "latency" in only:
        results["latency"] = bench_latency(exe, tb, out, args.quick)
    if "memory" in only:
        results["memory"] = bench_memory(exe, tb, out, args.quick)
    if "security" in only:
        results["security"] = bench_security(exe, tb, out, args.quick)
    path = os.path.join(out, "results.json")
    with open(path, "w") as f:
        json.dump(results, f, indent=2)
    subprocess.run([sys.executable, os.path.join(ROOT, "bench", "report.py"), path,
                    os.path.join(out, "performance_tables.md")], check=True)
    log(f"results: {path} and {os.path.join(out, 'performance_tables.md')}")
    # Leave no shared-memory files behind (a killed participant leaves /dev/shm/fastrtps_*).
    if shutil.which("fastdds"):
        subprocess.run(["fastdds", "shm", "clean"], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)


if __name__ == "__main__":
    main()
