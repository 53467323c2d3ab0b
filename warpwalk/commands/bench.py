"""``warpwalk bench``: the tables of a throughput measurement (``warpwalk.bench.run_bench``)."""


def format_table(result: dict) -> str:
    """Human-readable tables of ``run_bench`` output."""
    rows = result["rows"]
    mem = result["memory_per_candidate_bytes"]
    lines = [
        f"warpwalk bench: Bip, dt {result['timestep_s']} s, {result['threads']} warpwalk threads, "
        f"{result['cpu']} ({result['cpu_count']} CPUs), warp-lang {result['warp_version']}, "
        f"load average {result['load_average_before'][0]:.2f}, best of {result['repeat']}",
        "scenarios: " + "; ".join(f"{k}: {v}" for k, v in result["scenarios"].items() if v),
        "warm-up / compile [s]: " + ", ".join(f"{k} {v:.2f}" for k, v in result["warmup_s"].items()),
        f"memory per candidate: {mem['simulation'] / 1024:.1f} kB simulation, {mem['walk'] / 1024:.1f} kB walk",
        "",
        result["units"],
    ]
    rate_cols = [c for c in rows[0] if c.startswith(("warpwalk_", "mujoco_"))]
    lines.append(f"{'N':>6} {'steps':>6} " + " ".join(f"{c.replace('warpwalk_', 'ww_'):>17}" for c in rate_cols))
    for r in rows:
        lines.append(f"{r['candidates']:>6} {r['steps']:>6} " + " ".join(f"{r[c]:>17,.0f}" for c in rate_cols))
    derived = [c for c in rows[0] if c.startswith(("ratio_", "realtime_"))]
    lines += ["", "ratio = warpwalk / MuJoCo 2 threads (passive: no fluid; liquid, walk: fluid); "
              "realtime = simulated s per wall s of one candidate"]  # fmt: skip
    lines.append(f"{'N':>6} " + " ".join(f"{c:>16}" for c in derived))
    for r in rows:
        lines.append(f"{r['candidates']:>6} " + " ".join(f"{r[c]:>16.2f}" for c in derived))
    return "\n".join(lines)
