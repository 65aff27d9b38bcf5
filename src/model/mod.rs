//! The scene model's vocabulary, as `docs/scene-model.md` defines it and every renderer reads it:
//! the scene (camera, light, shading), the cut, the transfer function and its file, what a frame
//! is asked to draw (settings), what a device can do (caps), and the 8-bit image a frame ends in.
//! Nothing here knows a GPU object or draws a pass.

pub mod caps;
pub mod cut;
pub mod image;
pub mod layers;
pub mod scene;
pub mod settings;
pub mod transfer;

/// `base` with every field whose key `given` names taken from `flags`: a document's values (a
/// session's scene or settings) under the command line's, where a flag's clap id is the field's
/// serde key, so no field is listed by hand. Keys `given` does not name keep `base`'s value.
pub fn with_given<T>(base: &T, flags: &T, given: impl Fn(&str) -> bool) -> T
where
    T: serde::Serialize + serde::de::DeserializeOwned,
{
    let mut merged = serde_json::to_value(base).expect("the model's values always serialise");
    let over = serde_json::to_value(flags).expect("the model's values always serialise");
    for (key, value) in over.as_object().expect("a struct serialises to an object") {
        if given(key) {
            merged[key] = value.clone();
        }
    }
    serde_json::from_value(merged).expect("values that serialised read back")
}
