//! URDF text read safely: its nesting depth scanned before the recursive XML parser sees it.

use crate::error::{Error, Result};

/// Parses URDF text (its nesting depth checked first); `source_name` names it in errors.
pub(crate) fn parse_urdf(text: &str, source_name: &str) -> Result<urdf_rs::Robot> {
    check_xml_depth(text, source_name)?;
    urdf_rs::read_from_string(text).map_err(|e| Error::Parse {
        source_name: source_name.to_string(),
        message: format!("not a URDF robot description: {e}"),
    })
}

/// Deepest nesting of XML elements read from a URDF. A robot description nests a handful of
/// levels (robot, link, visual, geometry, mesh; a vendor's plugin block a few more); the XML
/// parser behind urdf-rs recurses once per level, so deeper text is refused before it parses.
pub const MAX_URDF_DEPTH: usize = 64;

/// Refuses URDF text whose elements nest deeper than [`MAX_URDF_DEPTH`], by a scan of its tags
/// (comments, CDATA sections, processing instructions and declarations skipped). Malformed text
/// is left to the parser to report.
pub(super) fn check_xml_depth(text: &str, source_name: &str) -> Result<()> {
    let bytes = text.as_bytes();
    let skip_past = |from: usize, end: &[u8]| -> usize {
        bytes[from..]
            .windows(end.len())
            .position(|w| w == end)
            .map_or(bytes.len(), |p| from + p + end.len())
    };
    let mut depth = 0usize;
    let mut i = 0;
    while let Some(offset) = bytes[i..].iter().position(|&b| b == b'<') {
        let at = i + offset;
        let rest = &bytes[at..];
        if rest.starts_with(b"<!--") {
            i = skip_past(at + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = skip_past(at + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = skip_past(at + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            // A declaration (DOCTYPE): up to the first '>' outside its bracketed internal subset.
            let mut brackets = 0usize;
            let end = rest.iter().skip(2).position(|&b| {
                match b {
                    b'[' => brackets += 1,
                    b']' => brackets = brackets.saturating_sub(1),
                    b'>' if brackets == 0 => return true,
                    _ => {}
                }
                false
            });
            i = end.map_or(bytes.len(), |p| at + 2 + p + 1);
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = skip_past(at + 2, b">");
        } else {
            // An opening tag: its end is the first '>' outside quoted attribute values.
            let mut quote = None;
            let mut end = None;
            for (k, &b) in rest.iter().enumerate().skip(1) {
                match quote {
                    Some(q) if b == q => quote = None,
                    Some(_) => {}
                    None if b == b'"' || b == b'\'' => quote = Some(b),
                    None if b == b'>' => {
                        end = Some(k);
                        break;
                    }
                    None => {}
                }
            }
            let Some(end) = end else { break };
            if rest[end - 1] != b'/' {
                depth += 1;
                if depth > MAX_URDF_DEPTH {
                    return Err(Error::Parse {
                        source_name: source_name.to_string(),
                        message: format!(
                            "XML elements nested more than {MAX_URDF_DEPTH} levels deep (line {}); \
                             a robot description needs far fewer",
                            text[..at].matches('\n').count() + 1
                        ),
                    });
                }
            }
            i = at + end + 1;
        }
        if i >= bytes.len() {
            break;
        }
    }
    Ok(())
}
