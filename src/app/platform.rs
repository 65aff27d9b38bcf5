//! What the viewer's host can do, decided once: the desktop's window or a web page. The panels,
//! the loader and the frame schedule read this value where they differ, instead of each asking
//! which build they are in; a test can hand the desktop build the page's value.

use web_time::Duration;

/// What a preview render should take: with egui's paint (about 17 ms at 800x600 on lavapipe)
/// that is about 20 frames a second.
pub const PREVIEW_RENDER: Duration = Duration::from_millis(30);

/// A host of the viewer and what it can do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Platform {
    /// A file system to walk: the path fields and the folder browser (a page has the browser's
    /// pickers and drops instead).
    pub browse_folders: bool,
    /// Files may be written where the person says: sessions, screenshots, movies.
    pub write_files: bool,
    /// Threads beside the UI: the CPU ground truth and the turntable recorder run there.
    pub threads: bool,
    /// A load decodes in a worker that can be stopped (a page's); a desktop thread cannot be
    /// stopped mid-file, so the desktop waits for it (a second load would hold two volumes).
    pub cancel_load: bool,
    /// A volume opened larger than the adapter's 3D textures is downsampled to fit (a page,
    /// whose browser gives 2048), rather than refused: not on the desktop, where a saved session
    /// would name the file without the factor.
    pub fit_to_device: bool,
    /// What a preview render may take of the UI thread.
    pub preview_budget: Duration,
    /// Work may block the UI thread on the GPU (a preview's timing waits for the queue); a
    /// page's thread is the browser's and must not wait.
    pub may_block: bool,
}

impl Platform {
    /// The desktop's window (`mspp view`).
    pub const DESKTOP: Platform = Platform {
        browse_folders: true,
        write_files: true,
        threads: true,
        cancel_load: false,
        fit_to_device: false,
        preview_budget: PREVIEW_RENDER,
        may_block: true,
    };

    /// A web page (one thread, no file system; files come as bytes).
    pub const PAGE: Platform = Platform {
        browse_folders: false,
        write_files: false,
        threads: false,
        cancel_load: true,
        fit_to_device: true,
        preview_budget: PREVIEW_RENDER,
        may_block: false,
    };

    /// The host this build runs on: a wasm32 build runs in a page.
    pub const fn this_build() -> Platform {
        if cfg!(target_arch = "wasm32") {
            Platform::PAGE
        } else {
            Platform::DESKTOP
        }
    }

    /// The side of the 3D textures an opened volume is fitted to (no limit where volumes are not
    /// fitted: the renderer then says what is too large).
    pub fn fit_limit(&self, max_texture_3d: u32) -> u32 {
        match self.fit_to_device {
            true => max_texture_3d,
            false => u32::MAX,
        }
    }

    /// What the loader's progress bar says while no byte count is known.
    pub fn loading_label(&self) -> &'static str {
        match self.cancel_load {
            true => "decoding (off the page's thread)",
            false => "loading",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn this_build_is_the_desktop_off_wasm() {
        assert_eq!(Platform::this_build(), Platform::DESKTOP);
    }

    #[test]
    fn only_a_page_fits_volumes_to_the_device() {
        assert_eq!(Platform::DESKTOP.fit_limit(2048), u32::MAX);
        assert_eq!(Platform::PAGE.fit_limit(2048), 2048);
    }

    #[test]
    fn what_a_page_leaves_out_needs_threads_or_files() {
        let p = Platform::PAGE;
        assert!(!p.threads && !p.write_files && !p.browse_folders && !p.may_block);
        assert!(p.cancel_load);
        assert_eq!(p.loading_label(), "decoding (off the page's thread)");
        assert_eq!(Platform::DESKTOP.loading_label(), "loading");
    }
}
