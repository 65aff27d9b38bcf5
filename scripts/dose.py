#!/usr/bin/env python3
"""Writes tests/fixtures/dose/ct_dose.dcm: a DICOM RT Dose on its own grid over the head CT
(../shared/data/formats/cranium_ct_dicom), for the tests and benchmarks of dose layers (issue 30).

The grid is the CT's frame of reference and study, axial like the CT, coarser (3.0 mm columns,
2.5 mm rows, 2.75 mm frames: three different spacings, so a swapped axis shows) and off the CT's
voxels by a fraction of a voxel on every axis. The dose is made up, not planned: five coplanar
beams and one vertex beam through a target sphere (super-Gaussian lateral profiles, falling off
with depth), kept inside the body (CT HU > -300, sampled trilinearly), scaled to a 60 Gy maximum;
stored uint16 with DoseGridScaling 0.001 (1 mGy a step). Everything is computed from the CT and
constants here, UIDs included (derived from the CT's), so a rerun writes the same bytes.

Needs numpy and pydicom: scripts/fixtures.sh's virtual environment (target/fixtures-venv) has
them, or any venv with `pip install numpy pydicom`. Prints the grid, the coverage of the head
and the dose box in CT voxel indices (tests/fixtures/dose/README.md records them).

usage: python3 scripts/dose.py [CT_DIR] [OUT_FILE]
"""
import glob
import os
import sys

import numpy as np
import pydicom
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.sequence import Sequence
from pydicom.uid import ExplicitVRLittleEndian, generate_uid

RT_DOSE = "1.2.840.10008.5.1.4.1.1.481.2"
RT_PLAN = "1.2.840.10008.5.1.4.1.1.481.5"

# The dose grid, in the CT's patient coordinates (LPS, mm). x0, y0, z0 are the first voxel's
# centre; chosen as CT voxel index 43.4, 20.7, 8.37 (x, y: 0.957 mm; z: 1.5 mm from z = 0).
COLS, ROWS, FRAMES = 58, 78, 51  # x, y, z
DX, DY, DZ = 3.0, 2.5, 2.75  # column spacing (along x), row spacing (along y), frame spacing
X0, Y0, Z0 = 41.53, 19.81, 12.555
SCALING = 0.001  # Gy per stored step
MAX_GY = 60.0
TARGET = (np.array([105.0, 85.0, 100.0]), 20.0)  # centre (mm), radius (mm)


def read_ct(folder):
    """The CT's slices sorted along z, its HU volume [z, y, x] and its geometry."""
    slices = [pydicom.dcmread(f) for f in sorted(glob.glob(os.path.join(folder, "*.dcm")))]
    slices.sort(key=lambda s: float(s.ImagePositionPatient[2]))
    first = slices[0]
    iop = [float(v) for v in first.ImageOrientationPatient]
    assert iop == [1, 0, 0, 0, 1, 0], f"the script assumes an axial CT, got {iop}"
    assert len({s.FrameOfReferenceUID for s in slices}) == 1
    hu = np.stack(
        [s.pixel_array * float(s.RescaleSlope) + float(s.RescaleIntercept) for s in slices]
    ).astype(np.float32)
    z = np.array([float(s.ImagePositionPatient[2]) for s in slices])
    dz = np.diff(z)
    assert np.allclose(dz, dz[0]), "uneven CT slices"
    geo = {
        "origin": np.array([float(v) for v in first.ImagePositionPatient]),
        # PixelSpacing is [row spacing (along y), column spacing (along x)]
        "spacing": np.array(
            [float(first.PixelSpacing[1]), float(first.PixelSpacing[0]), float(dz[0])]
        ),
        "dims": (int(first.Columns), int(first.Rows), len(slices)),
    }
    return slices, hu, geo


def trilinear(vol, idx):
    """vol [z, y, x] sampled at fractional voxel indices idx [..., 3] (x, y, z); 0 outside."""
    nz, ny, nx = vol.shape
    f = np.floor(idx).astype(np.int64)
    t = idx - f
    out = np.zeros(idx.shape[:-1], np.float64)
    for cx in (0, 1):
        for cy in (0, 1):
            for cz in (0, 1):
                ix, iy, iz = f[..., 0] + cx, f[..., 1] + cy, f[..., 2] + cz
                w = (
                    (t[..., 0] if cx else 1 - t[..., 0])
                    * (t[..., 1] if cy else 1 - t[..., 1])
                    * (t[..., 2] if cz else 1 - t[..., 2])
                )
                ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny) & (iz >= 0) & (iz < nz)
                out[ok] += w[ok] * vol[iz[ok], iy[ok], ix[ok]]
    return out


def dose_on(points, body):
    """A made-up plan's dose (Gy) at points [..., 3] (mm): beams through the target, each a
    super-Gaussian about its axis, falling 3 %/cm with depth past the isocentre, weighted by the
    body fraction (0..1) there; scaled so its maximum is MAX_GY."""
    centre, radius = TARGET
    beams = []
    for gantry in (0, 72, 144, 216, 288):  # coplanar, axial
        a = np.radians(gantry)
        beams.append(np.array([np.sin(a), -np.cos(a), 0.0]))
    beams.append(np.array([0.0, 0.3, -1.0]))  # a vertex beam from above, tilted
    rel = points - centre
    total = np.zeros(points.shape[:-1])
    for b in beams:
        b = b / np.linalg.norm(b)
        along = rel @ b  # depth past the isocentre (negative: before it)
        lateral = np.linalg.norm(rel - along[..., None] * b, axis=-1)
        profile = np.exp(-((lateral / (radius + 4.0)) ** 8))  # flat field, ~4 mm penumbra
        tail = 0.04 * np.exp(-lateral / 30.0)  # scatter outside the field
        total += (profile + tail) * np.exp(-0.003 * along)
    # a steeper boost on the target itself (a simultaneous integrated boost)
    total += 1.5 * np.exp(-((np.linalg.norm(rel, axis=-1) / radius) ** 6))
    total *= body
    return total * (MAX_GY / total.max())


def main():
    ct_dir = sys.argv[1] if len(sys.argv) > 1 else "../shared/data/formats/cranium_ct_dicom"
    out = sys.argv[2] if len(sys.argv) > 2 else "tests/fixtures/dose/ct_dose.dcm"
    slices, hu, geo = read_ct(ct_dir)
    ct = slices[0]
    o, sp = geo["origin"], geo["spacing"]

    # dose voxel centres, [z, y, x, 3] in mm
    xs = X0 + DX * np.arange(COLS)
    ys = Y0 + DY * np.arange(ROWS)
    zs = Z0 + DZ * np.arange(FRAMES)
    zz, yy, xx = np.meshgrid(zs, ys, xs, indexing="ij")
    pts = np.stack([xx, yy, zz], axis=-1)
    body = trilinear((hu > -300).astype(np.float32), (pts - o) / sp)
    dose = dose_on(pts, body)
    stored = np.round(dose / SCALING).astype(np.uint16)
    assert stored.max() < 65535

    uid = lambda what: generate_uid(entropy_srcs=[ct.StudyInstanceUID, "mspp dose fixture", what])
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = RT_DOSE
    meta.MediaStorageSOPInstanceUID = uid("instance")
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    meta.ImplementationClassUID = generate_uid(entropy_srcs=["mspp dose fixture writer"])
    ds = Dataset()
    ds.file_meta = meta
    ds.SpecificCharacterSet = "ISO_IR 100"
    ds.SOPClassUID = RT_DOSE
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    # Patient and General Study: the CT's
    ds.PatientName = ct.get("PatientName", "")
    ds.PatientID = ct.get("PatientID", "")
    ds.PatientBirthDate = ct.get("PatientBirthDate", "")
    ds.PatientSex = ct.get("PatientSex", "")
    ds.StudyInstanceUID = ct.StudyInstanceUID
    ds.StudyDate = ct.get("StudyDate", "")
    ds.StudyTime = ct.get("StudyTime", "")
    ds.ReferringPhysicianName = ct.get("ReferringPhysicianName", "")
    ds.StudyID = ct.get("StudyID", "")
    ds.AccessionNumber = ct.get("AccessionNumber", "")
    # RT Series, General Equipment, Frame of Reference
    ds.Modality = "RTDOSE"
    ds.SeriesInstanceUID = uid("series")
    ds.SeriesNumber = 900
    ds.SeriesDescription = "Test dose (made up) over the head CT"
    ds.OperatorsName = ""
    ds.Manufacturer = "mspp scripts/dose.py"
    ds.FrameOfReferenceUID = ct.FrameOfReferenceUID
    ds.PositionReferenceIndicator = ""
    # General Image, Image Plane
    ds.InstanceNumber = 1
    ds.ContentDate = ct.get("StudyDate", "")
    ds.ContentTime = ""
    ds.ImagePositionPatient = [f"{X0:g}", f"{Y0:g}", f"{Z0:g}"]
    ds.ImageOrientationPatient = [str(v) for v in ct.ImageOrientationPatient]
    ds.PixelSpacing = [f"{DY:g}", f"{DX:g}"]  # row spacing, column spacing
    ds.SliceThickness = f"{DZ:g}"
    # Image Pixel, Multi-frame, RT Dose
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.Rows, ds.Columns = ROWS, COLS
    ds.BitsAllocated, ds.BitsStored, ds.HighBit = 16, 16, 15
    ds.PixelRepresentation = 0
    ds.NumberOfFrames = FRAMES
    ds.FrameIncrementPointer = 0x3004000C  # GridFrameOffsetVector
    ds.DoseUnits = "GY"
    ds.DoseType = "PHYSICAL"
    ds.DoseSummationType = "PLAN"
    ds.DoseComment = "synthetic test dose, not from a treatment plan"
    ds.GridFrameOffsetVector = [f"{DZ * k:g}" for k in range(FRAMES)]
    ds.DoseGridScaling = f"{SCALING:g}"
    ds.TissueHeterogeneityCorrection = "IMAGE"
    plan = Dataset()
    plan.ReferencedSOPClassUID = RT_PLAN
    plan.ReferencedSOPInstanceUID = uid("plan")  # no such plan is written: a made-up dose
    ds.ReferencedRTPlanSequence = Sequence([plan])
    ds.PixelData = stored.tobytes()  # frames along z, rows along y, columns along x
    os.makedirs(os.path.dirname(out) or ".", exist_ok=True)
    ds.save_as(out, enforce_file_format=True)

    # What it covers, in the CT's voxel indices (x, y, z; centres at integers)
    first = (np.array([X0, Y0, Z0]) - o) / sp
    last = (np.array([xs[-1], ys[-1], zs[-1]]) - o) / sp
    half = np.array([DX, DY, DZ]) / 2 / sp
    head = hu > -300
    kz, ky, kx = np.indices(head.shape)
    ctpos = np.stack([kx, ky, kz], axis=-1)  # CT voxel indices
    inside = np.all((ctpos >= first) & (ctpos <= last), axis=-1)
    inside_edges = np.all((ctpos >= first - half) & (ctpos <= last + half), axis=-1)
    ct_box = np.prod(np.array(geo["dims"]) * sp)
    print(f"wrote {out}: {os.path.getsize(out)} bytes")
    print(f"grid {COLS} x {ROWS} x {FRAMES} (x, y, z), spacing {DX} x {DY} x {DZ} mm, "
          f"first centre ({X0}, {Y0}, {Z0}) mm, last ({xs[-1]:g}, {ys[-1]:g}, {zs[-1]:g}) mm")
    print(f"dose: max {stored.max() * SCALING:.3f} Gy, mean {dose.mean():.2f} Gy, "
          f"> 1 Gy in {(dose > 1).mean():.1%} of the grid, > 57 Gy (95 %) in {(dose > 57).mean():.2%}")
    fmt = lambda a, b: "x".join(f"[{a[i]:.3f},{b[i]:.3f}]" for i in range(3))
    print("box in CT voxel indices (x, y, z), dose voxel centres:", fmt(first, last))
    print("box in CT voxel indices (x, y, z), dose voxel edges:  ", fmt(first - half, last + half))
    print(f"CT voxels with HU > -300: {head.sum()}; inside the centres' box {inside[head].sum()} "
          f"= {inside[head].mean():.1%}; inside the edges' box {inside_edges[head].mean():.1%}")
    box = np.prod(last - first) * np.prod(sp)
    box_edges = np.prod(last - first + 2 * half) * np.prod(sp)
    print(f"dose box volume: centres {box / ct_box:.1%}, edges {box_edges / ct_box:.1%} of the CT's box "
          f"({geo['dims'][0]} x {geo['dims'][1]} x {geo['dims'][2]} voxels x {sp[0]} x {sp[1]} x {sp[2]} mm)")


if __name__ == "__main__":
    main()
