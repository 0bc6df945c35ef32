"""Render an `sph run` VTK series with ParaView: particles as shaded spheres coloured by speed.

Usage (ParaView's Python, offscreen; ParaView 5.10 or later):

    pvpython --force-offscreen-rendering scripts/paraview/render_series.py out/dam_break/series.pvd out/dam_break/paraview/frame.png

    # an AVI instead of PNG frames (needs a ParaView built with FFmpeg or on Windows):
    pvpython --force-offscreen-rendering scripts/paraview/render_series.py out/dam_break/series.pvd out/dam_break/dam_break.avi

Arguments: the `.pvd` collection that `sph run` writes (`--format vtk`, the default) and the output
file. For a `.png` output ParaView writes one image per frame, `frame.0000.png`, `frame.0001.png`,
... (the output's folder is created). Optional: `--size 1280x720`, `--radius R` (sphere radius in
the data's length unit; default: half the particle spacing, estimated from the bounds and the
particle count), `--fps 20` (AVI only).

What it does, with the standard `paraview.simple` API: PVDReader loads the series (time steps from
the `.pvd`), a Calculator adds `speed = mag(velocity)`, the particles are shown with the Point
Gaussian representation as spheres of a fixed radius, coloured by speed (viridis, range over all
time steps, with a colour bar), the camera is an isometric view fitted to the bounds over all time
steps and kept for the whole animation, and SaveAnimation writes every time step.

`sph render` draws the same kind of images without ParaView (`sph render out/dam_break`).
"""

import argparse
import os
import sys

from paraview.simple import (  # noqa: F401  (pvpython provides paraview.simple)
    Calculator,
    ColorBy,
    CreateView,
    GetAnimationScene,
    GetColorTransferFunction,
    GetScalarBar,
    PVDReader,
    SaveAnimation,
    Show,
    UpdatePipeline,
)


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pvd", help="series.pvd written by `sph run`")
    parser.add_argument("output", help="frame.png (one PNG per frame) or movie.avi")
    parser.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT in pixels")
    parser.add_argument("--radius", type=float, default=None, help="sphere radius")
    parser.add_argument("--fps", type=int, default=20, help="frames per second (AVI)")
    return parser.parse_args(argv)


def timesteps(scene):
    """The data's time steps as a list (ParaView gives a bare number for a single step)."""
    values = scene.TimeKeeper.TimestepValues
    if values is None:
        return [0.0]
    if isinstance(values, (int, float)):
        return [float(values)]
    return list(values) or [0.0]


def series_ranges(source, scene):
    """The speed range and the bounds over every time step: colours and camera then stay the same
    for the whole animation."""
    lo, hi = float("inf"), float("-inf")
    bounds = [float("inf"), float("-inf")] * 3
    for t in timesteps(scene):
        source.UpdatePipeline(t)
        a, b = source.PointData["speed"].GetRange()
        lo, hi = min(lo, a), max(hi, b)
        frame = source.GetDataInformation().GetBounds()
        for i in range(3):
            bounds[2 * i] = min(bounds[2 * i], frame[2 * i])
            bounds[2 * i + 1] = max(bounds[2 * i + 1], frame[2 * i + 1])
    if not hi > lo:
        hi = lo + 1.0
    return lo, hi, bounds


def main(argv):
    args = parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))
    out_dir = os.path.dirname(os.path.abspath(args.output))
    os.makedirs(out_dir, exist_ok=True)

    reader = PVDReader(FileName=os.path.abspath(args.pvd))
    speed = Calculator(Input=reader)
    speed.ResultArrayName = "speed"
    speed.Function = "mag(velocity)"
    UpdatePipeline(proxy=speed)

    scene = GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()

    view = CreateView("RenderView")
    view.ViewSize = [width, height]
    view.OrientationAxesVisibility = 1
    view.Background = [1.0, 1.0, 1.0]
    # ParaView 5.10+ uses a palette background unless told otherwise.
    if hasattr(view, "UseColorPaletteForBackground"):
        view.UseColorPaletteForBackground = 0

    display = Show(speed, view)
    display.SetRepresentationType("Point Gaussian")
    display.ShaderPreset = "Sphere"
    info = reader.GetDataInformation()
    bounds = info.GetBounds()
    if args.radius is not None:
        radius = args.radius
    else:
        n = max(info.GetNumberOfPoints(), 1)
        sides = [bounds[1] - bounds[0], bounds[3] - bounds[2], bounds[5] - bounds[4]]
        volume = sides[0] * sides[1] * sides[2]
        if volume > 0.0:
            radius = 0.5 * (volume / n) ** (1.0 / 3.0)
        else:
            radius = 0.01 * max(max(sides), 1e-6)
    display.GaussianRadius = radius

    ColorBy(display, ("POINTS", "speed"))
    lut = GetColorTransferFunction("speed")
    lut.ApplyPreset("Viridis (matplotlib)", True)
    lo, hi, all_bounds = series_ranges(speed, scene)
    lut.RescaleTransferFunction(lo, hi)
    lut.AutomaticRescaleRangeMode = "Never"
    display.SetScalarBarVisibility(view, True)
    bar = GetScalarBar(lut, view)
    bar.Title = "speed"
    bar.ComponentTitle = "[m/s]"
    bar.TitleColor = [0.1, 0.1, 0.1]
    bar.LabelColor = [0.1, 0.1, 0.1]

    # Isometric camera fitted to the bounds over all time steps, kept for the whole animation.
    centre = [0.5 * (all_bounds[2 * i] + all_bounds[2 * i + 1]) for i in range(3)]
    view.CameraFocalPoint = centre
    view.CameraPosition = [centre[0] + 1.0, centre[1] + 0.8, centre[2] + 1.7]
    view.CameraViewUp = [0.0, 1.0, 0.0]
    view.ResetCamera(*all_bounds)

    if args.output.lower().endswith(".avi"):
        SaveAnimation(args.output, view, ImageResolution=[width, height], FrameRate=args.fps)
    else:
        SaveAnimation(args.output, view, ImageResolution=[width, height])
    print("wrote %s (%d time steps)" % (args.output, len(timesteps(scene))))


if __name__ == "__main__":
    main(sys.argv[1:])
