//! The wgpu device: headless for tests, benches and the CLI, or sharing an adapter with a window.

use std::sync::{Arc, Mutex};

use crate::error::{Error, Result};
use crate::model::caps::DeviceCaps;

/// Which adapter to prefer when several exist.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterPreference {
    /// A software rasteriser (lavapipe): deterministic, what CI has. Falls back to any adapter.
    Cpu,
    /// The fastest hardware adapter. Falls back to any adapter.
    HighPerformance,
}

impl AdapterPreference {
    /// `MSPP_ADAPTER=cpu|gpu` overrides the caller's choice.
    pub fn from_env_or(default: Self) -> Self {
        match std::env::var("MSPP_ADAPTER").ok().as_deref() {
            Some("cpu") => AdapterPreference::Cpu,
            Some("gpu") => AdapterPreference::HighPerformance,
            _ => default,
        }
    }
}

/// Device, queue and what the adapter can do, shared by every renderer on it.
#[derive(Clone)]
pub struct GpuContext {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    pub features: wgpu::Features,
    /// What the plans of frames may use, read once from `limits` and `features`.
    pub caps: DeviceCaps,
    /// Errors no scope caught: kept instead of wgpu's default panic, so a bad frame turns
    /// into an `Error` rather than a crash.
    uncaptured: Arc<Mutex<Vec<String>>>,
}

/// Features used when present; none is required.
const WANTED: wgpu::Features = wgpu::Features::FLOAT32_FILTERABLE
    .union(wgpu::Features::TIMESTAMP_QUERY)
    .union(wgpu::Features::FLOAT32_BLENDABLE)
    // Fragment shader invocations, for the bench's time per fragment.
    .union(wgpu::Features::PIPELINE_STATISTICS_QUERY);

impl GpuContext {
    /// A bind group of `layout` whose bindings 0, 1, ... are `resources` in order.
    pub fn bind_group(
        &self,
        label: &str,
        layout: &wgpu::BindGroupLayout,
        resources: &[wgpu::BindingResource<'_>],
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry<'_>> = resources
            .iter()
            .enumerate()
            .map(|(i, r)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: r.clone(),
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    }

    /// An instance with Vulkan and GL (`WGPU_BACKEND` and friends may narrow it); in a web
    /// page WebGPU, and WebGL2 where the browser has no WebGPU.
    pub fn instance() -> wgpu::Instance {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = if cfg!(target_arch = "wasm32") {
            wgpu::Backends::BROWSER_WEBGPU | wgpu::Backends::GL
        } else {
            wgpu::Backends::VULKAN | wgpu::Backends::GL
        };
        wgpu::Instance::new(desc.with_env())
    }

    /// A device with no window.
    pub fn headless(pref: AdapterPreference) -> Result<Self> {
        Self::headless_nth(pref, 0)
    }

    /// A device with no window on the `n`-th (modulo their count) of the adapters `pref` ranks
    /// best: the ranks of a distributed render on one node take one GPU each.
    pub fn headless_nth(pref: AdapterPreference, n: usize) -> Result<Self> {
        let instance = Self::instance();
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        let rank = |a: &wgpu::Adapter| {
            let info = a.get_info();
            let is_cpu = info.device_type == wgpu::DeviceType::Cpu;
            let vk = info.backend == wgpu::Backend::Vulkan;
            let kind = match (pref, info.device_type) {
                (AdapterPreference::Cpu, _) if is_cpu => 0,
                (AdapterPreference::HighPerformance, wgpu::DeviceType::DiscreteGpu) => 0,
                (AdapterPreference::HighPerformance, wgpu::DeviceType::IntegratedGpu) => 1,
                (AdapterPreference::HighPerformance, _) if !is_cpu => 2,
                _ => 3,
            };
            (kind, if vk { 0 } else { 1 })
        };
        let best = adapters.iter().map(rank).min().ok_or(Error::NoAdapter)?;
        let mut equal: Vec<wgpu::Adapter> =
            adapters.into_iter().filter(|a| rank(a) == best).collect();
        let adapter = equal.swap_remove(n % equal.len());
        Self::from_adapter(instance, adapter)
    }

    /// Opens the device on a chosen adapter with the adapter's own limits: the defaults allow
    /// only 32 bytes per sample of colour attachments, too few for MSPP's MRT.
    pub fn from_adapter(instance: wgpu::Instance, adapter: wgpu::Adapter) -> Result<Self> {
        pollster::block_on(Self::open(instance, adapter))
    }

    /// [`GpuContext::from_adapter`] for a caller that may not block (a web page).
    pub async fn open(instance: wgpu::Instance, adapter: wgpu::Adapter) -> Result<Self> {
        let features = adapter.features() & WANTED;
        let limits = adapter.limits();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("mspp device"),
                required_features: features,
                required_limits: limits.clone(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| Error::RequestDevice(e.to_string()))?;
        let uncaptured = Arc::new(Mutex::new(Vec::new()));
        let sink = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            sink.lock().unwrap().push(e.to_string());
        }));
        let info = adapter.get_info();
        let caps = DeviceCaps {
            max_color_attachments: limits.max_color_attachments,
            max_color_attachment_bytes_per_sample: limits.max_color_attachment_bytes_per_sample,
            max_texture_2d: limits.max_texture_dimension_2d,
            max_texture_3d: limits.max_texture_dimension_3d,
            float32_blendable: features.contains(wgpu::Features::FLOAT32_BLENDABLE),
            float32_filterable: features.contains(wgpu::Features::FLOAT32_FILTERABLE),
            timestamps: features.contains(wgpu::Features::TIMESTAMP_QUERY),
        };
        Ok(GpuContext {
            instance,
            adapter,
            device,
            queue,
            info,
            limits,
            features,
            caps,
            uncaptured,
        })
    }

    /// The adapter's name and backend, e.g. "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan)".
    pub fn adapter_name(&self) -> String {
        format!("{} ({:?})", self.info.name, self.info.backend)
    }

    /// Errors that escaped every error scope since the last call.
    pub fn take_uncaptured(&self) -> Vec<String> {
        std::mem::take(&mut *self.uncaptured.lock().unwrap())
    }

    /// Runs `f` inside validation and out-of-memory error scopes and turns any error into `Err`.
    /// A web page cannot wait for the scopes: there their errors arrive later and are returned
    /// by the next call (or [`GpuContext::take_uncaptured`]).
    pub fn scoped<T>(&self, f: impl FnOnce() -> Result<T>) -> Result<T> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let val = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let r = f();
        let (v, o) = (val.pop(), oom.pop());
        #[cfg(target_arch = "wasm32")]
        {
            let sink = self.uncaptured.clone();
            wasm_bindgen_futures::spawn_local(async move {
                if let Some(e) = v.await.or(o.await) {
                    sink.lock().unwrap().push(e.to_string());
                }
            });
        }
        #[cfg(not(target_arch = "wasm32"))]
        if let Some(e) = pollster::block_on(v).or(pollster::block_on(o)) {
            return Err(Error::Gpu(e.to_string()));
        }
        if let Some(e) = self.take_uncaptured().into_iter().next() {
            return Err(Error::Gpu(e));
        }
        r
    }

    /// Blocks until the GPU has finished everything submitted.
    pub fn wait_idle(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| Error::Gpu(e.to_string()))
    }
}
