#!/usr/bin/env python3
"""Collect results/*.meta.json + *.analysis.json + *.summary.json into table.md."""
import json, os

ORDER = []
for sp in ("0.04", "0.02"):
    for w in ("DensityMap", "Particles"):
        for m in ("wcsph", "pcisph", "dfsph", "pbf"):
            ORDER.append(f"s{sp}_{m}_{w}")
ORDER += ["s0.01_wcsph_DensityMap", "s0.01_dfsph_DensityMap"]

def load(p):
    try:
        with open(p) as f:
            return json.load(f)
    except Exception:
        return None

def f3(x):
    if x is None:
        return "—"
    return f"{x:.3f}" if abs(x) >= 0.001 or x == 0 else f"{x:.1e}"

def f4(x):
    return "—" if x is None else f"{x:.4f}"

rows = []
hdr = ("| spacing (m) | particles | method | walls | dt (s) | slope ratio mean [min–max] | "
       "bottom-layer ratio | max speed, last 0.3 s (m/s) | final max speed (m/s) | "
       "settled after (s) | status |")
sep = "|" + "---|" * 11
rows.append(hdr); rows.append(sep)
for tag in ORDER:
    meta = load(f"results/{tag}.meta.json")
    if meta is None:
        continue
    an = load(f"results/{tag}.analysis.json") or {}
    sm = load(f"results/{tag}.summary.json") or {}
    rc = meta["rc"]
    parts = sm.get("particles")
    if parts is None:
        parts = an.get("particles")
    if parts is None:
        parts = {0.04: 1500, 0.02: 12000, 0.01: 96000}.get(meta["spacing"])
    stderr = ""
    try:
        stderr = open(f"results/{tag}.stderr").read().strip()
    except Exception:
        pass
    timed_out = rc in (124, 130, 137) and meta["spacing"] == 0.01
    if timed_out:
        status = f"not run (time): stopped after {meta['wall_s']/60:.0f} min wall"
        if an.get("t_end") is not None:
            status += f" at t = {an['t_end']:.3f} s"
        cells = ["—"] * 5
    else:
        if rc == 0:
            status = f"completed ({meta['wall_s']:.0f} s wall)"
        elif rc == 3:
            msg = sm.get("error") or stderr.splitlines()[-1] if (sm.get("error") or stderr) else ""
            status = f"blew up (exit 3): {msg}".replace("|", "\\|")
        else:
            msg = (stderr.splitlines()[-1] if stderr else "")
            status = f"exit {rc}: {msg}".replace("|", "\\|")
        if an.get("frames"):
            s = (f"{f3(an['slope_mean'])} [{f3(an['slope_min'])}–{f3(an['slope_max'])}]"
                 if an.get("slope_mean") is not None else "—")
            st = an.get("settled_after")
            cells = [s, f3(an.get("bottom_mean")), f4(an.get("vmax_window")),
                     f4(an.get("vmax_final")), "never" if st is None else (f"{st:.3f} (final frame only)" if abs(st - an["t_end"]) < 1e-9 else f"{st:.3f}")]
        else:
            cells = ["—"] * 5
    dt = meta["dt"]
    rows.append("| " + " | ".join([f"{meta['spacing']:g}", f"{parts:,}" if isinstance(parts, int) else str(parts),
                                   meta["method"], meta["walls"], f"{dt:g}"] + cells + [status]) + " |")

note = open("note.md").read() if os.path.exists("note.md") else ""
with open("table.md", "w") as f:
    f.write("# Hydrostatic tank — \"before\" baseline (/tmp/sph-before)\n\n")
    f.write("\n".join(rows) + "\n\n" + note)
print("\n".join(rows))
