//! Exports and file formats.
