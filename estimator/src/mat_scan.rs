//! A structural walk over the bytes of a MAT v5 file ([`scan`]), run before the
//! `matfile` reader so that damaged and crafted files become errors ([`Problem`])
//! instead of a silently shortened variable list or a panic inside the reader.
//!
//! It checks only what the reader gets wrong: that every top-level element fits in
//! the file (the reader stops without a word at the first one that does not), that
//! every sub-element of an uncompressed matrix fits in its matrix, and that a
//! numeric matrix's dimensions are >= 0 with a product that fits an `i32` (the
//! reader multiplies them in `i32` and panics on overflow in debug builds). It
//! decodes no values, and it cannot look inside compressed elements (there is no
//! inflater here): for those the caller catches the reader's panic.
//!
//! Layout (MathWorks, "MAT-File Format", Level 5, ch. 1): a 128-byte header that
//! ends in the version (0x0100) and the endian indicator (`IM` little-endian, `MI`
//! big-endian); then data elements, each an 8-byte tag (u32 type, u32 byte count)
//! and its payload, padded to a multiple of 8 bytes except for `miCOMPRESSED` (15).
//! A tag whose upper 16 bits are non-zero is the small format: u16 type, u16 byte
//! count (at most 4) and the data, 8 bytes in all. An `miMATRIX` (14) payload is a
//! sequence of such sub-elements: array flags (`miUINT32`, class in the low byte),
//! dimensions (`miINT32`), name (`miINT8`), then the data.

use crate::mat_v5::{
    HEADER_BYTES, MI_COMPRESSED, MI_INT8, MI_INT32, MI_MATRIX, MI_UINT32, MX_SPARSE_CLASS,
    TAG_BYTES,
};

/// What is wrong with a file whose header is a valid MAT v5 header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Problem {
    /// The file ends inside top-level element `element` (1-based).
    Truncated {
        /// 1-based number of the element (variable) the file ends in.
        element: usize,
        /// Byte offset of that element's tag.
        offset: u64,
        /// Bytes the element needs from `offset` (tag and payload).
        needed: u64,
        /// Bytes the file has from `offset`.
        available: u64,
    },
    /// An element's structure is impossible; `message` says what, naming the element.
    Corrupt(String),
}

/// Walks the elements of `bytes`, compressed ones inflated. A file without a valid MAT v5
/// header passes (the reader rejects it with its own error); so does a compressed element
/// that does not inflate (the reader says so too).
pub(crate) fn scan(bytes: &[u8]) -> Result<(), Problem> {
    let Some(little_endian) = v5_endianness(bytes) else {
        return Ok(());
    };
    scan_elements(bytes, HEADER_BYTES, &mut 1, little_endian)
}

/// Largest inflated size of one compressed element the walk looks into [bytes]: beyond
/// it, the reader's own limits apply.
const MAX_INFLATED_BYTES: u64 = 1 << 31;

/// Walks the elements of `bytes` from `offset` on, numbering them from `*element`.
fn scan_elements(
    bytes: &[u8],
    mut offset: usize,
    element: &mut usize,
    little_endian: bool,
) -> Result<(), Problem> {
    while offset < bytes.len() {
        let element_now = *element;
        let available = bytes.len() - offset;
        let truncated = |needed: u64| Problem::Truncated {
            element: element_now,
            offset: offset as u64,
            needed,
            available: available as u64,
        };
        let Some(tag) = Tag::read(&bytes[offset..], little_endian) else {
            // Fewer than 8 bytes left: zeros are end padding, anything else a cut tag.
            if bytes[offset..].iter().all(|&b| b == 0) {
                break;
            }
            return Err(truncated(TAG_BYTES as u64));
        };
        let needed = tag.total_bytes();
        if needed > available as u64 {
            return Err(truncated(needed));
        }
        let payload = &bytes[offset..offset + needed as usize];
        let payload = tag.payload(payload);
        if tag.data_type == MI_MATRIX && !tag.small {
            check_matrix(payload, element_now, little_endian)?;
        }
        if tag.data_type == MI_COMPRESSED && !tag.small {
            // The inflated bytes are elements of their own (one variable, usually).
            if let Some(inflated) = inflate(payload) {
                scan_elements(&inflated, 0, element, little_endian)?;
                *element -= 1;
            }
        }
        let padding = if tag.data_type == MI_COMPRESSED {
            0
        } else {
            tag.padding()
        };
        offset += (needed + padding).min(available as u64) as usize;
        *element += 1;
    }
    Ok(())
}

/// The zlib stream `payload` inflated, or `None` when it does not inflate (or inflates
/// beyond [`MAX_INFLATED_BYTES`]).
fn inflate(payload: &[u8]) -> Option<Vec<u8>> {
    use std::io::Read as _;
    let decoder = libflate::zlib::Decoder::new(payload).ok()?;
    let mut inflated = Vec::new();
    decoder
        .take(MAX_INFLATED_BYTES)
        .read_to_end(&mut inflated)
        .ok()?;
    Some(inflated)
}

/// Array classes the reader skips without reading their sub-elements:
/// cell, struct, object, char.
const SKIPPED_CLASSES: std::ops::RangeInclusive<u32> = 1..=4;

/// `Some(little_endian)` when `bytes` starts with a MAT v5 header (version 0x0100).
fn v5_endianness(bytes: &[u8]) -> Option<bool> {
    let indicator = bytes.get(126..HEADER_BYTES)?;
    let little_endian = match indicator {
        b"IM" => true,
        b"MI" => false,
        _ => return None,
    };
    let version = [bytes[124], bytes[125]];
    let version = if little_endian {
        u16::from_le_bytes(version)
    } else {
        u16::from_be_bytes(version)
    };
    (version == 0x0100).then_some(little_endian)
}

/// One element tag, long or small format.
#[derive(Debug, Clone, Copy)]
struct Tag {
    data_type: u32,
    /// Payload bytes.
    size: u32,
    small: bool,
}

impl Tag {
    /// The tag at the start of `bytes`; `None` when fewer than 8 bytes are left.
    fn read(bytes: &[u8], little_endian: bool) -> Option<Tag> {
        let first = read_u32(bytes, 0, little_endian)?;
        let second = read_u32(bytes, 4, little_endian)?;
        Some(if first >> 16 != 0 {
            Tag {
                data_type: first & 0xFFFF,
                size: first >> 16,
                small: true,
            }
        } else {
            Tag {
                data_type: first,
                size: second,
                small: false,
            }
        })
    }

    /// Tag plus payload (a small element is always 8 bytes).
    fn total_bytes(&self) -> u64 {
        if self.small {
            TAG_BYTES as u64
        } else {
            TAG_BYTES as u64 + u64::from(self.size)
        }
    }

    /// Padding after the payload up to a multiple of 8 (none for small elements).
    fn padding(&self) -> u64 {
        if self.small {
            0
        } else {
            (8 - u64::from(self.size) % 8) % 8
        }
    }

    /// The payload, given the bytes that start with this tag (small: at most 4 bytes).
    fn payload<'a>(&self, bytes: &'a [u8]) -> &'a [u8] {
        if self.small {
            &bytes[4..4 + (self.size as usize).min(4)]
        } else {
            &bytes[TAG_BYTES..TAG_BYTES + self.size as usize]
        }
    }
}

fn read_u32(bytes: &[u8], at: usize, little_endian: bool) -> Option<u32> {
    let word: [u8; 4] = bytes.get(at..at + 4)?.try_into().ok()?;
    Some(if little_endian {
        u32::from_le_bytes(word)
    } else {
        u32::from_be_bytes(word)
    })
}

/// The sub-elements of one uncompressed `miMATRIX` payload: each must fit, and a
/// numeric matrix's dimensions must be usable.
fn check_matrix(payload: &[u8], element: usize, little_endian: bool) -> Result<(), Problem> {
    let subs = sub_elements(payload, element, little_endian)?;
    let Some(&(MI_UINT32, flags)) = subs.first() else {
        return Ok(()); // not a matrix the reader accepts; it says so itself
    };
    let Some(class) = read_u32(flags, 0, little_endian).map(|word| word & 0xFF) else {
        return Ok(());
    };
    if SKIPPED_CLASSES.contains(&class) {
        return Ok(());
    }
    let Some(&(MI_INT32, dims_bytes)) = subs.get(1) else {
        return Ok(());
    };
    let dims: Vec<i32> = dims_bytes
        .chunks_exact(4)
        .filter_map(|chunk| read_u32(chunk, 0, little_endian).map(|word| word as i32))
        .collect();
    let name = match subs.get(2) {
        Some(&(MI_INT8, name)) => format!(" (`{}`)", String::from_utf8_lossy(name)),
        _ => String::new(),
    };
    let shown: Vec<String> = dims.iter().map(i32::to_string).collect();
    let shown = shown.join("x");
    if dims.iter().any(|&d| d < 0) {
        return Err(Problem::Corrupt(format!(
            "variable number {element}{name} declares dimensions {shown}; a dimension cannot be negative"
        )));
    }
    let fits = dims
        .iter()
        .try_fold(1i32, |product, &d| product.checked_mul(d));
    if class != MX_SPARSE_CLASS && fits.is_none() {
        return Err(Problem::Corrupt(format!(
            "variable number {element}{name} declares dimensions {shown}, more than 2^31 - 1 elements"
        )));
    }
    Ok(())
}

/// `(type, payload)` of every sub-element of a matrix payload, each checked to fit.
fn sub_elements(
    payload: &[u8],
    element: usize,
    little_endian: bool,
) -> Result<Vec<(u32, &[u8])>, Problem> {
    let mut subs = Vec::new();
    let mut at = 0;
    while at < payload.len() {
        let rest = &payload[at..];
        let Some(tag) = Tag::read(rest, little_endian) else {
            return Err(Problem::Corrupt(format!(
                "variable number {element} ends inside the tag of its sub-element {} \
                 ({} bytes left)",
                subs.len() + 1,
                rest.len()
            )));
        };
        if tag.total_bytes() > rest.len() as u64 {
            return Err(Problem::Corrupt(format!(
                "sub-element {} of variable number {element} declares {} bytes but only {} \
                 are left in the variable",
                subs.len() + 1,
                tag.size,
                rest.len() - TAG_BYTES
            )));
        }
        subs.push((tag.data_type, tag.payload(rest)));
        at += (tag.total_bytes() + tag.padding()).min(rest.len() as u64) as usize;
    }
    Ok(subs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mat5::{MatVariable, write_mat5};

    fn file(variables: &[MatVariable]) -> Vec<u8> {
        let mut bytes = Vec::new();
        write_mat5(&mut bytes, variables).unwrap();
        bytes
    }

    #[test]
    fn written_files_pass_and_every_cut_is_found() {
        let bytes = file(&[
            MatVariable::column("t", vec![0.0, 0.1, 0.2]),
            MatVariable::scalar("d", 1.0),
        ]);
        assert_eq!(scan(&bytes), Ok(()));
        // Element 1 spans 128..128+8+size1; every cut before its end is inside it.
        let size1 = u32::from_le_bytes(bytes[132..136].try_into().unwrap()) as usize;
        let end1 = 128 + 8 + size1;
        for cut in [129, 135, 136, end1 - 1] {
            assert!(
                matches!(
                    scan(&bytes[..cut]),
                    Err(Problem::Truncated { element: 1, .. })
                ),
                "cut at {cut}"
            );
        }
        assert!(matches!(
            scan(&bytes[..end1 + 3]),
            Err(Problem::Truncated {
                element: 2,
                needed: 8,
                available: 3,
                ..
            })
        ));
        assert_eq!(scan(&bytes[..end1]), Ok(()));
        // Headers the walk does not own pass through.
        assert_eq!(scan(b""), Ok(()));
        assert_eq!(scan(&[b'x'; 300]), Ok(()));
    }

    #[test]
    fn oversized_sub_element_is_corrupt() {
        let mut bytes = file(&[MatVariable::scalar("t", 1.0)]);
        // The name sub-element's byte count (its tag is at 168): claim 4 GiB.
        assert_eq!(&bytes[168..172], &[1, 0, 0, 0]);
        bytes[172..176].copy_from_slice(&u32::MAX.to_le_bytes());
        let Err(Problem::Corrupt(message)) = scan(&bytes) else {
            panic!("not corrupt");
        };
        assert!(
            message.contains("sub-element 3 of variable number 1"),
            "{message}"
        );
    }
}
