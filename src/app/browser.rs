//! A small file browser for opening volumes: folders and volume files of every format mspp
//! reads, one click to go or open, and a button to open a folder of DICOM files as a series.
//! (egui-file-dialog's newest release targets egui 0.36, and native dialogs need GTK or an XDG
//! portal that a bare machine lacks.)

use std::path::{Path, PathBuf};

/// The folder on show and what it holds.
pub struct Browser {
    pub dir: PathBuf,
    /// Sub-folders, then volume files, each sorted by name.
    pub entries: Vec<(String, bool)>,
    /// DICOM files found in the folder (of the first few looked at): it can open as a series.
    pub dicom_files: usize,
    pub error: Option<String>,
}

/// Files of a folder whose first bytes are looked at for DICOM's preamble.
const DICOM_PROBE: usize = 64;

impl Browser {
    pub fn new(dir: &Path) -> Self {
        let mut b = Browser {
            dir: dir.to_path_buf(),
            entries: Vec::new(),
            dicom_files: 0,
            error: None,
        };
        b.read();
        b
    }

    fn read(&mut self) {
        self.entries.clear();
        self.error = None;
        self.dicom_files = 0;
        match std::fs::read_dir(&self.dir) {
            Ok(rd) => {
                let mut probed = 0;
                for e in rd.flatten() {
                    let name = e.file_name().to_string_lossy().into_owned();
                    let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
                    let path = e.path();
                    let volume = crate::volume::formats::looks_like_volume(&path);
                    if !is_dir && probed < DICOM_PROBE {
                        probed += 1;
                        if matches!(
                            crate::volume::formats::detect(&path),
                            Ok(crate::volume::formats::Format::Dicom)
                        ) {
                            self.dicom_files += 1;
                        }
                    }
                    if (is_dir && !name.starts_with('.')) || volume {
                        self.entries.push((name, is_dir));
                    }
                }
                self.entries
                    .sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            }
            Err(e) => self.error = Some(format!("{}: {e}", self.dir.display())),
        }
    }

    /// Draws the listing; returns a file the user picked.
    pub fn ui(&mut self, ui: &mut egui::Ui) -> Option<PathBuf> {
        ui.label(self.dir.display().to_string());
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::LIGHT_RED, e);
        }
        let mut go: Option<PathBuf> = None;
        let mut picked = None;
        if let Some(parent) = self.dir.parent() {
            if ui.button("../ (up)").clicked() {
                go = Some(parent.to_path_buf());
            }
        }
        if self.dicom_files > 0 && ui.button("open this folder as a DICOM series").clicked() {
            picked = Some(self.dir.clone());
        }
        egui::ScrollArea::vertical()
            .max_height(300.0)
            .show(ui, |ui| {
                for (name, is_dir) in &self.entries {
                    let label = if *is_dir {
                        format!("{name}/")
                    } else {
                        name.clone()
                    };
                    if ui.selectable_label(false, label).clicked() {
                        let p = self.dir.join(name);
                        if *is_dir {
                            go = Some(p);
                        } else {
                            picked = Some(p);
                        }
                    }
                }
            });
        if let Some(d) = go {
            self.dir = d;
            self.read();
        }
        picked
    }
}
