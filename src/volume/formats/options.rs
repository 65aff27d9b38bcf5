//! What a person asks of a load, over what the file says: [`LoadOptions`]. Its own file so that
//! every reader and the shared decoding take it without importing the formats' entry point.

use crate::volume::VoxelType;

/// How to read a volume file. Every field overrides what the file says; `dims`, `dtype` and
/// `big_endian` matter only for headerless `.raw` files.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub dims: Option<[u32; 3]>,
    pub dtype: Option<VoxelType>,
    pub spacing: Option<[f64; 3]>,
    /// Physical values (after the file's rescale) mapped to 0..1.
    pub range: Option<(f64, f64)>,
    pub big_endian: bool,
    /// Average NxNxN blocks; 0 is refused, and None or 1 keep every voxel.
    pub downsample: Option<u32>,
    /// The physical values are Hounsfield units (the CT presets place their points in HU).
    pub hu: bool,
    /// DICOM: the series to load where a folder holds several (default: the largest).
    pub series: Option<String>,
    /// Only slab k of K (`volume::slab::Slab::part`, one rank of a distributed render): raw
    /// data in one stream is read from its first layer to its last alone, anything else decoded
    /// and cut before it is normalised.
    pub part: Option<(u32, u32)>,
}
