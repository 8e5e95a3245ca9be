"""Plots of the evaluation (matplotlib, Agg): the original's Figure 4.11 with each tracker's
measured failure boundary, IDF1 against speed, prediction error against horizon, belt speed."""
from __future__ import annotations

import os
from typing import Dict, List

import numpy as np

TRACKER_STYLE = {"motion": dict(marker="o", ls="-", lw=1.8, ms=7, label="motion tracker (this work)"),
                 "original": dict(marker="s", ls="--", lw=1.8, ms=7, label="original tracker (baseline)"),
                 "motion_clean": dict(marker="o", ls="-", lw=0.7, ms=4, label="motion tracker, no misses/false positives"),
                 "original_clean": dict(marker="s", ls="--", lw=0.7, ms=4, label="original tracker, no misses/false positives")}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_4_11(rows: List[dict], bounds: Dict, shape: str, path: str, view_length: float = 0.0) -> None:
    """Max belt speed vs spacing at each FPS: the original's limit v = FPS x spacing (its eq.
    4.3), 3x that (the goal), and each tracker's measured boundary: the highest grid speed up to
    which every speed gives IDF1 >= 0.99 and no ID switch. Hollow markers: the tracker passed at
    every speed tested (the boundary is at least that); a cross at 0: it passed at none. With
    view_length (m of belt in view), the speed at which a bottle is in view for 3 frames."""
    plt = _plt()
    b = bounds.get(shape, {})
    fkeys = sorted(b, key=float)
    if not fkeys:
        return
    fps_list = [float(f) for f in fkeys]
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    sp_all = sorted({float(s) for f in b.values() for s in f})
    xs = np.linspace(0, max(sp_all) * 1.08, 50)
    top = 0.1
    for ci, (fkey, fps) in enumerate(zip(fkeys, fps_list)):
        c = colors[ci % len(colors)]
        ax.plot(xs, fps * xs, color=c, lw=1.2, ls=":", alpha=0.9)
        ax.plot(xs, 3 * fps * xs, color=c, lw=0.9, ls=(0, (6, 3, 1, 3)), alpha=0.6)
        if view_length > 0:
            ax.axhline(fps * view_length / 3.0, color=c, lw=0.8, ls=(0, (2, 2)), alpha=0.5)
        per = b[fkey]
        for tr, st in TRACKER_STYLE.items():
            pts = sorted((float(s), d[tr]) for s, d in per.items() if tr in d)
            if not pts:
                continue
            x = [p[0] for p in pts]
            y = [p[1]["speed"] for p in pts]
            top = max(top, max(y))
            ax.plot(x, y, color=c, ls=st["ls"], lw=st["lw"])
            for xi, (_, d) in zip(x, pts):
                if d["none_passed"]:
                    ax.plot([xi], [0.0], marker="x", color=c, ms=st["ms"])
                else:
                    ax.plot([xi], [d["speed"]], marker=st["marker"], color=c, ms=st["ms"],
                            mfc="none" if d["all_passed"] else c)
        ax.plot([], [], color=c, lw=3, label=f"{fps:g} FPS")
    ax.plot([], [], color="k", ls=":", lw=1.2, label="original's limit v = FPS x spacing (eq. 4.3)")
    ax.plot([], [], color="k", ls=(0, (6, 3, 1, 3)), lw=0.9, label="3 x that (goal)")
    if view_length > 0:
        ax.plot([], [], color="k", ls=(0, (2, 2)), lw=0.8,
                label=f"a bottle in view for 3 frames ({view_length:.2f} m of belt seen)")
    for st in TRACKER_STYLE.values():
        ax.plot([], [], color="k", marker=st["marker"], ls=st["ls"], lw=st["lw"], ms=st["ms"], label=st["label"])
    ax.set_xlabel("bottle spacing (m)")
    ax.set_ylabel("max belt speed (m/s)")
    ax.set_title(f"Max belt speed vs spacing ({shape} belt): IDF1 >= 0.99 and 0 ID switches")
    ax.set_xlim(0, max(sp_all) * 1.08)
    ax.set_ylim(0, max(top * 1.25, max(fps_list) * max(sp_all) * 1.1))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", framealpha=0.85)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def idf1_vs_k(rows: List[dict], shape: str, path: str) -> None:
    """IDF1 against the speed in multiples of the original's limit, per spacing and FPS."""
    plt = _plt()
    rs = [r for r in rows if r["shape"] == shape and not r.get("skipped") and r.get("detector", "realistic") == "realistic"]
    if not rs:
        return
    spacings = sorted({r["spacing"] for r in rs})
    fig, axes = plt.subplots(1, len(spacings), figsize=(4.2 * len(spacings), 3.8), squeeze=False, sharey=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fps_list = sorted({r["fps"] for r in rs})
    for ax, s in zip(axes[0], spacings):
        for ci, fps in enumerate(fps_list):
            for tr, st in list(TRACKER_STYLE.items())[:2]:
                pts = sorted((r["k"], r["idf1"]) for r in rs if r["spacing"] == s and r["fps"] == fps and r["tracker"] == tr)
                if pts:
                    ax.plot(*zip(*pts), color=colors[ci % len(colors)], marker=st["marker"], ls=st["ls"], ms=4,
                            label=f"{tr}, {fps:g} FPS")
            pts = sorted({(r["k"], r["ceiling_idf1"]) for r in rs if r["spacing"] == s and r["fps"] == fps})
            if pts:
                ax.plot(*zip(*pts), color=colors[ci % len(colors)], ls=":", lw=0.8)
        ax.axhline(0.99, color="k", lw=0.6)
        ax.set_title(f"spacing {s:g} m")
        ax.set_xlabel("belt speed / (FPS x spacing)")
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("IDF1 (dotted: ceiling of the rules)")
    axes[0][-1].legend(fontsize=6.5, loc="lower left")
    fig.suptitle(f"{shape} belt")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def prediction_vs_horizon(results: Dict[str, dict], path: str) -> None:
    """Median and p95 3D error against horizon, per method, for each prediction sequence."""
    plt = _plt()
    shapes = [s for s in ("straight", "arc") if s in results]
    if not shapes:
        return
    fig, axes = plt.subplots(1, len(shapes), figsize=(5.5 * len(shapes), 4.0), squeeze=False)
    for ax, shape in zip(axes[0], shapes):
        res = results[shape]
        for method, tab in res["errors"].items():
            hs = sorted(float(h) for h in tab)
            p50 = [tab[str(h) if str(h) in tab else repr(h)]["p50_mm"] for h in hs]
            p95 = [tab[str(h) if str(h) in tab else repr(h)]["p95_mm"] for h in hs]
            line, = ax.plot(hs, p50, marker="o", ms=3, label=f"{method} median")
            ax.plot(hs, p95, ls="--", color=line.get_color(), lw=0.9, label=f"{method} p95")
        ax.set_yscale("log")
        ax.set_xlabel("horizon (s)")
        ax.set_ylabel("3D prediction error (mm)")
        ax.set_title(f"{shape} belt, {res['speed']} m/s, spacing {res['spacing']} m, {res['fps']:g} FPS")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6.5)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def belt_speed(results: Dict[str, dict], path: str) -> None:
    """Relative error of the virtual encoder's speed over time, with its +-2 sigma."""
    plt = _plt()
    shapes = [s for s in ("straight", "arc") if s in results]
    fig, axes = plt.subplots(1, max(1, len(shapes)), figsize=(5.5 * max(1, len(shapes)), 3.6), squeeze=False)
    for ax, shape in zip(axes[0], shapes):
        ser = results[shape]["belt_series"]
        t = np.array(ser["t"])
        e = np.array(ser["rel_err"]) * 100
        sd = np.array(ser["rel_std"]) * 100
        if len(t):
            ax.fill_between(t, e - 2 * sd, e + 2 * sd, alpha=0.25, label="+-2 sigma (its own)")
            ax.plot(t, e, lw=1, label="speed error")
        ax.axhline(1.0, color="r", lw=0.6, ls="--")
        ax.axhline(-1.0, color="r", lw=0.6, ls="--", label="+-1 % (goal)")
        ax.set_xlabel("sim time (s)")
        ax.set_ylabel("belt speed error (%)")
        ax.set_title(f"virtual encoder, {shape} belt at {results[shape]['speed']} m/s")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def all_plots(rows, bounds, pred_results, out_dir: str, view_length: Dict[str, float] = None) -> List[str]:
    os.makedirs(out_dir, exist_ok=True)
    out = []
    for shape in sorted({r["shape"] for r in rows}):
        p = os.path.join(out_dir, f"fig_4_11_{shape}.png")
        figure_4_11(rows, bounds, shape, p, (view_length or {}).get(shape, 0.0))
        out.append(p)
        p = os.path.join(out_dir, f"idf1_vs_speed_{shape}.png")
        idf1_vs_k(rows, shape, p)
        out.append(p)
    if pred_results:
        p = os.path.join(out_dir, "prediction_error_vs_horizon.png")
        prediction_vs_horizon(pred_results, p)
        out.append(p)
        p = os.path.join(out_dir, "belt_speed_error.png")
        belt_speed(pred_results, p)
        out.append(p)
    return [p for p in out if os.path.exists(p)]
