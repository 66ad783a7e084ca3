#!/usr/bin/env python3
"""Turns bench/run_bench.py's results.json into the Markdown tables of docs/performance.md,
each figure beside its target. Usage: report.py results.json out.md"""
import json
import sys

TARGETS = {"ratio": 0.90, "k1000_per_s": 50000, "pool_p99_us": 1000, "bytes_per_channel": 65536,
           "fit_us": 20.0, "triple_ns": 200.0}


def fmt(v, spec=".0f"):
    return "-" if v is None else format(v, spec)


def main(src, dst):
    r = json.load(open(src))
    m = r["machine"]
    lines = [f"Measured {m['date_utc']} on {m['nproc']} cores ({m['cpu']})"
             + (" — QUICK SMOKE RUN, not a measurement" if m.get("quick") else "") + ".", ""]
    if r.get("compute"):
        lines += ["### Compute (Google Benchmark, median of 5)", "",
                  "| benchmark | time | unit |", "|---|---|---|"]
        for name, b in r["compute"].items():
            lines.append(f"| {name} | {b['real_time']:.1f} | {b['time_unit']} |")
        lines += ["", f"Targets: triple solve ≤ {TARGETS['triple_ns']:.0f} ns, fit of a "
                  f"200-sample window ≤ {TARGETS['fit_us']:.0f} µs.", ""]
    if r.get("throughput"):
        lines += ["### Service throughput vs bare Fast DDS subscriber (same run)", "",
                  "| transport | samples/msg | channels | bare samples/s | service samples/s | ratio "
                  "(target ≥ 0.90) | service CPU % | queue overflow | estimates | estimates "
                  "deferred |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for t in r["throughput"]:
            lines.append(f"| {t['profile'].replace('goniobias_', '')} | {t['batch']} | {t['channels']} | "
                         f"{fmt(t['bare_per_s'])} | {fmt(t['service_per_s'])} | "
                         f"{fmt(t['ratio'], '.3f')} | {fmt(t['service_cpu_percent'])} | "
                         f"{fmt(t['service_queue_overflow'])} | {fmt(t.get('estimates'))} | "
                         f"{fmt(t.get('estimates_deferred'))} |")
        lines += ["", "Target at 1,000 channels: ≥ 50,000 samples/s delivered to the estimator "
                  "(load generator on the same 2 cores).", ""]
    if r.get("latency"):
        lines += ["### Latency: sample write → estimate publication (fixed load)", "",
                  "| transport | channels | load samples/s | bare p50/p99 µs | estimate p50/p99 µs "
                  "| pool adds p99 µs (target ≤ 1000) |", "|---|---|---|---|---|---|"]
        for t in r["latency"]:
            b, e = t.get("bare") or {}, t.get("estimate") or {}
            lines.append(f"| {t['profile'].replace('goniobias_', '')} | {t['channels']} | {t['rate_hz']} | "
                         f"{fmt(b.get('p50_us'))}/{fmt(b.get('p99_us'))} | "
                         f"{fmt(e.get('p50_us'))}/{fmt(e.get('p99_us'))} | "
                         f"{fmt(t.get('pool_added_p99_us'))} |")
        lines.append("")
    if r.get("memory"):
        lines += ["### Resident memory vs channel count (256-sample windows filled)", "",
                  "| channels | RSS MiB | samples accepted |", "|---|---|---|"]
        for t in r["memory"]:
            lines.append(f"| {t['channels']} | {t['rss_bytes'] / 2**20:.1f} | {fmt(t['samples_accepted'])} |")
        per = r["memory"][-1].get("bytes_per_channel_vs_smallest")
        lines += ["", f"Bytes per channel (slope, largest vs smallest): {fmt(per)} "
                  f"(target ≤ {TARGETS['bytes_per_channel']})", ""]
    if r.get("security"):
        sec = r["security"]
        lines += ["### DDS Security: secure beside plain (same run, UDP loopback)", "",
                  "| profile | samples/msg | channels | bare samples/s | service samples/s |",
                  "|---|---|---|---|---|"]
        for t in sec["throughput"]:
            lines.append(f"| {'secure' if t['secure'] else 'plain'} | {t['batch']} | {t['channels']} | "
                         f"{fmt(t['bare_per_s'])} | {fmt(t['service_per_s'])} |")
        lines += ["", "| samples/msg | service secure/plain | bare secure/plain |", "|---|---|---|"]
        for q in sec["ratios"]:
            lines.append(f"| {q['batch']} | {fmt(q['service_secure_over_plain'], '.3f')} | "
                         f"{fmt(q['bare_secure_over_plain'], '.3f')} |")
        lines += ["", "| profile | load samples/s | bare p50/p99 µs | estimate p50/p99 µs |",
                  "|---|---|---|---|"]
        for t in sec["latency"]:
            b, e = t.get("bare") or {}, t.get("estimate") or {}
            lines.append(f"| {'secure' if t['secure'] else 'plain'} | {t['rate_hz']} | "
                         f"{fmt(b.get('p50_us'))}/{fmt(b.get('p99_us'))} | "
                         f"{fmt(e.get('p50_us'))}/{fmt(e.get('p99_us'))} |")
        for kind, a in sec.get("added_latency_us", {}).items():
            lines.append(f"\nSecurity adds {fmt(a['p50_us'])} µs at p50 and {fmt(a['p99_us'])} µs "
                         f"at p99 ({'write → receive' if kind == 'bare' else 'write → estimate'}).")
        lines.append("")
    open(dst, "w").write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
