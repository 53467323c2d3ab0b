"""The documented JSON summary of one walk (``warpwalk walk --json``, each file of ``warpwalk export``)
and the USD layer metadata that carries it."""

from __future__ import annotations

import math

import numpy as np

from . import __version__
from .provenance import warp_version
from .replay import ParamsFile
from .speed_window import last_window, window_speeds

CONVERGED = 0.01  # relative speed error over the last seconds for "converged"
CONVERGED_WINDOW = 5.0  # s
MIN_CONVERGED_SPAN = 0.5  # of CONVERGED_WINDOW: at least this much of it walked for "converged"


def usd_metadata(summary: dict, controller, params: ParamsFile | None) -> dict:
    """customLayerData of a walk's USD: its summary, controller file and, from a parameter file, its
    path, parameter names and values, and for a sweep's best file its run, desired speed [m/s] (the
    cell's), fitness and objective metrics."""
    meta = {**summary, "controller": str(controller or "default")}
    if params:
        meta.update(params_file=str(params.path), parameter_names=params.names,
                    parameter_values=[float(v) for v in params.values])  # fmt: skip
        if params.cell:
            metrics = {k: v for k, v in (params.metrics or {}).items() if v is not None}
            meta.update(run=params.run, speed=float(params.cell["speed"]), fitness=params.fitness,
                        objective_metrics=metrics)  # fmt: skip
    return {k: v for k, v in meta.items() if v is not None}


def walk_summary(res, liquid, balls, duration: float, wall: float, candidate: int = 0) -> dict:
    """The documented JSON object of one walk: ``candidate`` of ``res``, walked in ``liquid`` with ``balls``."""
    c = candidate
    m = {k: v[c] for k, v in res.metrics.items() if np.ndim(v) == 1}
    distance, desired, spans = last_window(res.series, CONVERGED_WINDOW)
    span = float(spans[c])  # 0: fallen (or failed) before the end window
    end_error = float(window_speeds(distance[c], desired[c], span)["speed_error"]) if span > 0 else None
    sim = float(m["sim_seconds"])
    return {
        "fell": bool(m["fell"]),
        "failed": bool(m["failed"]),
        "fall_time": float(m["fall_time"]) if m["fell"] else None,
        "mean_speed": float(m["mean_speed"]),
        "desired_speed": float(m["desired_speed"]),
        "speed_error": float(m["speed_error"]),
        "speed_window_s": float(m["speed_window"]),
        "mean_coronal_speed": float(m["mean_coronal_speed"]),
        "end_speed_error": end_error,
        "end_window_s": span if span > 0 else None,
        "converged": bool(end_error is not None and end_error <= CONVERGED and not m["fell"]
                          and span > MIN_CONVERGED_SPAN * CONVERGED_WINDOW),
        "steps": int(m["steps"]),
        "unstable_steps": int(m["unstable_steps"]),
        "max_stance_slip_m": float(m["max_stance_slip"]),
        "delta": float(m["delta"]),
        "energy": float(m["energy"]),
        "drag": float(m["drag"]),
        "accel": float(m["accel"]),
        "level": float(liquid.at(0.0)[0]),
        "density": float(liquid.at(0.0)[1]),
        "viscosity": float(liquid.at(0.0)[2]),
        "drag_model": liquid.drag_model,
        "added_mass": liquid.added_mass,
        "liquid_changes": liquid.changes(),
        "balls": balls.count,
        "duration": duration,
        "sim_seconds": sim,
        "wall_seconds": wall,
        "realtime_factor": sim / wall if wall > 0 else math.inf,
        "warpwalk_version": __version__,
        "warp_version": warp_version(),
    }
