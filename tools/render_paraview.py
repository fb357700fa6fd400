"""Picture of a run's last snapshot, drawn by ParaView itself (pvbatch under xvfb-run).

ParaView is what users open the export with, so this both renders pictures for
the documentation and checks that ParaView reads the series. The tool exports
the run to VTU + PVD first when ``RUN_DIR/export/snapshots.pvd`` is missing or
older than the newest snapshot, writes a pvbatch script that loads the ``.pvd``,
shows the last time step -- fluid particles coloured by FIELD (vectors by
magnitude) with a colour bar naming the field and its unit, wall particles grey
(in 3-D the walls between camera and fluid are cut away) -- and saves a PNG.
Colours span the 0.5 to 99.5 percentiles of the fluid's values unless
``--range`` or ``--full-range`` is given. It prints the ParaView version used.

    python tools/render_paraview.py /tmp/main2 --field p --out docs/images/dam_break_2d.png

Needs ``pvbatch`` and ``xvfb-run``: Debian's ``apt-get install -y paraview xvfb``
(ParaView 5.11 on Debian 12). ``--keep-script`` keeps the generated script, to
adjust and rerun by hand with ``xvfb-run -a pvbatch SCRIPT``.
"""
from __future__ import annotations

import argparse
import json
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sphmpi.fields import FIELDS
from sphmpi.io.export import DEFAULT_DIR, PVD_NAME, ExportError, export_run, find_snapshots
from sphmpi.io.snapshot import read_snapshot

EXIT_INVALID = 2  # bad command line or run folder
EXIT_PARAVIEW = 1  # pvbatch missing or failed

# Runs inside ParaView's Python (no sphmpi there): every setting comes in as JSON.
SCRIPT = r'''
import json
import paraview
from paraview.simple import *

P = json.loads(r"""__PARAMS__""")
print("PARAVIEW_VERSION", getattr(paraview, "__version__", None)
      or servermanager.vtkSMProxyManager.GetParaViewSourceVersion().split()[-1])

reader = PVDReader(FileName=P["pvd"])
reader.UpdatePipelineInformation()
times = reader.TimestepValues
last = (times[-1] if len(times) else 0.0) if hasattr(times, "__len__") else times

view = CreateView("RenderView")
view.ViewSize = P["size"]
view.ViewTime = last
view.OrientationAxesVisibility = 0
if hasattr(view, "UseColorPaletteForBackground"):
    view.UseColorPaletteForBackground = 0
view.Background = [1.0, 1.0, 1.0]


def particles(lower, upper, cutaway=False):
    """Particles whose point field 'set' lies in [lower, upper], drawn as discs or balls."""
    part = Threshold(Input=reader, Scalars=["POINTS", "set"])
    if hasattr(part, "LowerThreshold"):  # ParaView >= 5.10
        part.LowerThreshold, part.UpperThreshold = lower, upper
    else:
        part.ThresholdRange = [lower, upper]
    if cutaway:  # 3-D: drop the walls between the camera and the fluid
        part = Clip(Input=part, ClipType="Plane")
        part.ClipType.Origin = P["focus"]
        part.ClipType.Normal = P["cut_normal"]
        part.Invert = 1  # keep the far side
    shown = Show(part, view)
    shown.SetRepresentationType("Point Gaussian")
    shown.GaussianRadius = P["radius"]
    shown.ShaderPreset = "Sphere" if P["dim"] == 3 else "Plain circle"
    return shown


walls = particles(0.5, 1.0e9, cutaway=P["dim"] == 3)
walls.ColorArrayName = ["POINTS", ""]
walls.AmbientColor = walls.DiffuseColor = [0.62, 0.62, 0.62]

fluid = particles(-0.5, 0.5)
field = P["field"]
ColorBy(fluid, ("POINTS", field, "Magnitude") if P["vector"] else ("POINTS", field))
lut = GetColorTransferFunction(field)
lut.ApplyPreset(P["preset"], True)
if P["range"]:
    lut.RescaleTransferFunction(*P["range"])
else:
    fluid.RescaleTransferFunctionToDataRange(False, True)
fluid.SetScalarBarVisibility(view, True)
bar = GetScalarBar(lut, view)
bar.Title = P["title"]
bar.ComponentTitle = "magnitude" if P["vector"] else ""
bar.TitleColor = bar.LabelColor = [0.0, 0.0, 0.0]
bar.TitleFontSize, bar.LabelFontSize = 22, 18
bar.ScalarBarLength = 0.45
bar.WindowLocation = "Any Location"
bar.Position = [0.88, 0.3]

label = Text(Text="%s   t = %.3f s" % (P["name"], last))
shown = Show(label, view)
shown.Color = [0.0, 0.0, 0.0]
shown.FontSize = 22
shown.WindowLocation = "Upper Left Corner"

view.CameraFocalPoint = P["camera_focus"]
view.CameraPosition = [f + d for f, d in zip(P["camera_focus"], P["direction"])]
view.CameraViewUp = P["up"]
if P["dim"] < 3:  # the data fills the picture left of the colour bar
    view.InteractionMode = "2D"
    view.CameraParallelProjection = 1
    view.CameraParallelScale = P["parallel_scale"]
else:
    view.ResetCamera(False)
    GetActiveCamera().Zoom(0.92)
SaveScreenshot(P["png"], view, ImageResolution=P["size"], TransparentBackground=0)
print("WROTE", P["png"])
'''


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path, help="run output folder (holding snapshots/)")
    parser.add_argument("--field", default="p", help="field to colour the fluid by (default p)")
    parser.add_argument("--out", type=Path, help="PNG to write (default RUN_DIR/export/FIELD.png)")
    parser.add_argument("--width", type=int, default=1600, help="image width in pixels")
    parser.add_argument("--range", type=float, nargs=2, metavar=("LO", "HI"),
                        help="colour range (default: 0.5 to 99.5 percentile of the fluid)")
    parser.add_argument("--full-range", action="store_true",
                        help="colour range = the fluid's full data range")
    parser.add_argument("--preset", default="Turbo",
                        help="ParaView colour map preset (default Turbo)")
    parser.add_argument("--keep-script", type=Path, help="also write the pvbatch script here")
    parser.add_argument("--pvbatch", default="pvbatch", help="pvbatch command (default pvbatch)")
    parser.add_argument("--no-xvfb", action="store_true",
                        help="run pvbatch directly (a display is available)")
    return parser.parse_args(argv)


def ensure_export(run_dir):
    """(the run's .pvd, its last snapshot); exports again if the .pvd is missing or
    older than the newest snapshot."""
    snapshots = find_snapshots(run_dir)
    pvd = run_dir / DEFAULT_DIR / PVD_NAME
    if not pvd.is_file() or pvd.stat().st_mtime < max(p.stat().st_mtime for p in snapshots):
        export_run(run_dir, fmt="vtu")
    return pvd, snapshots[-1]


def scene_view(snapshot, field, width, percentiles=(0.5, 99.5)):
    """Rendering parameters that depend on the data: extents, camera, disc size, title."""
    snap = read_snapshot(snapshot)
    fluid = snap.sets.get("fluid") or next(iter(snap.sets.values()))
    if field not in fluid:
        known = ", ".join(sorted(f for f in fluid if f != "x"))
        raise ExportError(f"field '{field}' is not in {snapshot} (fields: {known})")
    points = np.concatenate([s["x"] for s in snap.sets.values()])
    dim = points.shape[1]
    lower, upper = np.zeros(3), np.zeros(3)
    lower[:dim], upper[:dim] = points.min(axis=0), points.max(axis=0)
    scene = snap.meta.get("scene") or {}
    dx = scene.get("dx") or float(np.max(upper - lower)) / len(points) ** (1 / dim)
    gravity = np.zeros(3)
    g = (((scene.get("physics") or {}).get("body_force") or {}).get("gravity") or {}).get("g")
    if g:
        gravity[:len(g)] = g
    up, focus, cut = np.zeros(3), (lower + upper) / 2, np.zeros(3)
    camera_focus, scale = focus.copy(), 0.0
    if dim < 3:
        up[1] = 1.0
        direction = np.array([0.0, 0.0, 1.0])
        # Fractions of the picture: margin around the data, band for the colour bar.
        margin, bar = 0.06, 0.17
        extent = np.maximum(upper - lower, 2 * float(dx))
        scale = 0.5 * extent[1] * (1 + 2 * margin)  # half the visible height
        height = int(np.clip(2 * scale * width * (1 - bar) / (extent[0] * (1 + margin)),
                             0.3 * width, 2 * width))
        scale = max(scale, extent[0] * (1 + margin) * height / (2 * width * (1 - bar)))
        camera_focus[0] += 0.5 * bar * 2 * scale * width / height
        scale *= 1.05  # and a band at the top for the title
        camera_focus[1] += 0.04 * scale
        camera_focus[2] = 0.0
    else:
        up_axis = int(np.argmax(np.abs(gravity))) if gravity.any() else 2
        up[up_axis] = -np.sign(gravity[up_axis]) if gravity.any() else 1.0
        others = sorted((a for a in range(3) if a != up_axis), key=lambda a: upper[a] - lower[a])
        front, long_ = others
        direction = 1.0 * np.eye(3)[front] + 0.45 * up + 0.35 * np.eye(3)[long_]
        cut[front] = 1.0
        height = int(width * 0.6)
    meta = FIELDS.get(field)
    values = fluid[field]
    shown = np.linalg.norm(values, axis=1) if values.ndim == 2 else values
    finite = shown[np.isfinite(shown)]
    # Percentiles, so that a few splashing particles do not wash out the rest.
    lo, hi = np.percentile(finite, percentiles) if percentiles and finite.size else (0.0, 0.0)
    return {
        "dim": dim, "radius": 0.5 * float(dx), "size": [width, height],
        "focus": focus.tolist(), "camera_focus": camera_focus.tolist(),
        "direction": direction.tolist(), "up": up.tolist(), "parallel_scale": float(scale),
        "cut_normal": cut.tolist(), "vector": values.ndim == 2 and values.shape[1] > 1,
        "range": [float(lo), float(hi)] if hi > lo else None,
        "title": f"{field} [{meta.unit}]" if meta and meta.unit != "1" else field,
        "name": scene.get("name", snapshot.parent.parent.name),
    }


def main(argv=None):
    args = parse_args(argv)
    out = (args.out or args.run_dir / DEFAULT_DIR / f"{args.field}.png").resolve()
    try:
        pvd, last = ensure_export(args.run_dir)
        params = scene_view(last, args.field, args.width,
                            None if args.full_range else (0.5, 99.5))
        if args.range:
            params["range"] = args.range
    except (ExportError, ValueError) as error:
        print(f"render_paraview: {error}", file=sys.stderr)
        return EXIT_INVALID
    # A random first display number: back-to-back `xvfb-run -a` runs that all start
    # at :99 can race for it while the previous Xvfb is still shutting down.
    xvfb = ["xvfb-run", "-a", "-n", str(random.randint(100, 9999))]
    command = [args.pvbatch] if args.no_xvfb else [*xvfb, args.pvbatch]
    missing = [c for c in command[:1] + [args.pvbatch] if shutil.which(c) is None]
    if missing:
        print(f"render_paraview: {' and '.join(sorted(set(missing)))} not found; install "
              "with `apt-get install -y paraview xvfb`", file=sys.stderr)
        return EXIT_PARAVIEW
    params.update(pvd=str(pvd.resolve()), png=str(out), field=args.field, preset=args.preset)
    out.parent.mkdir(parents=True, exist_ok=True)
    script_text = SCRIPT.replace("__PARAMS__", json.dumps(params))
    if args.keep_script:
        args.keep_script.write_text(script_text)
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "render.py"
        script.write_text(script_text)
        out.unlink(missing_ok=True)
        start = time.perf_counter()
        done = subprocess.run([*command, str(script)], capture_output=True, text=True,
                              timeout=600)
        if done.returncode < 0 or done.returncode > 128:
            # Seen once in ~40 runs: the X window of a fresh Xvfb could not be created.
            print(f"render_paraview: pvbatch died (exit {done.returncode}); retrying once",
                  file=sys.stderr)
            time.sleep(1.0)
            done = subprocess.run([*command, str(script)], capture_output=True, text=True,
                                  timeout=600)
        seconds = time.perf_counter() - start
    version = next((line.split()[1] for line in done.stdout.splitlines()
                    if line.startswith("PARAVIEW_VERSION")), "unknown")
    if done.returncode != 0 or not out.is_file():
        print(f"render_paraview: pvbatch failed (exit {done.returncode}); its output:\n"
              f"{done.stdout[-3000:]}{done.stderr[-3000:]}", file=sys.stderr)
        return EXIT_PARAVIEW
    print(f"ParaView {version} ({shutil.which(args.pvbatch)}): wrote {out} "
          f"from {pvd} in {seconds:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
