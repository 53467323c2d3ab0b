"""``warpwalk bench``: the tables of a throughput measurement (``warpwalk.bench.run_bench``)."""

PROFILE_CANDIDATES = 256  # walks of ``--profile`` without N
NOISY_SPREAD = 0.15  # round spread above which the text says the machine moved while measuring


def format_table(result: dict) -> str:
    """Human-readable tables of ``run_bench`` output."""
    rows = result["rows"]
    mem = result["memory_per_candidate_bytes"]
    lines = [
        f"warpwalk bench: Bip, dt {result['timestep_s']} s, {result['threads']} warpwalk threads, "
        f"{result['cpu']} ({result['cpu_count']} CPUs), warp-lang {result['warp_version']}, "
        f"load average {result['load_average_before'][0]:.2f}, best of {result['repeat']}",
        "vector extensions: " + (" ".join(result["cpu_vector_extensions"]) or "unknown"),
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
    if result["repeat"] > 1:
        spread = ", ".join(f"N {r['candidates']} {r['round_spread']:.0%}" for r in rows)
        lines += ["", f"round spread (slowest of the {result['repeat']} rounds over the best, largest per row): {spread}"]
        if max(r["round_spread"] for r in rows) > NOISY_SPREAD:
            lines.append("the machine moved while measuring: compare ratios within one run only")
    if result["profile"] is not None:
        lines += ["", *format_profile(result["profile"])]
    return "\n".join(lines)


def format_profile(p: dict) -> list[str]:
    """The lines of the per-part profile table (``warpwalk.profile.run_profile`` output)."""
    full = p["full_step"]["cpu_us"]
    lines = [
        f"profile: {p['candidates']} candidates after {p['walk_s']:g} s of the walk scenario "
        f"({p['fallen']} fallen, {p['failed']} failed), {p['reps']} repetitions, {p['threads']} threads",
        "us per candidate-step: CPU = process CPU time over all threads; wall x threads",
        f"{'part':<14} {'CPU':>9} {'wall x thr':>11} {'of full':>8}",
    ]
    rows = [*p["parts"].items(), ("sum of parts", p["sum_of_parts"]), ("full step", p["full_step"])]
    for name, c in rows:
        lines.append(f"{name:<14} {c['cpu_us']:>9.2f} {c['wall_us']:>11.2f} {c['cpu_us'] / full:>8.0%}")
    return lines
