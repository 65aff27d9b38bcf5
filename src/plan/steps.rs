//! The vocabulary of a frame plan: the light layouts, the passes and copies a frame is made of, and
//! what each reads and writes. The planner (`plan`) and each method's step generator build
//! these; the GPU encoder records them.

use std::ops::Range;

/// How the light buffers of a shadowed frame are laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShadowLayout {
    /// Half-angle slicing: one light buffer, read by every eye pass, multiplied by every light pass.
    HalfAngle,
    /// prefix MSPP with one slice per layer: a set has m + 1 layers, layer c the light reaching
    /// slice c of the pass. Layer 0 (the light entering it, filled by copies) is no attachment,
    /// so an eye pass reads only its own group's set; `shared`: a group's eye pass and the next
    /// group's light pass share a render pass.
    PrefixLayered { shared: bool },
    /// prefix MSPP with four slices per RGBA texel (m beyond the attachments): channel c holds the
    /// light after slices 0..=c of the pass; each pass is seeded by a full-screen draw.
    PrefixPacked,
    /// The paper's Algorithm 2: per-slice light buffers (`channels` slices per texel) and an
    /// attenuation ping-pong that a fold pass carries from group to group.
    Paper { channels: u32 },
}

impl ShadowLayout {
    /// Light channels per texel.
    pub fn channels(self) -> u32 {
        match self {
            ShadowLayout::HalfAngle | ShadowLayout::PrefixLayered { .. } => 1,
            ShadowLayout::PrefixPacked => 4,
            ShadowLayout::Paper { channels } => channels,
        }
    }

    /// Texture layers of the light buffers (set 0, and both prefix sets) for `m` slices per pass.
    pub fn layers(self, m: u32) -> u32 {
        match self {
            ShadowLayout::HalfAngle => 1,
            ShadowLayout::PrefixLayered { .. } => m + 1,
            _ => m.div_ceil(self.channels()),
        }
    }

    /// Layers that are no attachment of the light pass (the seed layer).
    pub fn first_attached(self) -> u32 {
        matches!(self, ShadowLayout::PrefixLayered { .. }) as u32
    }

    /// Colour attachments of the light pass.
    pub fn attachments(self, m: u32) -> u32 {
        self.layers(m) - self.first_attached()
    }

    /// Whether layer 0 holds the light entering the pass.
    pub fn seed_layer(self) -> bool {
        matches!(self, ShadowLayout::PrefixLayered { .. })
    }

    /// Eye and light passes share render passes.
    pub fn shared(self) -> bool {
        matches!(self, ShadowLayout::PrefixLayered { shared: true })
    }

    /// Light sets the layout uses (half-angle: the one buffer; prefix: A and B; paper: the
    /// light buffers and the two attenuation buffers).
    pub fn sets(self) -> usize {
        match self {
            ShadowLayout::HalfAngle => 1,
            ShadowLayout::PrefixLayered { .. } | ShadowLayout::PrefixPacked => 2,
            ShadowLayout::Paper { .. } => 3,
        }
    }

    /// The channel of a light set whose light has crossed every slice of its pass, for `m`
    /// slices per pass: what soft shadows blur (layer m of a layered prefix set, the last
    /// channel of a packed one, the one buffer or attenuation buffer).
    pub fn last_channel(self, m: u32) -> u32 {
        match self {
            ShadowLayout::PrefixLayered { .. } => m,
            ShadowLayout::PrefixPacked => m - 1,
            ShadowLayout::HalfAngle | ShadowLayout::Paper { .. } => 0,
        }
    }
}

/// A layer of one of the light textures: `set` indexes the frame's light sets (half-angle: the one
/// buffer; prefix: A and B; paper: the light buffers and the two attenuation buffers).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LayerRef {
    pub set: usize,
    pub layer: u32,
}

/// Where one light value sits: a layer and a component of its texels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LightRef {
    pub set: usize,
    pub layer: u32,
    pub component: u32,
}

/// The light sets a pass samples (`cur` and `prev` in the shaders); `None` where it reads none.
pub type Reads = Option<(usize, usize)>;

/// One render pass of a frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Pass {
    /// Nothing to draw: the eye buffer is only cleared.
    Clear,
    /// The light volume's ray-cast eye: one full-screen draw, a ray a pixel front to back,
    /// writing the eye buffer whole (no blend, so it clears it).
    Rays,
    /// Slices seen from the camera, shaded with the light they read; `clear`: the frame's first
    /// pass into the eye buffer clears it.
    Eye {
        slices: Range<u32>,
        reads: Reads,
        clear: bool,
    },
    /// Slices seen from the light, multiplied into every attached layer of set `into`; cleared
    /// to full light first, or seeded by one full-screen draw from the set it reads.
    Light {
        into: usize,
        reads: Reads,
        clear: bool,
        seed_draw: bool,
        slices: Range<u32>,
    },
    /// An eye pass and a light pass (into a set the eye pass does not read) in one render pass.
    EyeAndLight {
        eye: Range<u32>,
        eye_reads: Reads,
        clear_eye: bool,
        light_into: usize,
        light_reads: Reads,
        light: Range<u32>,
    },
    /// Marks the pixels whose opacity reached [`super::TERMINATE_ALPHA`] in the termination mask, so
    /// later eye passes skip them.
    Terminate,
    /// paper: the attenuation so far times this group's light buffers, into set `into`.
    Fold {
        into: usize,
        reads: Reads,
        first: bool,
    },
    /// Every attached layer of set `into` set to one light map (one full-screen draw): the
    /// light entering the volume (a slab behind others starts its light from theirs), or soft
    /// shadows' blurred light (after a [`Step::Blur`]).
    Seed { into: usize, from: SeedFrom },
}

/// What a [`Pass::Seed`] fills a light set with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeedFrom {
    /// The incoming light map (`View::set_incoming_light`).
    Incoming,
    /// The blurred light a [`Step::Blur`] left in the blur buffers.
    Blurred,
}

impl Pass {
    /// Draw calls the pass makes.
    pub fn draws(&self) -> u32 {
        let n = |r: &Range<u32>| !r.is_empty() as u32;
        match self {
            Pass::Clear => 0,
            Pass::Terminate | Pass::Rays => 1,
            Pass::Eye { slices, .. } => n(slices),
            Pass::Light {
                seed_draw, slices, ..
            } => *seed_draw as u32 + n(slices),
            Pass::EyeAndLight { eye, light, .. } => n(eye) + n(light),
            Pass::Fold { .. } | Pass::Seed { .. } => 1,
        }
    }
}

/// One step of a frame: a render pass, a copy between light layers, a blur or a light volume's
/// build (no render pass, no draw).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Step {
    Pass(Pass),
    /// Copies the used part of one light layer into another (seeds a pass without a draw).
    Copy {
        from: LayerRef,
        to: LayerRef,
    },
    /// Soft shadows: the light after the last slices of set `from` (the frame's blur channel)
    /// blurred across the light, along its rows and then its columns, into the blur buffers
    /// (a compute pass; a blurred [`Pass::Seed`] writes it back).
    Blur {
        from: usize,
    },
    /// The light-volume method: the light on its grid built anew, marched along the light (a
    /// compute pass, before the eye's; no render pass, no draw). Only where what it depends on
    /// changed: a frame whose camera alone moved reads the kept one.
    BuildLight,
}

impl Step {
    /// An eye pass over `slices` reading `reads` (whether it clears is decided for the frame).
    pub fn eye(slices: Range<u32>, reads: Reads) -> Step {
        Step::Pass(Pass::Eye {
            slices,
            reads,
            clear: false,
        })
    }

    /// A light pass over `slices` into set `into`.
    pub fn light(
        into: usize,
        reads: Reads,
        clear: bool,
        seed_draw: bool,
        slices: Range<u32>,
    ) -> Step {
        Step::Pass(Pass::Light {
            into,
            reads,
            clear,
            seed_draw,
            slices,
        })
    }
}
