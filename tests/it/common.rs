//! Test data shared by several test files.

/// Table 3 of the paper: rows are sources, columns goals.
pub const TABLE3: [[u16; 5]; 5] = [
    [1, 4, 3, 2, 1],
    [1, 1, 4, 3, 2],
    [2, 1, 3, 2, 1],
    [3, 2, 1, 2, 1],
    [4, 3, 2, 1, 1],
];

/// Table 4 of the paper: best action labels.
pub const TABLE4: [[&str; 5]; 5] = [
    ["1", "2", "2", "2", "2"],
    ["1", "2", "1", "1", "1"],
    ["1", "1", "2", "2", "2"],
    ["1", "1", "1", "2", "2"],
    ["1", "1", "1", "1", "2"],
];
