"""Stance-foot slip under thrown balls, and why (the < 1 cm target was withdrawn; tests/test_walking.py
holds a regression bound).

Part 1 walks the ball scenarios of tests/test_walking.py (0.5 m/s, 8 launch times 0.07 s apart,
on land and in 0.5 m of water) with the first ball only and with all three, and prints the
largest stance-foot slip of each walk [mm].

Part 2 takes one of those walks and follows the whole character's angular momentum about the
vertical axis through the stance foot's CoM (on land, ground torsion is the only external torque
about it once the ball has left) and the stance foot's heading, from the ball's hit until the swing
foot lands; with --plot it draws them.

    python benchmarks/ball_slip.py [--first 4.35] [--level 0] [--plot docs/ball_slip.png]
"""

from __future__ import annotations

import argparse

import numpy as np

from warpwalk.balls import BallThrows
from warpwalk.controller_arrays import load_controller
from warpwalk.dynamics import forward_kinematics, momentum
from warpwalk.liquid import LiquidSchedule
from warpwalk.model import load_character
from warpwalk.walk import CommandSchedule, run_walks

FIRSTS = 4.0 + 0.07 * np.arange(8)
LEVELS = (0.0, 0.5)
SPEED = 0.5
FPS = 500.0


def slip_table(model, ctrl) -> None:
    cases = [(f, h) for h in LEVELS for f in FIRSTS]
    print("| balls | level [m] | " + " | ".join(f"{f:.2f} s" for f in FIRSTS) + " |")
    print("|---|---:|" + "---:|" * len(FIRSTS))
    for count, duration in ((1, 6.5), (3, 16.0)):
        res = run_walks(model, ctrl, duration=duration, commands=CommandSchedule.make(speed=SPEED),
                        liquid=[LiquidSchedule.make(level=h) for _, h in cases],
                        balls=[BallThrows(count=count, first=f) for f, _ in cases])  # fmt: skip
        slip = 1000 * res.metrics["max_stance_slip"].reshape(len(LEVELS), len(FIRSTS))
        falls = res.metrics["fell"].reshape(len(LEVELS), len(FIRSTS))
        for h, row, fell in zip(LEVELS, slip, falls):
            cells = " | ".join(f"{s:.1f}" + (" (fell)" if f else "") for s, f in zip(row, fell))
            print(f"| {count} | {h} | {cells} |")


def heading(quat: np.ndarray) -> np.ndarray:
    """Heading [deg] of each body's forward (z) axis about the vertical (y); quat (..., 4) w, x, y, z."""
    w, x, y, z = np.moveaxis(quat, -1, 0)
    return np.degrees(np.arctan2(2 * (x * z + w * y), 1 - 2 * (x * x + y * y)))


def follow_hit(model, ctrl, first: float, level: float, plot: str | None) -> None:
    throws = BallThrows(count=1, first=first)
    res = run_walks(model, ctrl, duration=first + 1.5, commands=CommandSchedule.make(speed=SPEED),
                    liquid=LiquidSchedule.make(level=level), balls=throws, fps=FPS)  # fmt: skip
    t, stance = res.frames["time"], res.frames["stance"][:, 0]
    q, qd = res.frames["q"][:, 0], res.frames["qd"][:, 0]
    kin = forward_kinematics(model, q, qd)
    ball = res.recordings[0].ball_pos[:, 0]
    vel = np.gradient(ball, t, axis=0)[:, [0, 2]]
    kick = np.linalg.norm(np.diff(vel, axis=0), axis=1) > 0.05
    k_hit = int(np.argmax(kick & (t[1:] > first + 0.01)))
    gap = np.linalg.norm(ball[:, None] - kin["pos"], axis=-1).min(1)  # to the nearest body CoM
    k_off = k_hit + int(np.argmax(gap[k_hit:] > throws.radius + 0.15))  # the ball has left
    s = stance[k_hit]
    k_land = k_hit + int(np.argmax(stance[k_hit:] != s))
    foot = model.body_names.index(("lFoot", "rFoot")[s])
    span = slice(k_hit - int(0.05 * FPS), k_land + 1)
    lz = momentum(model, q[span], qd[span], point=kin["pos"][span, foot])[1][:, 1]
    yaw = heading(kin["quat"][span, foot]) - heading(kin["quat"][k_hit, foot])
    pelvis = heading(kin["quat"][span, 0]) - heading(kin["quat"][k_hit, 0])
    i_off = k_off - span.start
    print(f"\nfirst ball at {first:.2f} s, level {level} m: slip {1000 * res.metrics['max_stance_slip'][0]:.1f} mm; "
          f"hit at {t[k_hit]:.3f} s, {'left right'.split()[s]} stance, swing foot lands at {t[k_land]:.3f} s")
    print(f"angular momentum about the stance foot's vertical axis: {lz[0]:+.2f} N m s before the hit, "
          f"{lz[:i_off + 1].max():+.2f} at most, {lz[-2]:+.2f} before landing")
    rate = -np.diff(lz[i_off:]) * FPS
    print(f"ground torsion on the stance foot (and the liquid's torque) after the ball left ({t[k_off]:.3f} s): "
          f"{np.percentile(rate, 10):.1f}-{np.percentile(rate, 90):.1f} N m (10-90 %)")
    print(f"turned by landing: stance foot {yaw[-2]:+.1f} deg, pelvis {pelvis[-2]:+.1f} deg")
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        tt = t[span] - t[k_hit]
        fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
        a.plot(tt, lz)
        a.set_ylabel("L about stance foot [N m s]")
        b.plot(tt, yaw, label="stance foot")
        b.plot(tt, pelvis, label="pelvis")
        b.set_ylabel("heading change [deg]")
        b.set_xlabel("time after the hit [s]")
        for ax in (a, b):
            ax.axvline(t[k_off] - t[k_hit], color="grey", lw=0.8, label="the ball has left")
        b.legend()
        fig.suptitle(f"side ball at {first:.2f} s, {level} m: slip {1000 * res.metrics['max_stance_slip'][0]:.0f} mm")
        fig.tight_layout()
        fig.savefig(plot, dpi=100)
        print(f"wrote {plot}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--first", type=float, default=4.35, help="launch time of the walk followed in part 2 [s]")
    ap.add_argument("--level", type=float, default=0.0, help="water level of that walk [m]")
    ap.add_argument("--plot", help="PNG of part 2")
    args = ap.parse_args()
    model = load_character()
    ctrl = load_controller(model)
    slip_table(model, ctrl)
    follow_hit(model, ctrl, args.first, args.level, args.plot)


if __name__ == "__main__":
    main()
