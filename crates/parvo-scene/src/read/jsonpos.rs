//! Where a JSON path (`meshes[0].primitives[1].attributes["POSITION"]`) is in
//! the JSON text, so that errors in glTF files can name a line. A small
//! non-recursive scanner over already-parsed (so well-formed) JSON.

#[derive(Debug, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn parse_path(path: &str) -> Vec<Seg> {
    let path = path.split(" = ").next().unwrap_or("");
    let b = path.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let mut word = String::new();
    while i < b.len() {
        match b[i] {
            b'.' => {
                if !word.is_empty() {
                    out.push(Seg::Key(std::mem::take(&mut word)));
                }
                i += 1;
            }
            b'[' => {
                if !word.is_empty() {
                    out.push(Seg::Key(std::mem::take(&mut word)));
                }
                let end = path[i..].find(']').map_or(b.len(), |e| i + e);
                let inner = &path[i + 1..end.min(b.len())];
                if let Some(k) = inner.strip_prefix('"').and_then(|s| s.strip_suffix('"')) {
                    out.push(Seg::Key(k.to_string()));
                } else if let Ok(n) = inner.parse() {
                    out.push(Seg::Index(n));
                }
                i = end + 1;
            }
            c => {
                word.push(c as char);
                i += 1;
            }
        }
    }
    if !word.is_empty() {
        out.push(Seg::Key(word));
    }
    out
}

fn skip_ws(b: &[u8], mut i: usize) -> usize {
    while i < b.len() && matches!(b[i], b' ' | b'\t' | b'\n' | b'\r') {
        i += 1;
    }
    i
}

/// End of the string starting at `i` (b[i] == '"'): index after the closing quote.
fn skip_string(b: &[u8], mut i: usize) -> usize {
    i += 1;
    while i < b.len() {
        match b[i] {
            b'\\' => i += 2,
            b'"' => return i + 1,
            _ => i += 1,
        }
    }
    b.len()
}

/// End of the value starting at `i`.
fn skip_value(b: &[u8], i: usize) -> usize {
    let mut i = skip_ws(b, i);
    if i >= b.len() {
        return i;
    }
    match b[i] {
        b'"' => skip_string(b, i),
        b'{' | b'[' => {
            let mut depth = 0usize;
            while i < b.len() {
                match b[i] {
                    b'"' => {
                        i = skip_string(b, i);
                        continue;
                    }
                    b'{' | b'[' => depth += 1,
                    b'}' | b']' => {
                        depth -= 1;
                        if depth == 0 {
                            return i + 1;
                        }
                    }
                    _ => {}
                }
                i += 1;
            }
            i
        }
        _ => {
            while i < b.len() && !matches!(b[i], b',' | b'}' | b']') {
                i += 1;
            }
            i
        }
    }
}

fn string_at(b: &[u8], i: usize) -> (String, usize) {
    let end = skip_string(b, i);
    let raw = &b[i + 1..end.saturating_sub(1).max(i + 1)];
    (String::from_utf8_lossy(raw).into_owned(), end)
}

/// Start of the next member or element of the object or array whose closing
/// byte is `close`, from `i` on (past the separating commas); None at its end.
fn next_item(b: &[u8], mut i: usize, close: u8) -> Option<usize> {
    loop {
        i = skip_ws(b, i);
        if i >= b.len() || b[i] == close {
            return None;
        }
        if b[i] != b',' {
            return Some(i);
        }
        i += 1;
    }
}

/// In the object starting at `pos`: where member `k`'s key and its value start.
fn member(b: &[u8], pos: usize, k: &str) -> Option<(usize, usize)> {
    let mut i = pos + 1;
    while let Some(key_at) = next_item(b, i, b'}') {
        if b[key_at] != b'"' {
            return None;
        }
        let (key, after) = string_at(b, key_at);
        i = skip_ws(b, after);
        if i < b.len() && b[i] == b':' {
            i += 1;
        }
        if key == k {
            return Some((key_at, skip_ws(b, i)));
        }
        i = skip_value(b, i);
    }
    None
}

/// In the array starting at `pos`: where element `n` starts.
fn element(b: &[u8], pos: usize, n: usize) -> Option<usize> {
    let mut i = pos + 1;
    let mut k = 0;
    while let Some(at) = next_item(b, i, b']') {
        if k == n {
            return Some(at);
        }
        i = skip_value(b, at);
        k += 1;
    }
    None
}

/// Byte offset of the value (or the deepest part of the path found) in `text`.
pub(crate) fn find(text: &str, path: &str) -> Option<usize> {
    let b = text.as_bytes();
    let mut pos = skip_ws(b, 0);
    let mut found = None;
    for seg in parse_path(path) {
        pos = skip_ws(b, pos);
        if pos >= b.len() {
            break;
        }
        // Where the segment's key (an element: the value itself) and its value start.
        let hit = match (seg, b[pos]) {
            (Seg::Key(k), b'{') => member(b, pos, &k),
            (Seg::Index(n), b'[') => element(b, pos, n).map(|v| (v, v)),
            _ => None,
        };
        let Some((at, v)) = hit else { break };
        found = Some(at);
        pos = v;
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_parse() {
        assert_eq!(
            parse_path("meshes[0].primitives[1].attributes[\"POSITION\"]"),
            vec![
                Seg::Key("meshes".into()),
                Seg::Index(0),
                Seg::Key("primitives".into()),
                Seg::Index(1),
                Seg::Key("attributes".into()),
                Seg::Key("POSITION".into())
            ]
        );
    }

    #[test]
    fn finds_nested_values() {
        let t = "{\n \"a\": {\"x\": [1, {\"s\": \"]}\"}]},\n \"meshes\": [\n  {\"p\": 1},\n  {\"primitives\": [{\"indices\": 7}]}\n ]\n}";
        let at = find(t, "meshes[1].primitives[0].indices").unwrap();
        assert!(t[at..].starts_with("\"indices\""), "{}", &t[at..]);
        let (l, _) = super::super::error::line_col(t, at);
        assert_eq!(l, 5);
        // A missing part: the deepest found.
        let at = find(t, "meshes[7]").unwrap();
        assert!(t[at..].starts_with("\"meshes\""));
        assert_eq!(find(t, "nothing"), None);
    }
}
