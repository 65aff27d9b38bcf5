//! The library's one error type: every failure a user can cause ends here as one clear line.

use std::path::PathBuf;

/// Everything the library can fail with. `Display` is written to be shown to a person as is.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{path}: file has {actual} bytes but {nx}x{ny}x{nz} {dtype} voxels need {expected} bytes"
    )]
    FileSize {
        path: PathBuf,
        actual: u64,
        expected: u64,
        nx: u32,
        ny: u32,
        nz: u32,
        dtype: &'static str,
    },
    #[error("volume dims must all be at least 1, got {0}x{1}x{2}")]
    ZeroDims(u32, u32, u32),
    #[error("volume dims {0}x{1}x{2} are too large ({3} voxels; at most {4} are supported)")]
    HugeDims(u32, u32, u32, u64, u64),
    #[error(
        "volume dims {nx}x{ny}x{nz} exceed this GPU's 3D-texture limit of {limit}; \
         try --downsample {suggest}"
    )]
    OverTextureLimit {
        nx: u32,
        ny: u32,
        nz: u32,
        limit: u32,
        suggest: u32,
    },
    #[error("unknown voxel type '{0}' (expected u8|uint8, u16|uint16, f32|float32)")]
    UnknownType(String),
    #[error("{0}: no dims given and the file name does not follow NAME_XxYxZ_TYPE.raw; pass --dims NXxNYxNZ and --dtype")]
    NoDims(PathBuf),
    #[error("voxel {index} (x={x}, y={y}, z={z}) is {value}: volumes must be finite")]
    NonFinite {
        index: usize,
        x: u32,
        y: u32,
        z: u32,
        value: f32,
    },
    #[error("invalid value range {0},{1}: need finite lo < hi")]
    BadRange(f64, f64),
    #[error("invalid spacing {0},{1},{2}: need finite values > 0")]
    BadSpacing(f64, f64, f64),
    #[error("--downsample must be at least 1, got {0}")]
    BadDownsample(u32),
    #[error("slice count {0} is out of range 1..={1}")]
    SliceCount(u32, u32),
    #[error("slices per pass {0} is out of range 1..={1} on this device")]
    SlicesPerPass(u32, u32),
    #[error("light-buffer size {0} is out of range 1..={1}")]
    LightRes(u32, u32),
    #[error("image size {0}x{1} is out of range (1..={2} per side)")]
    ImageSize(u32, u32, u32),
    #[error("transfer function: {0}")]
    TransferFunction(String),
    #[error("unknown transfer-function preset '{0}' (known: {1})")]
    UnknownPreset(String, String),
    #[error("{0}")]
    Parse(String),
    #[error("session: {0}")]
    Session(String),
    #[error("no GPU adapter found (install a Vulkan driver, e.g. `apt-get install mesa-vulkan-drivers`)")]
    NoAdapter,
    #[error("could not open the GPU device: {0}")]
    RequestDevice(String),
    #[error("GPU error: {0}")]
    Gpu(String),
    #[error("could not write image {path}: {msg}")]
    Image { path: PathBuf, msg: String },
    /// A volume file whose header or data is malformed, truncated or hostile.
    #[error("{path}: {msg}")]
    BadFile { path: PathBuf, msg: String },
    #[error("distributed rendering: {0}")]
    Distributed(String),
    /// Another rank of a distributed render failed (rank 0 says which and why).
    #[error("another rank failed")]
    OtherRank,
    /// What rank 0 of a distributed render learns when a rank failed: which, and why.
    #[error("rank {rank}: {msg}")]
    RankFailed { rank: usize, msg: String },
    #[error(
        "the volume takes {bytes} bytes on the GPU in one process, over --max-volume-bytes {cap}; \
         split it across about {ranks} ranks: `mpirun -n {ranks} mspp ... --distributed`"
    )]
    VolumeTooLarge { bytes: u64, cap: u64, ranks: u64 },
}

/// Library-wide result alias.
pub type Result<T, E = Error> = std::result::Result<T, E>;
