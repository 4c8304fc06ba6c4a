//! The numbers of the MAT-file level 5 format (MathWorks, "MAT-File Format", chapter 1)
//! that both the writer ([`crate::mat5`]) and the structural check of files read
//! (`mat_scan`) use.

/// The file header: 116 bytes of text, 8 of subsystem offset, version and endian mark.
pub(crate) const HEADER_BYTES: usize = 128;
/// A data element's tag: its type and byte count, 4 bytes each.
pub(crate) const TAG_BYTES: usize = 8;

// Data types of a tag (Table 1-1).
pub(crate) const MI_INT8: u32 = 1;
pub(crate) const MI_INT32: u32 = 5;
pub(crate) const MI_UINT32: u32 = 6;
pub(crate) const MI_DOUBLE: u32 = 9;
pub(crate) const MI_MATRIX: u32 = 14;
pub(crate) const MI_COMPRESSED: u32 = 15;

// Array classes of a matrix's flags (Table 1-3).
pub(crate) const MX_SPARSE_CLASS: u32 = 5;
pub(crate) const MX_DOUBLE_CLASS: u32 = 6;
