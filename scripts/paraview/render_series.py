"""Render an `sph run` VTK series with ParaView: particles as shaded spheres coloured by speed.

Usage (ParaView's Python; tested with ParaView 5.11, written for 5.10 or later):

    # PNG frames out/dam_break/paraview/frame.0000.png, frame.0001.png, ...
    xvfb-run -a pvpython --force-offscreen-rendering scripts/paraview/render_series.py out/dam_break/series.pvd out/dam_break/paraview/frame.png

    # a movie instead (.avi or .ogv; needs a ParaView built with FFmpeg/Theora, as Debian's is):
    xvfb-run -a pvpython --force-offscreen-rendering scripts/paraview/render_series.py out/dam_break/series.pvd out/dam_break/dam_break.avi

`xvfb-run -a` (package `xvfb`) gives a ParaView built for X, like Debian's `paraview` package, the
X server it needs on a machine without a display (SSH, CI, a container); on a desktop, or with
ParaView's own EGL or OSMesa builds (paraview.org), leave it out.

Arguments: the `.pvd` collection that `sph run` writes (`--format vtk`, the default) and the output
file. For an image output (`.png`, `.jpg`, `.tif`, `.bmp`) ParaView writes one image per time step,
`frame.0000.png`, `frame.0001.png`, ... (the output's folder is created). Options:
`--size 1280x720`; `--radius R` (sphere radius in the data's length unit; default: half the
particle spacing, estimated from the first frame's bounds and particle count); `--range LO HI`
(speed colour range; default: the range over all time steps); `--zoom Z` (default 1; larger
brings the camera closer); `--fps 20` (movies only).

What it does, with the standard `paraview.simple` API: PVDReader loads the series (time steps from
the `.pvd`), a Calculator adds `speed = mag(velocity)`, the particles are shown with the Point
Gaussian representation as spheres of a fixed radius, coloured by speed (Viridis, one range for the
whole animation, with a colour bar), the simulated time is written in the upper left corner, the
camera is an isometric view fitted to the bounds over all time steps and kept for the whole
animation, and SaveAnimation writes every time step.

`sph render` draws the same kind of images without ParaView (`sph render out/dam_break`).
"""

import argparse
import math
import os
import sys

from paraview.simple import (  # pvpython provides paraview.simple
    Calculator,
    ColorBy,
    CreateView,
    GetAnimationScene,
    GetColorTransferFunction,
    GetScalarBar,
    PVDReader,
    PythonAnnotation,
    SaveAnimation,
    Show,
)

IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")
MOVIE_EXTENSIONS = (".avi", ".ogv")
DARK = [0.1, 0.1, 0.1]
DIRECTION = [1.0, 0.8, 1.7]  # from the scene towards the camera (y up, as in the scenes)
UP = [0.0, 1.0, 0.0]


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pvd", help="series.pvd written by `sph run`")
    parser.add_argument("output", help="frame.png (one image per time step) or movie.avi/.ogv")
    parser.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT in pixels")
    parser.add_argument("--radius", type=float, default=None, help="sphere radius")
    parser.add_argument("--range", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                        help="speed colour range (default: over all time steps)")
    parser.add_argument("--zoom", type=float, default=1.0,
                        help="camera zoom after fitting the bounds (>1: closer)")
    parser.add_argument("--fps", type=int, default=20, help="frames per second (movies)")
    args = parser.parse_args(argv)
    try:
        args.width, args.height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        parser.error("--size must be WIDTHxHEIGHT, e.g. 1280x720, not %r" % args.size)
    ext = os.path.splitext(args.output)[1].lower()
    if ext not in IMAGE_EXTENSIONS + MOVIE_EXTENSIONS:
        parser.error("output must end in one of %s, not %r"
                     % (" ".join(IMAGE_EXTENSIONS + MOVIE_EXTENSIONS), args.output))
    args.movie = ext in MOVIE_EXTENSIONS
    if not os.path.isfile(args.pvd):
        parser.error("no such file: %s (run `sph run SCENE` first)" % args.pvd)
    return args


def timesteps(scene):
    """The data's time steps as a list (ParaView gives a bare number for a single step)."""
    values = scene.TimeKeeper.TimestepValues
    if values is None:
        return [0.0]
    if isinstance(values, (int, float)):
        return [float(values)]
    return list(values) or [0.0]


def series_ranges(source, steps):
    """The speed range and the bounds over every time step: colours and camera then stay the same
    for the whole animation."""
    lo, hi = float("inf"), float("-inf")
    bounds = [float("inf"), float("-inf")] * 3
    for t in steps:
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


def estimate_radius(source, t):
    """Half the particle spacing, from the bounds and the particle count of one frame (the
    scenes start on a lattice, so the first frame gives the spacing)."""
    source.UpdatePipeline(t)
    info = source.GetDataInformation()
    b = info.GetBounds()
    n = max(info.GetNumberOfPoints(), 1)
    sides = [b[1] - b[0], b[3] - b[2], b[5] - b[4]]
    volume = sides[0] * sides[1] * sides[2]
    if volume > 0.0:
        return 0.5 * (volume / n) ** (1.0 / 3.0)
    return 0.01 * max(max(sides), 1e-6)


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _unit(a):
    n = _dot(a, a) ** 0.5
    return [x / n for x in a]


def fit_camera(bounds, direction, up, view_angle_deg, aspect, zoom, margin=0.9):
    """A perspective camera looking along -direction that frames the eight corners of the
    bounding box as tightly as the view angle and aspect allow (within `margin` of the edges),
    with the box's projection centred. ParaView's ResetCamera fits a bounding sphere instead,
    which leaves a box like a tank small in a wide image. Returns (focal point, position)."""
    back = _unit(direction)
    right = _unit(_cross(up, back))
    upv = _cross(back, right)
    tan_y = math.tan(math.radians(view_angle_deg) / 2.0) * margin
    tan_x = tan_y * aspect
    corners = [[bounds[i], bounds[2 + j], bounds[4 + k]]
               for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    focal = [0.5 * (bounds[2 * i] + bounds[2 * i + 1]) for i in range(3)]
    distance = 1.0
    for _ in range(4):  # fit the distance, re-centre the projection, repeat
        rel = [[c[i] - focal[i] for i in range(3)] for c in corners]
        distance = max(max(_dot(q, back) + abs(_dot(q, right)) / tan_x,
                           _dot(q, back) + abs(_dot(q, upv)) / tan_y) for q in rel)
        distance = max(distance, 1e-9)
        xs = [_dot(q, right) / (distance - _dot(q, back)) for q in rel]
        ys = [_dot(q, upv) / (distance - _dot(q, back)) for q in rel]
        dx = 0.5 * (max(xs) + min(xs)) * distance
        dy = 0.5 * (max(ys) + min(ys)) * distance
        focal = [focal[i] + dx * right[i] + dy * upv[i] for i in range(3)]
    distance /= zoom
    return focal, [focal[i] + distance * back[i] for i in range(3)]


def set_location(representation, *names):
    """WindowLocation's values are spelled 'Upper Left Corner' from ParaView 5.11 on and
    'UpperLeftCorner' before."""
    for name in names:
        try:
            representation.WindowLocation = name
            return
        except ValueError:
            pass


def main(argv):
    args = parse_args(argv)
    out_dir = os.path.dirname(os.path.abspath(args.output))
    os.makedirs(out_dir, exist_ok=True)

    reader = PVDReader(FileName=os.path.abspath(args.pvd))
    speed = Calculator(Input=reader)
    speed.ResultArrayName = "speed"
    speed.Function = "mag(velocity)"

    scene = GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    steps = timesteps(scene)

    view = CreateView("RenderView")
    view.ViewSize = [args.width, args.height]
    # ParaView 5.10+ takes the background from the colour palette unless told otherwise.
    if hasattr(view, "UseColorPaletteForBackground"):
        view.UseColorPaletteForBackground = 0
    view.Background = [1.0, 1.0, 1.0]
    view.OrientationAxesVisibility = 1
    view.OrientationAxesLabelColor = DARK

    display = Show(speed, view)
    display.SetRepresentationType("Point Gaussian")
    display.ShaderPreset = "Sphere"
    display.GaussianRadius = args.radius if args.radius else estimate_radius(speed, steps[0])

    ColorBy(display, ("POINTS", "speed"))
    lut = GetColorTransferFunction("speed")
    lut.ApplyPreset("Viridis (matplotlib)", True)
    lo, hi, all_bounds = series_ranges(speed, steps)
    if args.range:
        lo, hi = args.range
    lut.AutomaticRescaleRangeMode = "Never"
    lut.RescaleTransferFunction(lo, hi)
    display.SetScalarBarVisibility(view, True)
    bar = GetScalarBar(lut, view)
    bar.Title = "speed (m/s)"
    bar.ComponentTitle = ""
    bar.TitleColor = DARK
    bar.LabelColor = DARK
    bar.AutomaticLabelFormat = 0
    bar.LabelFormat = "%-#.1f"
    bar.RangeLabelFormat = "%-#.1f"

    # The simulated time of each frame (t_value is the animation time in PythonAnnotation).
    clock = PythonAnnotation(Input=reader)
    clock.Expression = "'t = %.3f s' % t_value"
    clock_display = Show(clock, view)
    clock_display.Color = DARK
    clock_display.FontSize = 20
    set_location(clock_display, "Upper Left Corner", "UpperLeftCorner")

    # Isometric camera fitted to the bounds over all time steps, kept for the whole animation.
    focal, position = fit_camera(all_bounds, DIRECTION, UP, view.CameraViewAngle,
                                 args.width / float(args.height), args.zoom)
    view.CameraFocalPoint = focal
    view.CameraPosition = position
    view.CameraViewUp = UP
    view.CenterOfRotation = focal

    options = {"ImageResolution": [args.width, args.height]}
    if args.movie:
        options["FrameRate"] = args.fps
    if len(steps) == 1:
        # With a single time step the scene falls back to a 10-frame sequence: save one frame.
        options["FrameWindow"] = [0, 0]
    SaveAnimation(args.output, view, **options)
    if args.movie:
        print("wrote %s (%d frames)" % (args.output, len(steps)))
    else:
        stem, ext = os.path.splitext(args.output)
        print("wrote %s.0000%s ... %s.%04d%s (%d frames)"
              % (stem, ext, stem, len(steps) - 1, ext, len(steps)))


if __name__ == "__main__":
    main(sys.argv[1:])
