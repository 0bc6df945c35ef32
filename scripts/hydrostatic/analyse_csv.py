#!/usr/bin/env python3
"""Hydrostatic-tank analysis of one sph run's CSV frames (plain Python 3, no numpy).

usage: analyse.py OUTDIR --dt DT --every K --spacing S [--summary SUMMARY.json]
                  [--window 0.3] [--json RESULT.json]

Frame i (frame_%06d.csv, sorted) is taken to be at t = min(i*K, steps)*DT, where steps is
read from the run summary (if given), so that a final frame written off-cadence gets the
run's end time.

Per frame:
  * interior set: h < x < 0.4-h, h < z < 0.4-h, h < y < H-h (h = 2*spacing, H = 0.6 nominal);
    least-squares fit p = a + b*y over it; slope ratio = -b / (rho0*g)
  * bottom layer: particles with y < spacing; ratio = mean(p) / (rho0*g*(H - mean(y)))
  * max speed over all particles
Over the frames with t >= t_end - window: mean/min/max slope ratio, mean bottom ratio,
max of max speed; also the final frame's max speed and the settle time: the time of the
first frame from which every later frame (whole run) has max speed < 0.02*sqrt(g*H).
"""
import argparse
import glob
import json
import math
import os
import sys

RHO0 = 1000.0
G = 9.81
H_NOM = 0.6
LX = 0.4
LZ = 0.4
SETTLE = 0.02 * math.sqrt(G * H_NOM)  # 0.0485 m/s


def analyse_frame(path, spacing, h):
    n = 0
    # interior least-squares sums
    m = 0
    sy = sp = syy = syp = 0.0
    # bottom layer
    nb = 0
    by = bp = 0.0
    vmax2 = 0.0
    with open(path) as f:
        header = f.readline().strip().split(",")
        ix, iy, iz = header.index("x"), header.index("y"), header.index("z")
        ivx, ivy, ivz = header.index("vx"), header.index("vy"), header.index("vz")
        ip = header.index("pressure")
        for line in f:
            c = line.split(",")
            if len(c) < len(header):
                continue
            x = float(c[ix]); y = float(c[iy]); z = float(c[iz])
            vx = float(c[ivx]); vy = float(c[ivy]); vz = float(c[ivz])
            p = float(c[ip])
            n += 1
            v2 = vx * vx + vy * vy + vz * vz
            if v2 > vmax2 or v2 != v2:
                vmax2 = v2 if v2 == v2 else float("inf")
            if h < x < LX - h and h < z < LZ - h and h < y < H_NOM - h:
                m += 1
                sy += y; sp += p; syy += y * y; syp += y * p
            if y < spacing:
                nb += 1
                by += y; bp += p
    slope = None
    if m >= 2:
        den = m * syy - sy * sy
        if den > 0:
            b = (m * syp - sy * sp) / den
            slope = -b / (RHO0 * G)
    bottom = None
    if nb > 0:
        ym = by / nb
        bottom = (bp / nb) / (RHO0 * G * (H_NOM - ym))
    return dict(n=n, interior=m, bottom_n=nb, slope=slope, bottom=bottom,
                vmax=math.sqrt(vmax2))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("outdir")
    ap.add_argument("--dt", type=float, required=True)
    ap.add_argument("--every", type=int, required=True)
    ap.add_argument("--spacing", type=float, required=True)
    ap.add_argument("--summary")
    ap.add_argument("--window", type=float, default=0.3)
    ap.add_argument("--json")
    a = ap.parse_args()
    h = 2.0 * a.spacing

    files = sorted(glob.glob(os.path.join(a.outdir, "frame_*.csv")))
    steps = None
    if a.summary and os.path.exists(a.summary):
        with open(a.summary) as f:
            steps = json.load(f).get("steps")
    frames = []
    for i, path in enumerate(files):
        k = i * a.every
        if steps is not None:
            k = min(k, steps)
        r = analyse_frame(path, a.spacing, h)
        r["t"] = k * a.dt
        r["file"] = os.path.basename(path)
        frames.append(r)
    if not frames:
        res = dict(frames=0)
    else:
        t_end = frames[-1]["t"]
        win = [fr for fr in frames if fr["t"] >= t_end - a.window - 1e-9]
        sl = [fr["slope"] for fr in win if fr["slope"] is not None]
        bo = [fr["bottom"] for fr in win if fr["bottom"] is not None]
        settled = None
        for fr in reversed(frames):
            if fr["vmax"] < SETTLE:
                settled = fr["t"]
            else:
                break
        res = dict(
            frames=len(frames), window_frames=len(win), t_end=t_end,
            window_start=win[0]["t"], particles=frames[-1]["n"],
            interior=frames[-1]["interior"], bottom_n=frames[-1]["bottom_n"],
            slope_mean=sum(sl) / len(sl) if sl else None,
            slope_min=min(sl) if sl else None, slope_max=max(sl) if sl else None,
            bottom_mean=sum(bo) / len(bo) if bo else None,
            vmax_window=max(fr["vmax"] for fr in win),
            vmax_final=frames[-1]["vmax"],
            settled_after=settled, settle_threshold=SETTLE,
            per_frame=[dict(t=fr["t"], slope=fr["slope"], bottom=fr["bottom"],
                            vmax=fr["vmax"]) for fr in frames],
        )
    out = json.dumps(res, indent=1)
    if a.json:
        with open(a.json, "w") as f:
            f.write(out)
    brief = {k: v for k, v in res.items() if k != "per_frame"}
    print(json.dumps(brief))


if __name__ == "__main__":
    main()
