//! Bounds-checked access to the blocks of an MDF4 file: every read checks the offset and length
//! against the file before touching or allocating anything, and every chain of links is followed
//! with a visited set, so a corrupt file yields one error naming the block and its offset.

use std::collections::HashSet;

use crate::data::DataError;

/// One block: its two-letter id (`b"CN"` for `##CN`), where it starts, its links and its data
/// section (everything after the links, up to the block's length).
pub(super) struct Block<'a> {
    pub id: [u8; 2],
    pub at: u64,
    pub links: Vec<u64>,
    pub data: &'a [u8],
}

impl Block<'_> {
    /// Link `i`, or 0 (nil) when the block has fewer links (older versions have fewer).
    pub fn link(&self, i: usize) -> u64 {
        self.links.get(i).copied().unwrap_or(0)
    }

    pub fn tag(&self) -> String {
        format!("##{}", String::from_utf8_lossy(&self.id))
    }
}

/// Little-endian field readers over a block's data section; a field past its end reads as zero
/// only where the format lets older versions omit it, so callers check `data.len()` first.
pub(super) fn u8_at(d: &[u8], i: usize) -> u8 {
    d.get(i).copied().unwrap_or(0)
}

pub(super) fn u16_at(d: &[u8], i: usize) -> u16 {
    d.get(i..i + 2).map_or(0, |b| u16::from_le_bytes([b[0], b[1]]))
}

pub(super) fn u32_at(d: &[u8], i: usize) -> u32 {
    d.get(i..i + 4).map_or(0, |b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
}

pub(super) fn u64_at(d: &[u8], i: usize) -> u64 {
    d.get(i..i + 8).map_or(0, |b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
}

pub(super) fn f64_at(d: &[u8], i: usize) -> f64 {
    f64::from_bits(u64_at(d, i))
}

/// The whole file and its label, for messages.
pub(super) struct Mdf<'a> {
    pub bytes: &'a [u8],
    pub source: &'a str,
}

impl<'a> Mdf<'a> {
    pub fn error(&self, message: impl Into<String>) -> DataError {
        DataError::in_file(self.source, message.into())
    }

    /// An error about the block at `at` (`tag` such as `##CN`).
    pub fn block_error(&self, tag: &str, at: u64, message: impl std::fmt::Display) -> DataError {
        self.error(format!("MDF block {tag} at offset {at}: {message}"))
    }

    /// Reads the block that `from`'s link `what` points to, which must be one of `expect`.
    pub fn follow(&self, from: &Block, what: &str, at: u64, expect: &[&[u8; 2]]) -> Result<Block<'a>, DataError> {
        if at >= self.bytes.len() as u64 {
            return Err(self.block_error(
                &from.tag(),
                from.at,
                format!("its link to {what} points to offset {at}, outside the file of {} bytes", self.bytes.len()),
            ));
        }
        self.block(at, what, expect)
    }

    /// Reads and checks the block header at `at`: `##XX` id among `expect`, a length that covers
    /// its links and stays inside the file.
    pub fn block(&self, at: u64, what: &str, expect: &[&[u8; 2]]) -> Result<Block<'a>, DataError> {
        let len = self.bytes.len() as u64;
        let fail = |m: String| self.error(format!("MDF block at offset {at} ({what}): {m}"));
        if at.checked_add(24).is_none_or(|end| end > len) {
            return Err(fail(format!("the 24-byte block header runs past the end of the file ({len} bytes)")));
        }
        let start = at as usize;
        let head = &self.bytes[start..start + 24];
        if &head[0..2] != b"##" {
            return Err(fail(format!("expected a block id such as ##{}, found bytes {:02X?}", show(expect), &head[0..4])));
        }
        let id = [head[2], head[3]];
        let tag = format!("##{}", String::from_utf8_lossy(&id));
        if !expect.iter().any(|e| **e == id) {
            return Err(self.block_error(&tag, at, format!("expected ##{} here ({what})", show(expect))));
        }
        let length = u64_at(head, 8);
        let link_count = u64_at(head, 16);
        if length < 24 || at.checked_add(length).is_none_or(|end| end > len) {
            return Err(self.block_error(&tag, at, format!("its length {length} runs past the end of the file ({len} bytes)")));
        }
        if link_count > (length - 24) / 8 {
            return Err(self.block_error(&tag, at, format!("{link_count} links do not fit in its length of {length} bytes")));
        }
        let links_end = start + 24 + 8 * link_count as usize;
        let links = self.bytes[start + 24..links_end].chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
        Ok(Block { id, at, links, data: &self.bytes[links_end..start + length as usize] })
    }

    /// Text of a TX or MD block (an MD block's XML is returned whole), or "" for a nil link.
    pub fn text(&self, from: &Block, what: &str, at: u64) -> Result<String, DataError> {
        if at == 0 {
            return Ok(String::new());
        }
        let b = self.follow(from, what, at, &[b"TX", b"MD"])?;
        let end = b.data.iter().position(|&c| c == 0).unwrap_or(b.data.len());
        Ok(String::from_utf8_lossy(&b.data[..end]).trim().to_string())
    }

    /// Plain text of a TX block, or the `<TX>` element of an MD block's XML.
    pub fn plain_text(&self, from: &Block, what: &str, at: u64) -> Result<String, DataError> {
        let t = self.text(from, what, at)?;
        Ok(if t.starts_with('<') { xml_element(&t, "TX").unwrap_or_default() } else { t })
    }

    /// Follows a `next` chain starting at `first` (link index `next` in each block), returning
    /// every block; a chain that comes back to a block it passed is an error, so it cannot loop.
    pub fn chain(&self, from: &Block, what: &str, first: u64, expect: &[u8; 2], next: usize) -> Result<Vec<Block<'a>>, DataError> {
        let mut out: Vec<Block<'a>> = Vec::new();
        let mut seen = HashSet::new();
        let mut at = first;
        while at != 0 {
            if !seen.insert(at) {
                let last = out.last().unwrap_or(from);
                return Err(self.block_error(
                    &last.tag(),
                    last.at,
                    format!("its link to the next {what} goes back to offset {at}: the chain loops"),
                ));
            }
            let b = match out.last() {
                Some(prev) => self.follow(prev, &format!("the next {what}"), at, &[expect])?,
                None => self.follow(from, &format!("the first {what}"), at, &[expect])?,
            };
            at = b.link(next);
            out.push(b);
        }
        Ok(out)
    }
}

fn show(expect: &[&[u8; 2]]) -> String {
    expect.iter().map(|e| String::from_utf8_lossy(*e).into_owned()).collect::<Vec<_>>().join(" or ##")
}

/// Content of the first `<tag>...</tag>` (or "" for `<tag/>`) in `xml`, entities decoded.
pub(super) fn xml_element(xml: &str, tag: &str) -> Option<String> {
    let open = format!("<{tag}");
    let mut from = 0;
    while let Some(i) = xml[from..].find(&open) {
        let s = from + i + open.len();
        let rest = &xml[s..];
        // `<TXfoo` is another element.
        match rest.chars().next() {
            Some('>') | Some(' ') | Some('/') | Some('\n') | Some('\t') | Some('\r') => {}
            _ => {
                from = s;
                continue;
            }
        }
        let gt = rest.find('>')?;
        if rest[..gt].ends_with('/') {
            return Some(String::new());
        }
        let body = &rest[gt + 1..];
        let close = format!("</{tag}>");
        let end = body.find(&close)?;
        return Some(unescape(body[..end].trim()));
    }
    None
}

/// Every `<e name="KEY">VALUE</e>` of an MD block's `common_properties`.
pub(super) fn xml_properties(xml: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = xml;
    while let Some(i) = rest.find("<e ") {
        rest = &rest[i + 3..];
        let Some(gt) = rest.find('>') else { break };
        let attrs = &rest[..gt];
        let name = attrs.split("name=\"").nth(1).and_then(|s| s.split('"').next()).map(unescape);
        if attrs.ends_with('/') {
            rest = &rest[gt..];
            continue;
        }
        let Some(end) = rest[gt..].find("</e>") else { break };
        if let Some(name) = name {
            out.push((name, unescape(rest[gt + 1..gt + end].trim())));
        }
        rest = &rest[gt + end..];
    }
    out
}

fn unescape(s: &str) -> String {
    if !s.contains('&') {
        return s.to_string();
    }
    s.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&apos;", "'").replace("&amp;", "&")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_helpers_read_what_asammdf_writes() {
        let xml = "<HDcomment>\n<TX/>\n<common_properties>\n<e name=\"author\">A &amp; B</e>\n<e name=\"x\"/>\n</common_properties>\n</HDcomment>";
        assert_eq!(xml_element(xml, "TX").as_deref(), Some(""));
        assert_eq!(xml_properties(xml), vec![("author".to_string(), "A & B".to_string())]);
        assert_eq!(xml_element("<CNcomment><TXT>no</TXT><TX> yes </TX></CNcomment>", "TX").as_deref(), Some("yes"));
    }

    #[test]
    fn a_block_is_checked_against_the_file() {
        let mut bytes = vec![0u8; 64];
        bytes.extend_from_slice(b"##TX\0\0\0\0");
        bytes.extend_from_slice(&32u64.to_le_bytes());
        bytes.extend_from_slice(&0u64.to_le_bytes());
        bytes.extend_from_slice(b"hello\0\0\0");
        let f = Mdf { bytes: &bytes, source: "t.mf4" };
        assert_eq!(f.block(64, "a text", &[b"TX"]).unwrap().data, b"hello\0\0\0");
        let e = f.block(64, "a channel", &[b"CN"]).err().unwrap().to_string();
        assert!(e.contains("##TX at offset 64") && e.contains("expected ##CN"), "{e}");
        bytes[72] = 200; // length past the end
        let f = Mdf { bytes: &bytes, source: "t.mf4" };
        let e = f.block(64, "a text", &[b"TX"]).err().unwrap().to_string();
        assert!(e.starts_with("t.mf4: MDF block ##TX at offset 64: its length 200 runs past"), "{e}");
        let e = f.block(60, "a text", &[b"TX"]).err().unwrap().to_string();
        assert!(e.contains("offset 60") && e.contains("expected a block id"), "{e}");
    }
}
