//! Reading the user's files with a cap on their size.
//!
//! Every file riskrl reads comes from someone else: a cell or measures file, a URDF
//! from a vendor, meshes, a CSV exported by a robot program. Each is read through
//! [`read_capped`], which refuses anything that is not a regular file before opening it
//! (`/dev/zero` would be read until memory runs out, a FIFO would block for ever) and
//! never reads more than the cap, even when the file grows while it is read.

use std::io::Read;
use std::path::Path;

/// Cell and measures files larger than this are refused unread: no honest one comes
/// near it, and a YAML parser given a huge crafted file can take minutes.
pub const MAX_YAML_BYTES: u64 = 4 * 1024 * 1024;

/// URDF files larger than this are refused unread. Real robot descriptions are tens
/// of kilobytes (the UR5e's is 30 KB, a dual-arm system with grippers a few hundred).
pub const MAX_URDF_BYTES: u64 = 16 * 1024 * 1024;

/// Trajectory CSV files larger than this are refused unread: 16 MB holds some 200 000
/// rows of a seven-joint program, far over the waypoint budget.
pub const MAX_CSV_BYTES: u64 = 16 * 1024 * 1024;

/// The bytes of `path`, described to the user as `what` ("URDF", "mesh", ...).
///
/// Refuses, in plain words, a path that is missing, is not a regular file (a folder,
/// a device, a FIFO, a socket), or is larger than `max_bytes`.
pub fn read_capped(path: &Path, what: &str, max_bytes: u64) -> Result<Vec<u8>, String> {
    let len = regular_file_len(path, what)?;
    if len > max_bytes {
        return Err(format!("the {what} {} is {len} bytes, over the limit of {max_bytes}", path.display()));
    }
    let file = std::fs::File::open(path)
        .map_err(|e| format!("cannot read the {what} {}: {}", path.display(), plain_io_error(&e)))?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(max_bytes.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read the {what} {}: {}", path.display(), plain_io_error(&e)))?;
    if bytes.len() as u64 > max_bytes {
        return Err(format!(
            "the {what} {} grew over the limit of {max_bytes} bytes while it was read",
            path.display()
        ));
    }
    Ok(bytes)
}

/// The size of `path` in bytes, refusing in plain words a path that is missing or is
/// not a regular file (a folder, a device, a FIFO, a socket).
pub fn regular_file_len(path: &Path, what: &str) -> Result<u64, String> {
    // `metadata` follows symbolic links: a link to /dev/zero is a device here too.
    let meta = std::fs::metadata(path)
        .map_err(|e| format!("cannot read the {what} {}: {}", path.display(), plain_io_error(&e)))?;
    if !meta.is_file() {
        let kind = if meta.is_dir() { "a folder" } else { "not a regular file (a device, a pipe or a socket)" };
        return Err(format!("the {what} {} is {kind}; give the path of a file", path.display()));
    }
    Ok(meta.len())
}

/// The text of `path` as UTF-8 without a leading byte-order mark, read as
/// [`read_capped`] reads it.
pub fn read_capped_text(path: &Path, what: &str, max_bytes: u64) -> Result<String, String> {
    let bytes = read_capped(path, what, max_bytes)?;
    let mut text = String::from_utf8(bytes).map_err(|e| {
        format!("the {what} {} is not UTF-8 text (byte {})", path.display(), e.utf8_error().valid_up_to())
    })?;
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    Ok(text)
}

/// XML elements nested deeper than this are refused before any parser builds a tree:
/// URDFs nest about 6 deep and COLLADA files about 12, while the recursive parsers
/// behind urdf-rs overflow the stack some 20 000 elements down.
pub const MAX_XML_DEPTH: usize = 256;

/// An element of an XML file as [`walk_xml`] meets it.
pub struct XmlTag<'a> {
    /// The element name as written, prefix included (`xacro:macro`).
    pub name: &'a str,
    /// 0 for the root element.
    pub depth: usize,
    /// Byte offset of the tag in the text (see [`line_of`]).
    pub offset: usize,
    /// Attribute names and values (entity references resolved).
    pub attributes: Vec<(&'a str, String)>,
}

impl XmlTag<'_> {
    pub fn attribute(&self, name: &str) -> Option<&str> {
        self.attributes.iter().find(|(k, _)| *k == name).map(|(_, v)| v.as_str())
    }
}

/// What [`walk_xml`] hands its visitor, in document order.
pub enum XmlStep<'a> {
    Open(XmlTag<'a>),
    /// Character data inside the innermost open element.
    Text(&'a str),
    /// The end of the element opened at `depth` (also right after an empty `<x/>`).
    Close {
        depth: usize,
    },
}

/// Streams the elements of the XML `text` (the user's `what` at `path`) to `visit`
/// without building a tree, refusing in plain words what no honest file holds: a NUL
/// byte, nesting deeper than [`MAX_XML_DEPTH`], a second root element, malformed XML.
/// Comments are skipped. The visitor may refuse too; its message is passed on.
pub fn walk_xml<E: From<String>>(
    text: &str,
    what: &str,
    path: &Path,
    mut visit: impl FnMut(XmlStep<'_>) -> Result<(), E>,
) -> Result<(), E> {
    if let Some(at) = text.find('\0') {
        return Err(format!(
            "the {what} {} holds a NUL byte (line {}): it is not a text file",
            path.display(),
            line_of(text, at)
        )
        .into());
    }
    let mut reader = quick_xml::Reader::from_str(text);
    let mut depth: usize = 0;
    let mut seen_root = false;
    loop {
        let offset = reader.buffer_position() as usize;
        let malformed = |e: &dyn std::fmt::Display| {
            let detail = e.to_string().replace('\n', " ");
            format!(
                "the {what} {} is not well-formed XML (line {}): {}",
                path.display(),
                line_of(text, offset),
                clip(&detail)
            )
        };
        let event = reader.read_event().map_err(|e| malformed(&e))?;
        let (tag, empty) = match event {
            quick_xml::events::Event::Start(tag) => (tag, false),
            quick_xml::events::Event::Empty(tag) => (tag, true),
            quick_xml::events::Event::End(_) => {
                // quick-xml refuses an unmatched end tag, so depth is never 0 here.
                depth = depth.saturating_sub(1);
                visit(XmlStep::Close { depth })?;
                continue;
            }
            quick_xml::events::Event::Text(t) => {
                visit(XmlStep::Text(&t.decode().map_err(|e| malformed(&e))?))?;
                continue;
            }
            quick_xml::events::Event::Eof => break,
            _ => continue,
        };
        let name = std::str::from_utf8(tag.name().into_inner()).map_err(|e| malformed(&e))?;
        if depth == 0 && seen_root {
            return Err(format!(
                "the {what} {} has a second root element <{name}> (line {}); an XML file has exactly one",
                path.display(),
                line_of(text, offset)
            )
            .into());
        }
        if depth >= MAX_XML_DEPTH {
            return Err(format!(
                "the {what} {} has elements nested deeper than {MAX_XML_DEPTH} (line {}); no honest file comes near that",
                path.display(),
                line_of(text, offset)
            )
            .into());
        }
        seen_root = true;
        let mut attributes = Vec::new();
        for a in tag.attributes() {
            let a = a.map_err(|e| malformed(&e))?;
            let key = std::str::from_utf8(a.key.into_inner()).map_err(|e| malformed(&e))?;
            attributes.push((key, a.unescape_value().map_err(|e| malformed(&e))?.into_owned()));
        }
        visit(XmlStep::Open(XmlTag { name, depth, offset, attributes }))?;
        if empty {
            visit(XmlStep::Close { depth })?;
        } else {
            depth += 1;
        }
    }
    if !seen_root {
        return Err(format!("the {what} {} holds no XML element", path.display()).into());
    }
    Ok(())
}

/// The 1-based line of byte `offset` in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// At most 80 characters of `s`, for quoting the user's input in a one-line message.
pub fn clip(s: &str) -> String {
    match s.char_indices().nth(80) {
        Some((at, _)) => format!("{}...", &s[..at]),
        None => s.to_string(),
    }
}

/// An I/O error in words, without Rust's `(os error 2)` suffix.
pub fn plain_io_error(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => {
            let s = e.to_string();
            match s.find(" (os error") {
                Some(i) => s[..i].to_string(),
                None => s,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_devices_folders_and_oversized_files() {
        let dev = read_capped(Path::new("/dev/zero"), "URDF", 1024).unwrap_err();
        assert!(dev.contains("not a regular file"), "{dev}");
        let dir = read_capped(Path::new("/tmp"), "URDF", 1024).unwrap_err();
        assert!(dir.contains("a folder"), "{dir}");
        let missing = read_capped(Path::new("/nonexistent/x.urdf"), "URDF", 1024).unwrap_err();
        assert!(missing.contains("no such file") && !missing.contains("os error"), "{missing}");
        let path = std::env::temp_dir().join(format!("riskrl-files-{}.txt", std::process::id()));
        std::fs::write(&path, "\u{feff}time,a\n").unwrap();
        assert_eq!(read_capped_text(&path, "CSV", 1024).unwrap(), "time,a\n");
        let big = read_capped(&path, "CSV", 4).unwrap_err();
        assert!(big.contains("over the limit of 4"), "{big}");
        std::fs::remove_file(&path).unwrap();
    }

    fn walk(text: &str) -> Result<Vec<String>, String> {
        let mut names = Vec::new();
        walk_xml(text, "URDF", Path::new("r.urdf"), |step| -> Result<(), String> {
            if let XmlStep::Open(tag) = step {
                names.push(format!("{}@{}", tag.name, tag.depth));
            }
            Ok(())
        })?;
        Ok(names)
    }

    #[test]
    fn xml_walk_skips_comments_and_refuses_nul_depth_and_second_roots() {
        let names = walk("<?xml version=\"1.0\"?><!-- <xacro:macro> --><robot><link name=\"a\"/></robot>").unwrap();
        assert_eq!(names, ["robot@0", "link@1"]);
        let nul = walk("<robot>\n\0</robot>").unwrap_err();
        assert!(nul.contains("NUL byte (line 2)"), "{nul}");
        let deep = walk(&"<a>".repeat(MAX_XML_DEPTH + 1)).unwrap_err();
        assert!(deep.contains("nested deeper than 256"), "{deep}");
        assert!(walk(&format!("{}{}", "<a>".repeat(MAX_XML_DEPTH), "</a>".repeat(MAX_XML_DEPTH))).is_ok());
        let two = walk("<robot/>\n<robot/>").unwrap_err();
        assert!(two.contains("second root element <robot> (line 2)"), "{two}");
        let bad = walk("<robot><link></robot>").unwrap_err();
        assert!(bad.contains("not well-formed") && !bad.contains('\n'), "{bad}");
        assert!(walk("just text").unwrap_err().contains("no XML element"));
    }
}
