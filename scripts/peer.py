"""The peer a ParaView or Slicer user would run: VTK's volume ray casters on the shared head CT,
framed and lit like `mspp bench` frames it (scene model: box longest side 1, camera and light by
azimuth and elevation), timed over several frames, pictures written beside each other.

Run by scripts/peer.sh, which installs VTK from PyPI into a virtual environment.
    python peer.py CT.raw OUT_DIR [--size 800x600] [--frames 5]
"""

import argparse
import json
import math
import os
import statistics
import sys
import time

import numpy as np
import vtk
from vtk.util import numpy_support

# The scene of docs/results.md's CT rows (and README's example): mspp's defaults otherwise.
CAMERA = (180.0, 70.0, 2.6)  # azimuth, elevation (degrees), distance (box longest side = 1)
LIGHT = (220.0, 40.0)
FOV = 30.0
AMBIENT = 0.2
SPACING = (0.957, 0.957, 1.5)
DIMS = (256, 256, 108)
# mspp's `ct-bone` preset over the data's range 0..4010: (v, r, g, b, alpha per 1/256 of the box).
CT_BONE = [
    (0.0, 0.0, 0.0, 0.0, 0.0),
    (0.31, 0.9, 0.8, 0.7, 0.0),
    (0.37, 1.0, 0.93, 0.82, 0.12),
    (0.6, 1.0, 1.0, 0.95, 0.35),
    (1.0, 1.0, 1.0, 1.0, 0.5),
]


def orbit(az, el):
    """The scene model's orbit direction: az = 0, el = 0 is +Z, +Y up."""
    az, el = math.radians(az), math.radians(el)
    return (math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az))


def volume_data(path):
    raw = np.fromfile(path, dtype="<u2")
    if raw.size != DIMS[0] * DIMS[1] * DIMS[2]:
        sys.exit(f"error: {path} is not the {DIMS} uint16 CT")
    img = vtk.vtkImageData()
    img.SetDimensions(*DIMS)
    img.SetSpacing(*SPACING)
    # Centred on the origin, as the scene model's box is.
    img.SetOrigin(*[-(d - 1) * s / 2 for d, s in zip(DIMS, SPACING)])
    arr = numpy_support.numpy_to_vtk(raw.astype(np.float32), deep=True)
    img.GetPointData().SetScalars(arr)
    return img, float(raw.min()), float(raw.max())


def volume_property(lo, hi, longest, shade):
    colour = vtk.vtkColorTransferFunction()
    opacity = vtk.vtkPiecewiseFunction()
    for v, r, g, b, a in CT_BONE:
        x = lo + v * (hi - lo)
        colour.AddRGBPoint(x, r, g, b)
        opacity.AddPoint(x, a)
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(colour)
    prop.SetScalarOpacity(opacity)
    # The TF's alpha is the opacity of a slab 1/256 of the box's longest side thick.
    prop.SetScalarOpacityUnitDistance(longest / 256.0)
    prop.SetInterpolationTypeToLinear()
    if shade:
        prop.ShadeOn()
        prop.SetAmbient(AMBIENT)
        prop.SetDiffuse(1.0 - AMBIENT)
        prop.SetSpecular(0.0)
    return prop


def render(data, lo, hi, mapper_kind, shade, shadows, size, frames, out_png):
    longest = max(d * s for d, s in zip(DIMS, SPACING))
    if mapper_kind == "cpu":
        mapper = vtk.vtkFixedPointVolumeRayCastMapper()
    else:
        mapper = vtk.vtkGPUVolumeRayCastMapper()
        if shadows:
            # VTK 9's volumetric shadows: light scattered through the volume toward each sample.
            mapper.SetVolumetricScatteringBlending(2.0)
            mapper.SetGlobalIlluminationReach(1.0)
    mapper.SetInputData(data)
    # VTK's default step (1 world unit, here about a voxel: finer than 256 slices, which step
    # about 1.5 mm along this view), fixed so frames are comparable.
    mapper.SetAutoAdjustSampleDistances(False)
    mapper.SetSampleDistance(1.0)
    vol = vtk.vtkVolume()
    vol.SetMapper(mapper)
    vol.SetProperty(volume_property(lo, hi, longest, shade or shadows))

    ren = vtk.vtkRenderer()
    ren.SetBackground(0, 0, 0)
    ren.AddVolume(vol)
    ren.AutomaticLightCreationOff()
    light = vtk.vtkLight()
    light.SetLightTypeToSceneLight()
    light.SetPositional(False)
    light.SetPosition(*[c * 10 * longest for c in orbit(*LIGHT)])
    light.SetFocalPoint(0, 0, 0)
    ren.AddLight(light)
    cam = ren.GetActiveCamera()
    eye = [c * CAMERA[2] * longest for c in orbit(CAMERA[0], CAMERA[1])]
    cam.SetPosition(*eye)
    cam.SetFocalPoint(0, 0, 0)
    # The scene model's up: right = forward x Y, up = right x forward.
    f = np.array([-e for e in eye]) / np.linalg.norm(eye)
    right = np.cross(f, [0, 1, 0])
    right /= np.linalg.norm(right)
    cam.SetViewUp(*np.cross(right, f))
    cam.SetViewAngle(FOV)
    ren.ResetCameraClippingRange()

    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetSize(*size)
    win.AddRenderer(ren)
    win.Render()  # first frame: set-up, shader compiles, upload
    times = []
    for k in range(frames):
        # Move nothing, but make the mapper draw again.
        vol.Modified()
        t = time.perf_counter()
        win.Render()
        times.append((time.perf_counter() - t) * 1e3)
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(win)
    grab.ReadFrontBufferOff()
    grab.Update()
    w = vtk.vtkPNGWriter()
    w.SetFileName(out_png)
    w.SetInputConnection(grab.GetOutputPort())
    w.Write()
    return statistics.median(times), win.ReportCapabilities().splitlines()[0:3]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("ct")
    ap.add_argument("out")
    ap.add_argument("--size", default="800x600")
    ap.add_argument("--frames", type=int, default=5)
    a = ap.parse_args()
    size = tuple(int(x) for x in a.size.split("x"))
    os.makedirs(a.out, exist_ok=True)
    data, lo, hi = volume_data(a.ct)
    rows = []
    for name, kind, shade, shadows in [
        ("vtk-cpu-unshaded", "cpu", False, False),
        ("vtk-cpu-shaded", "cpu", True, False),
        ("vtk-gpu-shaded", "gpu", True, False),
        ("vtk-gpu-shadows", "gpu", True, True),
    ]:
        png = os.path.join(a.out, f"{name}.png")
        ms, caps = render(data, lo, hi, kind, shade, shadows, size, a.frames, png)
        rows.append({"renderer": name, "median_ms": round(ms, 1), "png": png})
        print(f"{name}: {ms:.1f} ms", flush=True)
    with open(os.path.join(a.out, "peer.json"), "w") as f:
        json.dump({"vtk": vtk.vtkVersion.GetVTKVersion(), "opengl": caps, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
