//! [`SceneFormat`]: the scene file formats parvo reads, and the one list of
//! their file extensions (the CLI and the Python package read it from here).

use std::path::Path;

/// The file formats [`crate::load_scene`] reads. Each format's name is its
/// file extension ([`SceneFormat::EXTENSIONS`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SceneFormat {
    /// Wavefront OBJ with MTL material libraries.
    Obj = 0,
    /// glTF 2.0, JSON (`.gltf`) with external or data-URI buffers and images.
    Gltf = 1,
    /// glTF 2.0, binary container (`.glb`).
    Glb = 2,
    /// X3D, XML encoding (`.x3d`).
    X3d = 3,
}

impl SceneFormat {
    /// Every format, in the order of [`SceneFormat::EXTENSIONS`].
    pub const ALL: [SceneFormat; 4] = [SceneFormat::Obj, SceneFormat::Gltf, SceneFormat::Glb, SceneFormat::X3d];

    /// The file extensions of scene files (lower case, without the dot), one
    /// per format, indexed by the format's discriminant: the only copy of
    /// this list in parvo.
    pub const EXTENSIONS: &'static [&'static str] = &["obj", "gltf", "glb", "x3d"];

    /// The format's name, which is also its file extension.
    #[must_use]
    pub fn name(self) -> &'static str {
        Self::EXTENSIONS[self as usize]
    }

    /// The format an extension names (any case, without the dot), if any.
    #[must_use]
    pub fn from_extension(ext: &str) -> Option<SceneFormat> {
        Self::ALL.into_iter().find(|f| f.name().eq_ignore_ascii_case(ext))
    }

    /// The format a file name's extension names, if any.
    #[must_use]
    pub fn from_path(path: &Path) -> Option<SceneFormat> {
        path.extension().and_then(|e| e.to_str()).and_then(Self::from_extension)
    }

    /// Where the format puts v = 0: OBJ and X3D at the bottom row of the
    /// image, glTF at the top row (as parvo does).
    #[must_use]
    pub fn uv_origin(self) -> UvOrigin {
        match self {
            SceneFormat::Obj | SceneFormat::X3d => UvOrigin::BottomLeft,
            SceneFormat::Gltf | SceneFormat::Glb => UvOrigin::TopLeft,
        }
    }
}

/// Where a format's texture coordinate v = 0 lies in the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UvOrigin {
    /// v = 0 is the top row (parvo, glTF, Vulkan, images as stored).
    TopLeft,
    /// v = 0 is the bottom row (OBJ, X3D, OpenGL's texture upload convention).
    BottomLeft,
}

/// Whether `name` looks like a scene file parvo reads (by its extension).
#[must_use]
pub fn is_scene_file_name(name: &str) -> bool {
    SceneFormat::from_path(Path::new(name)).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_extension_per_format_and_back() {
        assert_eq!(SceneFormat::EXTENSIONS.len(), SceneFormat::ALL.len());
        for (k, f) in SceneFormat::ALL.into_iter().enumerate() {
            assert_eq!(f as usize, k);
            assert_eq!(SceneFormat::from_extension(f.name()), Some(f));
            assert_eq!(SceneFormat::from_extension(&f.name().to_ascii_uppercase()), Some(f));
        }
        assert_eq!(SceneFormat::from_extension("x3dv"), None);
        assert!(is_scene_file_name("a/b/Sponza.OBJ") && is_scene_file_name("x.glb"));
        assert!(!is_scene_file_name("plane") && !is_scene_file_name("x.png"));
    }
}
