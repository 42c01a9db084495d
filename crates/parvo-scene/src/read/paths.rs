//! Resolving the paths and URIs a scene file names: relative to the file that
//! names them, never outside the scene's folder unless the user allows it, and
//! read under a size limit.

use super::error::{SceneError, SceneErrorKind};
use std::io::Read;
use std::path::{Component, Path, PathBuf};

/// Why a reference could not be resolved.
#[derive(Debug)]
pub(crate) enum Unresolved {
    /// Leads outside the scene folder; the detail says how.
    Escape(String),
    /// Does not exist; the path that was looked for.
    NotFound(PathBuf),
    /// A remote or otherwise unreadable URI (`http:`, `urn:` ...).
    Unsupported(String),
    /// Empty or malformed.
    Invalid(String),
}

impl Unresolved {
    /// As a [`SceneError`] in `file`, about `what` (e.g. `texture "a.png"`).
    pub(crate) fn into_error(self, file: &Path, what: &str) -> SceneError {
        match self {
            Unresolved::Escape(d) => SceneError::new(
                SceneErrorKind::PathEscape,
                file,
                format!("{what} {d}; it must stay inside the scene's folder (set allow_outside_paths to allow it)"),
            ),
            Unresolved::NotFound(p) => {
                SceneError::new(SceneErrorKind::NotFound, file, format!("{what}: file not found ({})", p.display()))
            }
            Unresolved::Unsupported(d) => SceneError::new(SceneErrorKind::Unsupported, file, format!("{what}: {d}")),
            Unresolved::Invalid(d) => SceneError::new(SceneErrorKind::Invalid, file, format!("{what}: {d}")),
        }
    }
}

/// Resolves references against the folder of the scene file.
#[derive(Debug, Clone)]
pub(crate) struct Resolver {
    /// The scene file's folder, as given (lexical checks).
    root: PathBuf,
    /// The same, canonical (symbolic-link checks); None if it cannot be canonicalised.
    root_canon: Option<PathBuf>,
    allow_outside: bool,
}

/// Lexical normalisation: drops `.`, resolves `..` against the components
/// before it. Returns None when `..` climbs above the start of a relative path.
fn normalise(p: &Path) -> Option<PathBuf> {
    let mut out: Vec<Component> = Vec::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir) | Some(Component::Prefix(_)) => {}
                _ => return None,
            },
            c => out.push(c),
        }
    }
    Some(out.iter().collect())
}

/// Whether `s` starts with a URI scheme (`http:`, `data:` ...), not a
/// Windows drive letter (`C:`).
fn scheme_of(s: &str) -> Option<&str> {
    let colon = s.find(':')?;
    let scheme = &s[..colon];
    let ok = scheme.len() >= 2
        && scheme.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && scheme.chars().all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'));
    ok.then_some(scheme)
}

/// Decode `%XX` escapes (URIs in glTF and X3D). Invalid escapes are kept as they are.
pub(crate) fn percent_decode(s: &str) -> String {
    if !s.contains('%') {
        return s.to_string();
    }
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            let h = |c: u8| (c as char).to_digit(16);
            if let (Some(hi), Some(lo)) = (h(b[i + 1]), h(b[i + 2])) {
                out.push((hi * 16 + lo) as u8);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

impl Resolver {
    pub(crate) fn new(scene_file: &Path, allow_outside: bool) -> Resolver {
        let root = match scene_file.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let root_canon = std::fs::canonicalize(&root).ok();
        Resolver { root, root_canon, allow_outside }
    }

    pub(crate) fn root(&self) -> &Path {
        &self.root
    }

    /// Resolve `reference`, named by a file in folder `base` (the scene's
    /// folder, or a material library's), to an existing file.
    /// `uri`: the reference is a URI (glTF, X3D): `%XX` escapes are decoded and
    /// `file:` URIs accepted; otherwise a plain path (OBJ / MTL), where
    /// backslashes (Windows exporters) are taken as separators.
    pub(crate) fn resolve(&self, base: &Path, reference: &str, uri: bool) -> Result<PathBuf, Unresolved> {
        let r = reference.trim();
        if r.is_empty() {
            return Err(Unresolved::Invalid("empty path".into()));
        }
        if r.contains('\0') {
            return Err(Unresolved::Invalid("path contains a NUL byte".into()));
        }
        let mut s = r.to_string();
        if uri {
            if let Some(scheme) = scheme_of(&s) {
                if scheme.eq_ignore_ascii_case("file") {
                    s = s[5..].to_string();
                    if let Some(rest) = s.strip_prefix("//") {
                        // file:///abs/path or file://host/path (host ignored when empty or localhost)
                        let rest = rest.strip_prefix("localhost").unwrap_or(rest);
                        s = rest.to_string();
                    }
                } else {
                    return Err(Unresolved::Unsupported(format!(
                        "\"{}\" is a {scheme}: URI; only files beside the scene are read",
                        short(r)
                    )));
                }
            }
            // Drop a query or fragment.
            if let Some(i) = s.find(['?', '#']) {
                s.truncate(i);
            }
            s = percent_decode(&s);
        }
        if std::path::MAIN_SEPARATOR == '/' && s.contains('\\') {
            s = s.replace('\\', "/");
        }
        let p = Path::new(&s);
        let joined = if p.is_absolute() || p.has_root() {
            if !self.allow_outside {
                return Err(Unresolved::Escape("is an absolute path".into()));
            }
            p.to_path_buf()
        } else {
            base.join(p)
        };
        let norm = if self.allow_outside {
            normalise(&joined).unwrap_or_else(|| joined.clone())
        } else {
            // Lexically inside the root? (Both made absolute first, so that a
            // relative root such as `../assets` compares correctly.)
            let abs = |q: &Path| std::path::absolute(q).ok().and_then(|a| normalise(&a));
            match (abs(&joined), abs(&self.root)) {
                (Some(n), Some(root)) if n.starts_with(&root) => normalise(&joined).unwrap_or(n),
                _ => {
                    return Err(Unresolved::Escape("climbs out of the folder".into()));
                }
            }
        };
        let found = if norm.is_file() {
            norm
        } else if let Some(alt) = case_insensitive_match(&norm) {
            alt
        } else {
            return Err(Unresolved::NotFound(norm));
        };
        if !self.allow_outside {
            // A symbolic link inside the folder may still lead out of it.
            let canon = std::fs::canonicalize(&found).map_err(|_| Unresolved::NotFound(found.clone()))?;
            if let Some(rc) = &self.root_canon {
                if !canon.starts_with(rc) {
                    return Err(Unresolved::Escape(format!(
                        "is a symbolic link to {}, outside the folder",
                        canon.display()
                    )));
                }
            }
        }
        Ok(found)
    }
}

/// Exporters from case-insensitive file systems name `Brick.JPG` as
/// `brick.jpg`: look for the one file of that name in any case.
fn case_insensitive_match(p: &Path) -> Option<PathBuf> {
    let dir = p.parent()?;
    let name = p.file_name()?.to_str()?.to_lowercase();
    let mut hit = None;
    for e in std::fs::read_dir(if dir.as_os_str().is_empty() { Path::new(".") } else { dir }).ok()?.flatten() {
        if e.file_name().to_str().is_some_and(|n| n.to_lowercase() == name) && e.path().is_file() {
            if hit.is_some() {
                return None; // ambiguous
            }
            hit = Some(dir.join(e.file_name()));
        }
    }
    hit
}

fn short(s: &str) -> String {
    if s.chars().count() > 120 {
        format!("{}...", s.chars().take(117).collect::<String>())
    } else {
        s.to_string()
    }
}

/// Running total of bytes read for one scene.
#[derive(Debug)]
pub(crate) struct ByteBudget {
    pub max_file: u64,
    pub max_total: u64,
    pub used: u64,
}

impl ByteBudget {
    fn charge(&mut self, n: u64, path: &Path) -> Result<(), SceneError> {
        if n > self.max_file {
            return Err(SceneError::new(
                SceneErrorKind::TooLarge,
                path,
                format!(
                    "{n} bytes, above the limit of {} bytes per file (SceneOptions::max_file_bytes)",
                    self.max_file
                ),
            ));
        }
        if self.used.saturating_add(n) > self.max_total {
            return Err(SceneError::new(
                SceneErrorKind::TooLarge,
                path,
                format!(
                    "reading it would bring the scene to {} bytes, above the limit of {} (SceneOptions::max_total_bytes)",
                    self.used.saturating_add(n),
                    self.max_total
                ),
            ));
        }
        self.used += n;
        Ok(())
    }

    /// Read a whole file, refusing it (before reading) when above the limits.
    pub(crate) fn read(&mut self, path: &Path) -> Result<Vec<u8>, SceneError> {
        let io_err = |e: std::io::Error| match e.kind() {
            std::io::ErrorKind::NotFound => SceneError::new(SceneErrorKind::NotFound, path, "file not found"),
            _ => SceneError::new(SceneErrorKind::Io, path, e.to_string()).with_source(e),
        };
        let meta = std::fs::metadata(path).map_err(io_err)?;
        if meta.is_dir() {
            return Err(SceneError::new(SceneErrorKind::Io, path, "is a directory, not a file"));
        }
        self.charge(meta.len(), path)?;
        let f = std::fs::File::open(path).map_err(io_err)?;
        let mut buf = Vec::with_capacity(meta.len() as usize);
        // The file may grow between metadata and read: never read past the limit.
        f.take(self.max_file + 1).read_to_end(&mut buf).map_err(io_err)?;
        if buf.len() as u64 > meta.len() {
            let extra = buf.len() as u64 - meta.len();
            self.charge(extra, path)?;
        }
        Ok(buf)
    }

    /// Account for `n` bytes decoded from inside a file (a data URI).
    pub(crate) fn charge_decoded(&mut self, n: u64, path: &Path) -> Result<(), SceneError> {
        self.charge(n, path)
    }
}

/// A parsed `data:` URI.
pub(crate) struct DataUri {
    pub mime: Option<String>,
    pub bytes: Vec<u8>,
}

/// Decode a `data:[<mime>][;base64],<data>` URI; None if `s` is not one.
/// The decoded size is checked against `max` before decoding.
pub(crate) fn data_uri(s: &str, max: u64) -> Option<Result<DataUri, String>> {
    let rest = s.trim().strip_prefix("data:").or_else(|| {
        let t = s.trim();
        (t.len() >= 5 && t[..5].eq_ignore_ascii_case("data:")).then(|| &t[5..])
    })?;
    let Some(comma) = rest.find(',') else {
        return Some(Err("data URI without a comma".into()));
    };
    let (meta, payload) = (&rest[..comma], &rest[comma + 1..]);
    let base64 = meta.ends_with(";base64");
    let mime = meta.trim_end_matches(";base64").split(';').next().filter(|m| !m.is_empty()).map(str::to_string);
    let estimate = if base64 { payload.len() as u64 / 4 * 3 } else { payload.len() as u64 };
    if estimate > max {
        return Some(Err(format!("data URI holds about {estimate} bytes, above the limit of {max} bytes")));
    }
    let bytes = if base64 {
        use base64::Engine;
        let clean: String = payload.chars().filter(|c| !c.is_ascii_whitespace()).collect();
        let engine = base64::engine::GeneralPurpose::new(
            &base64::alphabet::STANDARD,
            base64::engine::GeneralPurposeConfig::new()
                .with_decode_padding_mode(base64::engine::DecodePaddingMode::Indifferent)
                .with_decode_allow_trailing_bits(true),
        );
        match engine.decode(clean.as_bytes()) {
            Ok(b) => b,
            Err(e) => return Some(Err(format!("bad base64 in data URI: {e}"))),
        }
    } else {
        percent_decode(payload).into_bytes()
    };
    Some(Ok(DataUri { mime, bytes }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalise_refuses_climbing_out() {
        assert_eq!(normalise(Path::new("a/b/../c")), Some(PathBuf::from("a/c")));
        assert_eq!(normalise(Path::new("a/../../c")), None);
        assert_eq!(normalise(Path::new("/x/../../y")), Some(PathBuf::from("/y")));
        assert_eq!(normalise(Path::new("./a/./b")), Some(PathBuf::from("a/b")));
    }

    #[test]
    fn schemes_and_percent() {
        assert_eq!(scheme_of("http://x"), Some("http"));
        assert_eq!(scheme_of("C:/x"), None);
        assert_eq!(scheme_of("a.png"), None);
        assert_eq!(percent_decode("a%20b%2"), "a b%2");
        assert_eq!(percent_decode("%41%4a"), "AJ");
    }

    #[test]
    fn data_uris() {
        let d = data_uri("data:application/octet-stream;base64,AAECAw==", 100).unwrap().unwrap();
        assert_eq!(d.bytes, vec![0, 1, 2, 3]);
        assert_eq!(d.mime.as_deref(), Some("application/octet-stream"));
        assert!(data_uri("a.bin", 100).is_none());
        assert!(data_uri("data:;base64,!!!!", 100).unwrap().is_err());
        assert!(data_uri(&format!("data:;base64,{}", "A".repeat(400)), 100).unwrap().is_err());
        assert_eq!(data_uri("data:,a%20b", 100).unwrap().unwrap().bytes, b"a b");
    }
}
