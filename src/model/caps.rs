//! What the device can do, as far as a frame is concerned: read once from the adapter
//! (`GpuContext::caps`), so every policy that depends on it (formats, attachments, slices per
//! pass) is decided here once and tested without a GPU.

/// Most colour attachments any light pass uses (the WebGPU limit and lavapipe's). The light
/// shaders are generated for 1..=this many.
pub const MAX_LIGHT_ATTACHMENTS: u32 = 8;

/// Storage precision of the light buffers, once `LightPrecision::Auto` is settled for a device
/// (`LightPrecision::format`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LightFormat {
    Unorm8,
    Float16,
    Float32,
}

impl LightFormat {
    /// Bytes of one texel with `channels` (1 or 4) channels.
    pub fn texel_bytes(self, channels: u32) -> u32 {
        let per = match self {
            LightFormat::Unorm8 => 1,
            LightFormat::Float16 => 2,
            LightFormat::Float32 => 4,
        };
        per * channels
    }
}

/// Storage of the eye buffer (premultiplied RGBA, blended in float).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EyeFormat {
    Rgba32Float,
    Rgba16Float,
}

impl EyeFormat {
    pub fn texel_bytes(self) -> u32 {
        match self {
            EyeFormat::Rgba32Float => 16,
            EyeFormat::Rgba16Float => 8,
        }
    }
}

/// The adapter's limits and features that planning a frame reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeviceCaps {
    pub max_color_attachments: u32,
    pub max_color_attachment_bytes_per_sample: u32,
    pub max_texture_2d: u32,
    pub max_texture_3d: u32,
    /// f32 colour targets blend (the eye buffer and f32 light buffers need it).
    pub float32_blendable: bool,
    /// f32 textures filter (f32 volumes and light buffers need it).
    pub float32_filterable: bool,
    pub timestamps: bool,
}

impl DeviceCaps {
    /// The eye buffer: RGBA f32 where it blends (no drift over a thousand slices), else f16.
    pub fn eye_format(&self) -> EyeFormat {
        if self.float32_blendable {
            EyeFormat::Rgba32Float
        } else {
            EyeFormat::Rgba16Float
        }
    }

    /// Light buffers hold f32 only where the device both blends and filters it.
    pub fn float32_light(&self) -> bool {
        self.float32_blendable && self.float32_filterable
    }

    /// Colour attachments of `texel_bytes` each that one light pass may use on this device.
    pub fn light_attachments(&self, texel_bytes: u32) -> u32 {
        self.max_color_attachments
            .min(MAX_LIGHT_ATTACHMENTS)
            .min(self.max_color_attachment_bytes_per_sample / texel_bytes.max(1))
            .max(1)
    }

    /// Most slices per pass with light buffers of `format`: 4 slices per RGBA attachment, as
    /// many attachments as the device takes.
    pub fn max_spp_at(&self, format: LightFormat) -> u32 {
        self.light_attachments(format.texel_bytes(4)) * 4
    }

    /// Whether the eye buffer fits beside `m` light attachments of `texel_bytes` in one render
    /// pass.
    pub fn eye_fits_beside(&self, m: u32, texel_bytes: u32) -> bool {
        m < self.max_color_attachments.min(MAX_LIGHT_ATTACHMENTS)
            && self.eye_format().texel_bytes() as u64 + m as u64 * texel_bytes as u64
                <= self.max_color_attachment_bytes_per_sample as u64
    }
}
