"""Writes tests/fixtures/formats: small volumes in every format and variant the shared set lacks,
each written by the format's own tools (pynrrd, SimpleITK, nibabel, tifffile, pydicom with its
encoders, imagecodecs), and a manifest (manifest.json) with each file's expected physical values
(a float64 .f64 file, x fastest) and header facts. The tests read the manifest; this script is
only rerun to change the set (scripts/fixtures.sh sets up its tools).

Every written file is read back with a second tool where one exists (pydicom's decoders, nibabel,
SimpleITK), so the expected values are what the format's own readers say, not what we meant.

`fixtures.py OUT --new` writes only the fixtures added since the set was last written (those of
new_dicom_files, which need only pydicom and numpy) and merges them into OUT's manifest: every
other file keeps its committed bytes (a full run writes new UIDs into every DICOM file)."""

import json
import os
import shutil
import sys

import numpy as np
import pydicom
from pydicom.dataset import Dataset, FileMetaDataset
from pydicom.encaps import encapsulate
from pydicom.uid import (
    DeflatedExplicitVRLittleEndian,
    ExplicitVRBigEndian,
    ExplicitVRLittleEndian,
    ImplicitVRLittleEndian,
    JPEG2000Lossless,
    JPEG2000,
    JPEGBaseline8Bit,
    JPEGLosslessSV1,
    JPEGLSLossless,
    JPEGLSNearLossless,
    RLELossless,
    generate_uid,
)

OUT = sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("--") else "tests/fixtures/formats"
NX, NY, NZ = 11, 9, 7  # odd and unequal, so a swapped axis cannot pass
manifest = []


def base():
    """A smooth ramp with a bright blob, indexed [x, y, z]: 0..1."""
    x, y, z = np.meshgrid(np.arange(NX), np.arange(NY), np.arange(NZ), indexing="ij")
    ramp = (x + 2 * y + 3 * z) / (NX - 1 + 2 * (NY - 1) + 3 * (NZ - 1))
    blob = np.exp(-((x - 7) ** 2 + (y - 3) ** 2 + (z - 4) ** 2) / 6.0)
    return 0.6 * ramp + 0.4 * blob


def stored(dtype, lo, hi):
    v = base()
    out = lo + v * (hi - lo)
    if np.issubdtype(np.dtype(dtype), np.integer):
        out = np.round(out)
    return out.astype(dtype)


def record(name, path, physical, dims=(NX, NY, NZ), tolerance=0.0, **facts):
    """physical: array [x, y, z] of the values a reader must give (after rescale)."""
    expect = name + ".f64"
    np.asarray(physical, dtype="<f8").transpose(2, 1, 0).tofile(os.path.join(OUT, expect))
    entry = dict(name=name, path=path, expect=expect, dims=list(dims), tolerance=tolerance)
    entry.update(facts)
    manifest.append(entry)


def refuse(name, path, error):
    manifest.append(dict(name=name, path=path, error=error))


# ---------------------------------------------------------------- NRRD (pynrrd)
def nrrd_files():
    a = stored("<i2", -1000, 2000)
    hdr = {"encoding": "gzip", "endian": "big", "space": "left-posterior-superior",
           "space directions": np.diag([0.5, 0.75, 2.0]), "space origin": [10.0, -5.0, 3.0]}
    nrrd.write(f"{OUT}/nrrd_i16_big_gzip.nrrd", a.astype(">i2"), hdr)
    back, _ = nrrd.read(f"{OUT}/nrrd_i16_big_gzip.nrrd")
    assert (back == a).all()
    record("nrrd_i16_big_gzip", "nrrd_i16_big_gzip.nrrd", a, spacing=[0.5, 0.75, 2.0],
           stored="int16", compression="gzip", origin=[10.0, -5.0, 3.0])

    f = stored("<f8", -2.5, 7.25)
    nrrd.write(f"{OUT}/nrrd_f64_ascii.nrrd", f, {"encoding": "ascii", "spacings": [1.5, 1, 1]})
    record("nrrd_f64_ascii", "nrrd_f64_ascii.nrrd", nrrd.read(f"{OUT}/nrrd_f64_ascii.nrrd")[0],
           spacing=[1.5, 1, 1], stored="float64", compression="ascii", tolerance=1e-9)

    u = stored("<u4", 0, 4_000_000_000)
    nrrd.write(f"{OUT}/nrrd_u32_bzip2.nrrd", u, {"encoding": "bzip2"})
    record("nrrd_u32_bzip2", "nrrd_u32_bzip2.nrrd", u, stored="uint32", compression="bzip2")

    s8 = stored("i1", -120, 125)
    # pynrrd writes no hex: written here as teem does (two digits a byte, lines of 32).
    hx = s8.transpose(2, 1, 0).tobytes().hex()
    with open(f"{OUT}/nrrd_i8_hex.nrrd", "w") as fh:
        fh.write("NRRD0004\ntype: signed char\ndimension: 3\nsizes: 11 9 7\nencoding: hex\n\n")
        fh.write("\n".join(hx[i:i + 64] for i in range(0, len(hx), 64)) + "\n")
    record("nrrd_i8_hex", "nrrd_i8_hex.nrrd", s8, stored="int8", compression="hex")

    # A vector volume (3 components first, a non-spatial axis) with a size-1 axis: the loader
    # keeps the first component of the three spatial axes.
    vec = np.stack([stored("<u2", 0, 60000), stored("<u2", 5, 9), stored("<u2", 7, 8)])
    vec = vec[:, :, :, None, :]  # [c, x, y, 1, z]
    nrrd.write(f"{OUT}/nrrd_vector.nrrd", vec,
               {"kinds": ["vector", "domain", "domain", "domain", "domain"], "encoding": "raw"})
    record("nrrd_vector", "nrrd_vector.nrrd", vec[0, :, :, 0, :], stored="uint16",
           note="first sample")

    # A detached header whose data file has a 100-byte preamble (byte skip -1) after 2 text
    # lines skipped with line skip... pynrrd writes neither, so the header is written here.
    f32 = stored("<f4", -1, 1)
    body = f32.transpose(2, 1, 0).astype("<f4").tobytes()
    with open(f"{OUT}/nrrd_skip.raw", "wb") as fh:
        fh.write(b"x" * 100 + body)
    with open(f"{OUT}/nrrd_skip.nhdr", "w") as fh:
        fh.write("NRRD0004\ntype: float\ndimension: 3\nsizes: 11 9 7\nspacings: 2 2 2\n"
                 "encoding: raw\nendian: little\nbyte skip: -1\ndata file: nrrd_skip.raw\n")
    record("nrrd_skip", "nrrd_skip.nhdr", f32, spacing=[2, 2, 2], stored="float32")
    with open(f"{OUT}/nrrd_lines.raw", "wb") as fh:
        fh.write(b"first junk line\nsecond\n" + b"\x00" * 8 + body)
    with open(f"{OUT}/nrrd_lines.nhdr", "w") as fh:
        fh.write("NRRD0005\ntype: float\ndimension: 3\nsizes: 11 9 7\nencoding: raw\n"
                 "endian: little\nline skip: 2\nbyte skip: 8\ndatafile: nrrd_lines.raw\n")
    record("nrrd_lines", "nrrd_lines.nhdr", f32, stored="float32")

    # One file a slice, named by a pattern (`data file: FORMAT MIN MAX STEP`), counting down.
    u16 = stored("<u2", 100, 60000)
    os.makedirs(f"{OUT}/nrrd_slices", exist_ok=True)
    for k in range(NZ):
        u16[:, :, k].T.astype(">u2").tofile(f"{OUT}/nrrd_slices/s{(NZ - 1 - k) * 2:03d}.raw")
    with open(f"{OUT}/nrrd_slices/pattern.nhdr", "w") as fh:
        fh.write(f"NRRD0004\ntype: ushort\ndimension: 3\nsizes: 11 9 7\nencoding: raw\n"
                 f"endian: big\ndata file: s%03d.raw {(NZ - 1) * 2} 0 -2 2\n")
    record("nrrd_pattern", "nrrd_slices/pattern.nhdr", u16, stored="uint16")


# ---------------------------------------------------------------- MetaImage (SimpleITK)
def sitk_image(a, spacing):
    im = sitk.GetImageFromArray(np.ascontiguousarray(a.transpose(2, 1, 0)))  # [z, y, x]
    im.SetSpacing(spacing)
    return im


def metaimage_files():
    a = stored("<i2", -1024, 3071)
    sitk.WriteImage(sitk_image(a, (0.9, 0.8, 1.25)), f"{OUT}/mha_i16_zlib.mha", True)
    back = sitk.GetArrayFromImage(sitk.ReadImage(f"{OUT}/mha_i16_zlib.mha")).transpose(2, 1, 0)
    assert (back == a).all()
    record("mha_i16_zlib", "mha_i16_zlib.mha", a, spacing=[0.9, 0.8, 1.25], stored="int16",
           compression="zlib")

    f = stored("<f4", -3, 3)
    sitk.WriteImage(sitk_image(f, (1, 1, 3)), f"{OUT}/mhd_f32.mhd")
    record("mhd_f32", "mhd_f32.mhd", f, spacing=[1, 1, 3], stored="float32")

    # Big-endian data behind a 64-byte preamble found with HeaderSize = -1 (written here: ITK
    # writes neither, but reads both).
    u = stored("<u2", 0, 65535)
    with open(f"{OUT}/mhd_u16_msb.data", "wb") as fh:
        fh.write(b"\x07" * 64 + u.transpose(2, 1, 0).astype(">u2").tobytes())
    with open(f"{OUT}/mhd_u16_msb.mhd", "w") as fh:
        fh.write("ObjectType = Image\nNDims = 3\nBinaryData = True\n"
                 "BinaryDataByteOrderMSB = True\nCompressedData = False\n"
                 "ElementSpacing = 1 2 3\nDimSize = 11 9 7\nHeaderSize = -1\n"
                 "ElementType = MET_USHORT\nElementDataFile = mhd_u16_msb.data\n")
    back = sitk.GetArrayFromImage(sitk.ReadImage(f"{OUT}/mhd_u16_msb.mhd")).transpose(2, 1, 0)
    assert (back == u).all()
    record("mhd_u16_msb", "mhd_u16_msb.mhd", u, spacing=[1, 2, 3], stored="uint16")

    # One file a slice, listed (ElementDataFile = LIST), as ITK reads them.
    i16 = stored("<i2", -500, 500)
    os.makedirs(f"{OUT}/mhd_list", exist_ok=True)
    names = [f"slice_{k}.raw" for k in range(NZ)]
    for k, n in enumerate(names):
        i16[:, :, k].T.astype("<i2").tofile(f"{OUT}/mhd_list/{n}")
    with open(f"{OUT}/mhd_list/list.mhd", "w") as fh:
        fh.write("ObjectType = Image\nNDims = 3\nBinaryData = True\n"
                 "BinaryDataByteOrderMSB = False\nElementSpacing = 1 1 4\nDimSize = 11 9 7\n"
                 "ElementType = MET_SHORT\nElementDataFile = LIST\n" + "\n".join(names) + "\n")
    back = sitk.GetArrayFromImage(sitk.ReadImage(f"{OUT}/mhd_list/list.mhd")).transpose(2, 1, 0)
    assert (back == i16).all()
    record("mhd_list", "mhd_list/list.mhd", i16, spacing=[1, 1, 4], stored="int16")

    d = stored("<f8", -1e6, 1e6)
    sitk.WriteImage(sitk_image(d, (1, 1, 1)), f"{OUT}/mha_f64.mha")
    record("mha_f64", "mha_f64.mha", d, stored="float64")


# ---------------------------------------------------------------- NIfTI (nibabel)
def nifti_files():
    aff = np.diag([0.7, 0.8, 2.5, 1.0])
    f = stored("<f4", -1, 1)
    nib.save(nib.Nifti1Image(f, aff), f"{OUT}/nii_f32.nii")  # scl_slope NaN: no scaling
    assert np.isnan(nib.load(f"{OUT}/nii_f32.nii").header["scl_slope"])
    record("nii_f32", "nii_f32.nii", f, spacing=[0.7, 0.8, 2.5], stored="float32",
           format="NIfTI-1")

    # int16 with a slope and an intercept (physical = 0.5 * stored - 100).
    s = stored("<i2", -3000, 3000)
    img = nib.Nifti1Image(s, aff)
    img.header.set_slope_inter(0.5, -100)
    img.header.set_data_dtype(np.int16)
    nib.save(img, f"{OUT}/nii_i16_slope.nii.gz")
    phys = nib.load(f"{OUT}/nii_i16_slope.nii.gz").get_fdata()
    assert np.allclose(phys, 0.5 * s - 100)
    record("nii_i16_slope", "nii_i16_slope.nii.gz", phys, spacing=[0.7, 0.8, 2.5],
           stored="int16", rescale=[0.5, -100], compression="gzip", tolerance=1e-9)

    # A pair (.hdr + .img), big-endian, uint8.
    u = stored("u1", 0, 255)
    pair = nib.Nifti1Pair(u, np.diag([1.0, 1.0, 1.2, 1.0]))
    pair.header.set_data_dtype(np.uint8)
    pair = nib.Nifti1Pair(u, pair.affine, pair.header.as_byteswapped(">"))
    nib.save(pair, f"{OUT}/nii_pair_be.hdr")
    assert open(f"{OUT}/nii_pair_be.hdr", "rb").read(4) == b"\x00\x00\x01\x5c"
    assert (np.asarray(nib.load(f"{OUT}/nii_pair_be.hdr").dataobj) == u).all()
    record("nii_pair_be", "nii_pair_be.hdr", u, spacing=[1, 1, 1.2], stored="uint8",
           format="NIfTI-1")

    # NIfTI-2, big-endian, float64.
    d = stored("<f8", -5, 5)
    n2 = nib.Nifti2Image(d, np.diag([1.5, 1.5, 1.5, 1.0]))
    n2 = nib.Nifti2Image(d, n2.affine, n2.header.as_byteswapped(">"))
    nib.save(n2, f"{OUT}/nii2_f64_be.nii")
    assert np.allclose(nib.load(f"{OUT}/nii2_f64_be.nii").get_fdata(), d)
    record("nii2_f64_be", "nii2_f64_be.nii", d, spacing=[1.5, 1.5, 1.5], stored="float64",
           format="NIfTI-2")

    # 4-D: two volumes; the first is loaded, with a note.
    two = np.stack([stored("<u2", 0, 1000), stored("<u2", 500, 900)], axis=-1)
    nib.save(nib.Nifti1Image(two, aff), f"{OUT}/nii_4d.nii.gz")
    record("nii_4d", "nii_4d.nii.gz", two[..., 0], spacing=[0.7, 0.8, 2.5], stored="uint16",
           note="2 volumes: the first")


# ---------------------------------------------------------------- TIFF (tifffile)
def tiff_files():
    u = stored("<u2", 0, 65535)
    pages = np.ascontiguousarray(u.transpose(2, 1, 0))  # [z, y, x]
    tifffile.imwrite(f"{OUT}/tif_u16_lzw.tif", pages, compression="lzw")
    record("tif_u16_lzw", "tif_u16_lzw.tif", u, stored="uint16", compression="LZW")

    f = stored("<f4", -2, 2)
    tifffile.imwrite(f"{OUT}/tif_f32_imagej.tif", np.ascontiguousarray(f.transpose(2, 1, 0)),
                     imagej=True, resolution=(1 / 0.5, 1 / 0.5),
                     metadata={"spacing": 2.5, "unit": "um"}, compression="zlib")
    record("tif_f32_imagej", "tif_f32_imagej.tif", f, spacing=[0.5, 0.5, 2.5], stored="float32",
           compression="deflate")

    b = stored("u1", 0, 255)
    tifffile.imwrite(f"{OUT}/tif_u8_packbits.tif", np.ascontiguousarray(b.transpose(2, 1, 0)),
                     compression="packbits")
    record("tif_u8_packbits", "tif_u8_packbits.tif", b, stored="uint8", compression="PackBits")

    i = stored("<i4", -2_000_000, 2_000_000)
    tifffile.imwrite(f"{OUT}/tif_i32.tif", np.ascontiguousarray(i.transpose(2, 1, 0)))
    record("tif_i32", "tif_i32.tif", i, stored="int32")


# ---------------------------------------------------------------- DICOM (pydicom)
CT_IMAGE = "1.2.840.10008.5.1.4.1.1.2"
MR_IMAGE = "1.2.840.10008.5.1.4.1.1.4"
ENHANCED_CT = "1.2.840.10008.5.1.4.1.1.2.1"


def dicom_slice(arr2d, z, series, study, k, modality="CT", signed=False, bits=16,
                orientation=(1, 0, 0, 0, 1, 0), spacing=(0.6, 0.7), slope=1.0, intercept=0.0,
                sop_class=CT_IMAGE):
    """arr2d: [rows = y, cols = x] stored values."""
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = sop_class
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = ExplicitVRLittleEndian
    ds = Dataset()
    ds.file_meta = meta
    ds.SOPClassUID = sop_class
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.StudyInstanceUID = study
    ds.SeriesInstanceUID = series
    ds.Modality = modality
    ds.PatientName = "Fixture^Volume"
    ds.PatientID = "0"
    ds.SeriesDescription = f"fixture {modality}"
    ds.InstanceNumber = k
    r = np.array(orientation[:3], float)
    c = np.array(orientation[3:], float)
    n = np.cross(r, c)
    ds.ImageOrientationPatient = [float(v) for v in orientation]
    ds.ImagePositionPatient = [float(v) for v in (np.array([-20.0, 15.0, 4.0]) + z * n)]
    ds.PixelSpacing = [spacing[1], spacing[0]]  # row spacing (y), column spacing (x)
    ds.SliceThickness = 1.0
    ds.Rows, ds.Columns = arr2d.shape
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated = bits
    ds.BitsStored = bits
    ds.HighBit = bits - 1
    ds.PixelRepresentation = 1 if signed else 0
    if modality == "CT" or slope != 1.0 or intercept != 0.0:
        ds.RescaleSlope = slope
        ds.RescaleIntercept = intercept
    ds.PixelData = arr2d.tobytes()
    return ds


def series_dir(name, a, zs, **kw):
    """Writes a's slices at positions zs (mm along the normal) with shuffled names and instance
    numbers, so only the positions give the order."""
    d = f"{OUT}/{name}"
    os.makedirs(d, exist_ok=True)
    series, study = generate_uid(), generate_uid()
    rng = np.random.default_rng(len(name))
    names = rng.permutation(len(zs))
    out = []
    for k, z in enumerate(zs):
        ds = dicom_slice(np.ascontiguousarray(a[:, :, k].T), z, series, study,
                         int(names[k]) + 1, **kw)
        path = f"{d}/IMG{names[k]:04d}"
        out.append((ds, path))
    return out


def save(pairs, syntax=ExplicitVRLittleEndian, encode=None):
    for ds, path in pairs:
        if encode is not None:
            encode(ds)
        else:
            ds.file_meta.TransferSyntaxUID = syntax
            implicit = syntax == ImplicitVRLittleEndian
            little = syntax != ExplicitVRBigEndian
            if not little:
                # pydicom writes OW pixel data as given: store it big-endian.
                arr = np.frombuffer(ds.PixelData, "<u2" if ds.PixelRepresentation == 0 else "<i2")
                ds.PixelData = arr.astype(arr.dtype.newbyteorder(">")).tobytes()
            ds.save_as(path, implicit_vr=implicit, little_endian=little,
                       enforce_file_format=True)
            continue
        # Encapsulated syntaxes are all explicit VR little endian (said outright, since pydicom
        # does not know every new syntax's UID).
        ds.save_as(path, implicit_vr=False, little_endian=True, enforce_file_format=True)


def read_series(d):
    """pydicom's view of a folder: stored values [x, y, z] in position order."""
    dss = [pydicom.dcmread(os.path.join(d, f)) for f in sorted(os.listdir(d))]
    n = np.cross(np.array(dss[0].ImageOrientationPatient[:3], float),
                 np.array(dss[0].ImageOrientationPatient[3:], float))
    dss.sort(key=lambda ds: float(np.dot(n, np.array(ds.ImagePositionPatient, float))))
    return np.stack([ds.pixel_array.T for ds in dss], axis=-1)


def dicom_files():
    ct = stored("<i2", -1024, 2000)  # signed HU-like values, slope 1 intercept 0
    zs = [1.25 * k for k in range(NZ)]
    save(series_dir("dcm_ct_signed", ct, zs, signed=True))
    assert (read_series(f"{OUT}/dcm_ct_signed") == ct).all()
    record("dcm_ct_signed", "dcm_ct_signed", ct, spacing=[0.6, 0.7, 1.25], stored="int16",
           hounsfield=True, format="DICOM")

    # Unsigned with intercept -1024, an oblique orientation (the normal is not z).
    u = stored("<u2", 0, 3000)
    obl = (0.8660254, 0.5, 0, -0.5, 0.8660254, 0)
    save(series_dir("dcm_ct_oblique", u, [2.0 * k - 12.0 for k in range(NZ)], orientation=obl,
                    intercept=-1024.0))
    got = read_series(f"{OUT}/dcm_ct_oblique")
    assert (got == u).all()
    record("dcm_ct_oblique", "dcm_ct_oblique", u - 1024.0, spacing=[0.6, 0.7, 2.0],
           stored="uint16", rescale=[1, -1024], hounsfield=True)

    # MR, uint16, slope 2.5 and intercept 10 (not HU), in each uncompressed syntax.
    mr = stored("<u2", 0, 4000)
    for syntax, tag in [(ExplicitVRBigEndian, "big"), (ImplicitVRLittleEndian, "implicit"),
                        (DeflatedExplicitVRLittleEndian, "deflate")]:
        name = f"dcm_mr_{tag}"
        save(series_dir(name, mr, zs, modality="MR", slope=2.5, intercept=10.0,
                        sop_class=MR_IMAGE), syntax=syntax)
        assert (read_series(f"{OUT}/{name}") == mr).all()
        record(name, name, 2.5 * mr + 10.0, spacing=[0.6, 0.7, 1.25], stored="uint16",
               rescale=[2.5, 10], hounsfield=False)

    # A rescale of its own on every slice (as PET and some MR series store them): each slice's
    # values through its own slope and intercept.
    pairs = series_dir("dcm_mr_slice_rescale", mr, zs, modality="MR", slope=1.0, intercept=0.0,
                       sop_class=MR_IMAGE)
    for k, (ds, _) in enumerate(pairs):
        ds.RescaleSlope = 1.0 + 0.5 * k
        ds.RescaleIntercept = -10.0 * k
    save(pairs)
    phys = np.stack([(1.0 + 0.5 * k) * mr[:, :, k] - 10.0 * k for k in range(NZ)], axis=-1)
    dss = [pydicom.dcmread(p) for _, p in pairs]
    assert all(np.allclose(ds.pixel_array.T * float(ds.RescaleSlope) + float(ds.RescaleIntercept),
                           phys[:, :, k]) for k, ds in enumerate(dss))
    record("dcm_mr_slice_rescale", "dcm_mr_slice_rescale", phys, spacing=[0.6, 0.7, 1.25],
           stored="uint16", note="each slice has its own rescale (slopes 1..4, intercepts -60..0)")

    # Compressed: RLE (pydicom's own encoder), JPEG 2000 lossless (OpenJPEG), JPEG-LS (CharLS),
    # JPEG lossless SV1 and baseline (libjpeg-turbo through imagecodecs, encapsulated here).
    def compress(uid, plugin=None):
        def enc(ds):
            arr = np.frombuffer(ds.PixelData, "<i2" if ds.PixelRepresentation else "<u2")
            arr = arr.reshape(ds.Rows, ds.Columns)
            if plugin:
                ds.compress(uid, arr, encoding_plugin=plugin)
            else:
                ds.compress(uid, arr)
        return enc

    for uid, tag, plugin in [(RLELossless, "rle", None), (JPEGLSLossless, "jpegls", None)]:
        name = f"dcm_ct_{tag}"
        save(series_dir(name, ct, zs, signed=True), encode=compress(uid, plugin))
        assert (read_series(f"{OUT}/{name}") == ct).all()
        record(name, name, ct, spacing=[0.6, 0.7, 1.25], stored="int16", hounsfield=True)

    # JPEG-LS near-lossless (each value within 3 of the original): the expected values are
    # CharLS's reconstruction, which any conformant decoder reproduces exactly.
    mr12 = stored("<u2", 0, 4000)

    def near(ds):
        arr = np.frombuffer(ds.PixelData, "<u2").reshape(ds.Rows, ds.Columns)
        ds.compress(JPEGLSNearLossless, arr, jls_error=3)

    save(series_dir("dcm_mr_jpegls_near", mr12, zs, modality="MR", sop_class=MR_IMAGE),
         encode=near)
    got = read_series(f"{OUT}/dcm_mr_jpegls_near")
    assert np.abs(got.astype(int) - mr12).max() <= 3
    record("dcm_mr_jpegls_near", "dcm_mr_jpegls_near", got.astype(float), spacing=[0.6, 0.7, 1.25],
           stored="uint16")

    # JPEG XL (imagecodecs): no pure-Rust decoder here, so one error naming the syntax.
    def jxl(ds):
        arr = np.frombuffer(ds.PixelData, "<u2").reshape(ds.Rows, ds.Columns)
        ds.PixelData = encapsulate([imagecodecs.jpegxl_encode(arr, lossless=True)])
        ds["PixelData"].VR = "OB"
        ds.file_meta.TransferSyntaxUID = "1.2.840.10008.1.2.4.110"

    # pydicom 3.0 predates JPEG XL in DICOM (2024): its UID is registered here.
    pydicom._uid_dict.UID_dictionary.setdefault(
        "1.2.840.10008.1.2.4.110", ("JPEG XL Lossless", "Transfer Syntax", "", "", ""))
    save(series_dir("dcm_ct_jpegxl", stored("<u2", 0, 3000), zs), encode=jxl)
    refuse("dcm_ct_jpegxl", "dcm_ct_jpegxl", "JPEG XL lossless")

    def jpeg(uid, lossless):
        def enc(ds):
            bits = ds.BitsAllocated
            arr = np.frombuffer(ds.PixelData, "u1" if bits == 8 else "<u2")
            arr = arr.reshape(ds.Rows, ds.Columns)
            if uid == JPEG2000Lossless:
                # OpenJPEG through imagecodecs: pydicom's default of 6 resolutions needs frames
                # of at least 32 pixels a side.
                arr = arr.view("<i2") if ds.PixelRepresentation else arr
                frame = imagecodecs.jpeg2k_encode(arr, level=0, codecformat="J2K", resolutions=2,
                                                  reversible=True)
            elif lossless:
                frame = imagecodecs.jpeg8_encode(arr, lossless=True, predictor=1, bitspersample=12)
            else:
                frame = imagecodecs.jpeg8_encode(arr, level=95)
            ds.PixelData = encapsulate([frame])
            ds["PixelData"].VR = "OB"
            ds.file_meta.TransferSyntaxUID = uid
            if not lossless:
                ds.PhotometricInterpretation = "MONOCHROME2"
        return enc

    save(series_dir("dcm_ct_j2k", ct, zs, signed=True), encode=jpeg(JPEG2000Lossless, True))
    assert (read_series(f"{OUT}/dcm_ct_j2k") == ct).all()
    record("dcm_ct_j2k", "dcm_ct_j2k", ct, spacing=[0.6, 0.7, 1.25], stored="int16",
           hounsfield=True)

    ct12 = stored("<u2", 0, 4000)
    save(series_dir("dcm_ct_jpeg_lossless", ct12, zs, intercept=-1024.0),
         encode=jpeg(JPEGLosslessSV1, True))
    assert (read_series(f"{OUT}/dcm_ct_jpeg_lossless") == ct12).all()
    record("dcm_ct_jpeg_lossless", "dcm_ct_jpeg_lossless", ct12 - 1024.0,
           spacing=[0.6, 0.7, 1.25], stored="uint16", rescale=[1, -1024], hounsfield=True)

    b = stored("u1", 0, 255)
    save(series_dir("dcm_mr_jpeg_baseline", b, zs, modality="MR", bits=8, sop_class=MR_IMAGE),
         encode=jpeg(JPEGBaseline8Bit, False))
    lossy = read_series(f"{OUT}/dcm_mr_jpeg_baseline").astype(float)
    # Lossy: decoders may round differently by a level or two.
    record("dcm_mr_jpeg_baseline", "dcm_mr_jpeg_baseline", lossy, spacing=[0.6, 0.7, 1.25],
           stored="uint8", tolerance=2.0)

    # A second, smaller series in a folder: the larger is chosen with a note.
    pairs = series_dir("dcm_two_series", ct, zs, signed=True)
    small = stored("<i2", 0, 100)[:, :, :3]
    others = series_dir("dcm_two_series_small", small, zs[:3], signed=True)
    save(pairs)
    save(others)
    for f in os.listdir(f"{OUT}/dcm_two_series_small"):
        shutil.move(f"{OUT}/dcm_two_series_small/{f}", f"{OUT}/dcm_two_series/S{f}")
    os.rmdir(f"{OUT}/dcm_two_series_small")
    record("dcm_two_series", "dcm_two_series", ct, spacing=[0.6, 0.7, 1.25], stored="int16",
           hounsfield=True, note="holds 2 series")
    small_uid = others[0][0].SeriesInstanceUID
    record("dcm_two_series_chosen", "dcm_two_series", small, dims=(NX, NY, 3),
           spacing=[0.6, 0.7, 1.25], stored="int16", hounsfield=True,
           args=["--series", small_uid])

    # Missing and uneven slices: refused.
    save(series_dir("dcm_missing", ct[:, :, [0, 1, 2, 4, 5, 6]], [0, 1.25, 2.5, 5, 6.25, 7.5],
                    signed=True))
    refuse("dcm_missing", "dcm_missing", "missing")
    save(series_dir("dcm_uneven", ct[:, :, :4], [0, 1.0, 2.5, 3.0], signed=True))
    refuse("dcm_uneven", "dcm_uneven", "uneven")

    # Enhanced multi-frame CT: one file, frames placed by the per-frame functional groups.
    frames = [np.ascontiguousarray(ct[:, :, k].T) for k in range(NZ)]
    ds = dicom_slice(frames[0], 0, generate_uid(), generate_uid(), 1, signed=True,
                     sop_class=ENHANCED_CT)
    for t in ["ImagePositionPatient", "ImageOrientationPatient", "PixelSpacing",
              "SliceThickness", "RescaleSlope", "RescaleIntercept"]:
        delattr(ds, t)
    ds.NumberOfFrames = NZ
    shared = Dataset()
    pm = Dataset()
    pm.PixelSpacing = [0.7, 0.6]
    pm.SliceThickness = 1.25
    po = Dataset()
    po.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
    pv = Dataset()
    pv.RescaleSlope = 1
    pv.RescaleIntercept = 0
    pv.RescaleType = "HU"
    shared.PixelMeasuresSequence = [pm]
    shared.PlaneOrientationSequence = [po]
    shared.PixelValueTransformationSequence = [pv]
    ds.SharedFunctionalGroupsSequence = [shared]
    # Frames stored in reverse position order: only the positions give the order.
    per = []
    for k in range(NZ):
        fg = Dataset()
        pp = Dataset()
        pp.ImagePositionPatient = [-20.0, 15.0, 4.0 + 1.25 * (NZ - 1 - k)]
        fg.PlanePositionSequence = [pp]
        per.append(fg)
    ds.PerFrameFunctionalGroupsSequence = per
    ds.PixelData = b"".join(f.tobytes() for f in frames[::-1])
    ds.save_as(f"{OUT}/dcm_enhanced_ct.dcm", enforce_file_format=True)
    back = pydicom.dcmread(f"{OUT}/dcm_enhanced_ct.dcm").pixel_array
    assert (back[::-1].transpose(2, 1, 0) == ct).all()
    record("dcm_enhanced_ct", "dcm_enhanced_ct.dcm", ct, spacing=[0.6, 0.7, 1.25],
           stored="int16", hounsfield=True)


# ---------------------------------------------------------------- DICOM read as plain bytes
RT_DOSE = "1.2.840.10008.5.1.4.1.1.481.2"


def field(nx, ny, nz):
    """base()'s ramp and blob on another grid, indexed [x, y, z]: 0..1."""
    x, y, z = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    ramp = (x + 2 * y + 3 * z) / (nx - 1 + 2 * (ny - 1) + 3 * (nz - 1))
    blob = np.exp(-((x - 0.6 * nx) ** 2 + (y - 0.3 * ny) ** 2 + (z - 0.6 * nz) ** 2) / 6.0)
    return 0.6 * ramp + 0.4 * blob


def rt_dose(name, offsets, ipp, syntax=ImplicitVRLittleEndian, scaling=1.3e-5):
    """An RT Dose grid: one multi-frame file of 12x9 frames (x, y) of uint32, placed by
    GridFrameOffsetVector `offsets` from ImagePositionPatient `ipp`, x DoseGridScaling (Gy)."""
    nx, ny = 12, 9
    dose = np.round(field(nx, ny, len(offsets)) * 3.5e9).astype("<u4")  # past 2^31: unsigned
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = RT_DOSE
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = syntax
    ds = Dataset()
    ds.file_meta = meta
    ds.SOPClassUID = RT_DOSE
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.StudyInstanceUID = generate_uid()
    ds.SeriesInstanceUID = generate_uid()
    ds.Modality = "RTDOSE"
    ds.PatientName = "Fixture^Dose"
    ds.PatientID = "0"
    ds.SeriesDescription = "fixture RTDOSE"
    ds.InstanceNumber = 1
    ds.ImagePositionPatient = [float(v) for v in ipp]
    ds.ImageOrientationPatient = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    ds.PixelSpacing = [2.0, 3.0]  # rows 2 mm apart (y), columns 3 mm (x)
    ds.Rows, ds.Columns = ny, nx
    ds.NumberOfFrames = len(offsets)
    ds.FrameIncrementPointer = 0x3004000C
    ds.GridFrameOffsetVector = [float(o) for o in offsets]
    ds.DoseGridScaling = scaling
    ds.DoseUnits = "GY"
    ds.DoseType = "PHYSICAL"
    ds.DoseSummationType = "PLAN"
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated = 32
    ds.BitsStored = 32
    ds.HighBit = 31
    ds.PixelRepresentation = 0
    ds.PixelData = np.ascontiguousarray(dose.transpose(2, 1, 0)).tobytes()  # [frame, y, x]
    # A folder of its own: a DICOM file is read with its folder's series.
    os.makedirs(f"{OUT}/{name}", exist_ok=True)
    path = f"{OUT}/{name}/dose.dcm"
    ds.save_as(path, implicit_vr=syntax == ImplicitVRLittleEndian, little_endian=True,
               enforce_file_format=True)
    back = pydicom.dcmread(path)
    assert (back.pixel_array.transpose(2, 1, 0) == dose).all()
    return dose * float(back.DoseGridScaling), path


def new_dicom_files():
    # RT Dose, offsets relative to the first frame (the first is 0) and running down the normal:
    # the frames' z order is the reverse of their stored order.
    rel = [-2.5 * k for k in range(NZ)]
    dose, _ = rt_dose("dcm_rtdose", rel, [-20.0, 15.0, 4.0])
    record("dcm_rtdose", "dcm_rtdose/dose.dcm", dose[:, :, ::-1], dims=(12, 9, NZ),
           spacing=[3.0, 2.0, 2.5], stored="uint32", rescale=[1.3e-5, 0], hounsfield=False,
           origin=[-20.0, 15.0, 4.0 - 2.5 * (NZ - 1)], format="DICOM")
    # Offsets along the normal from the patient origin (the first is not 0), explicit VR.
    ab = [-40.0 + 2.5 * k for k in range(NZ)]
    dose, _ = rt_dose("dcm_rtdose_absolute", ab, [-20.0, 15.0, -40.0], ExplicitVRLittleEndian)
    record("dcm_rtdose_absolute", "dcm_rtdose_absolute/dose.dcm", dose, dims=(12, 9, NZ),
           spacing=[3.0, 2.0, 2.5], stored="uint32", rescale=[1.3e-5, 0], hounsfield=False,
           origin=[-20.0, 15.0, -40.0])
    rt_dose("dcm_rtdose_uneven", [0, 2.5, 5.0, 9.0, 10.0, 12.5, 15.0], [-20.0, 15.0, 4.0])
    refuse("dcm_rtdose_uneven", "dcm_rtdose_uneven/dose.dcm", "unevenly spaced frames")

    zs = [1.25 * k for k in range(NZ)]
    # A 32-bit signed CT series, past 16 bits, with a slope and an intercept.
    ct = stored("<i4", -70000, 70000)
    save(series_dir("dcm_ct_int32", ct, zs, signed=True, bits=32, slope=0.25, intercept=-1024.0))
    assert (read_series(f"{OUT}/dcm_ct_int32") == ct).all()
    record("dcm_ct_int32", "dcm_ct_int32", 0.25 * ct - 1024.0, spacing=[0.6, 0.7, 1.25],
           stored="int32", rescale=[0.25, -1024], hounsfield=True)

    # 12 bits stored in 16, signed, the 4 bits above them garbage (as real scanners leave them):
    # the values are the low 12 bits, sign-extended from bit 11.
    v12 = stored("<i2", -2048, 2047)
    garbage = (np.arange(v12.size).reshape(v12.shape) * 7 % 16).astype("<u2") << 12
    raw12 = ((v12.astype("<i4") & 0xFFF).astype("<u2") | garbage).view("<i2")
    pairs = series_dir("dcm_ct_12bit", raw12, zs, signed=True)
    for ds, _ in pairs:
        ds.BitsStored = 12
        ds.HighBit = 11
    save(pairs)
    got = read_series(f"{OUT}/dcm_ct_12bit").astype("<i4")
    assert (((got & 0xFFF) ^ 0x800) - 0x800 == v12).all()
    record("dcm_ct_12bit", "dcm_ct_12bit", v12, spacing=[0.6, 0.7, 1.25], stored="int16",
           hounsfield=True)

    # 8 bits, implicit VR: an odd pixel count (11x9), the pixel data padded to an even length.
    mr8 = stored("u1", 0, 255)
    save(series_dir("dcm_mr_u8", mr8, zs, modality="MR", bits=8, sop_class=MR_IMAGE),
         syntax=ImplicitVRLittleEndian)
    assert (read_series(f"{OUT}/dcm_mr_u8") == mr8).all()
    record("dcm_mr_u8", "dcm_mr_u8", mr8, spacing=[0.6, 0.7, 1.25], stored="uint8",
           hounsfield=False)

    # Float Pixel Data (little endian) and Double Float Pixel Data (big endian): the Floating
    # Point Image Pixel module, with no BitsStored, HighBit or PixelRepresentation.
    for name, dtype, tag, syntax in [
            ("dcm_float", "<f4", "FloatPixelData", ExplicitVRLittleEndian),
            ("dcm_double_be", "<f8", "DoubleFloatPixelData", ExplicitVRBigEndian)]:
        f = stored(dtype, -2.5, 7.25) * 1.001  # not integers
        pairs = series_dir(name, f.astype("<u2"), zs, modality="MR", sop_class=MR_IMAGE)
        order = ">" if syntax == ExplicitVRBigEndian else "<"
        for k, (ds, path) in enumerate(pairs):
            for t in ["BitsStored", "HighBit", "PixelRepresentation", "PixelData"]:
                delattr(ds, t)
            ds.BitsAllocated = 8 * np.dtype(dtype).itemsize
            setattr(ds, tag, np.ascontiguousarray(f[:, :, k].T).astype(order + dtype[1:]).tobytes())
            ds.file_meta.TransferSyntaxUID = syntax
            ds.save_as(path, implicit_vr=False, little_endian=order == "<",
                       enforce_file_format=True)
        assert (read_series(f"{OUT}/{name}") == f).all()
        record(name, name, f, spacing=[0.6, 0.7, 1.25],
               stored="float32" if dtype == "<f4" else "float64", hounsfield=False)


def tools():
    """The other formats' writers, needed for a full run only."""
    global imagecodecs, nib, nrrd, sitk, tifffile
    import imagecodecs
    import nibabel as nib
    import nrrd
    import SimpleITK as sitk
    import tifffile


def main():
    new_only = "--new" in sys.argv[2:]
    if new_only:
        # The committed manifest, its entries for the new fixtures replaced.
        with open(f"{OUT}/manifest.json") as fh:
            kept = json.load(fh)
        new_dicom_files()
        names = {e["name"] for e in manifest}
        manifest[:0] = [e for e in kept if e["name"] not in names]
    else:
        tools()
        if os.path.exists(OUT):
            shutil.rmtree(OUT)
        os.makedirs(OUT)
        nrrd_files()
        metaimage_files()
        nifti_files()
        tiff_files()
        dicom_files()
        new_dicom_files()
    with open(f"{OUT}/manifest.json", "w") as fh:
        json.dump(manifest, fh, indent=1)
        fh.write("\n")
    print(f"{len(manifest)} fixtures in {OUT}")


main()
