//! The codes of the `key` topic's samples that are not plain characters: the console publishes
//! the arrow keys as the Unicode arrows, the input service reads them as velocity steps (the
//! prose's incremental velocity keys, seed L603-615).

/// Forward.
pub const UP: char = '\u{2191}';
/// Backward.
pub const DOWN: char = '\u{2193}';
/// Left.
pub const LEFT: char = '\u{2190}';
/// Right.
pub const RIGHT: char = '\u{2192}';
