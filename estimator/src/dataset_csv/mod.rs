//! The CSV form of a [`Dataset`](crate::dataset::Dataset), format `bikeloop dataset v1`:
//! [`write_dataset_csv`], [`read_dataset_csv`] and [`variables_from_csv`], which turns a
//! CSV file into the same [`MatVariable`](crate::mat5::MatVariable)s (the seed's names)
//! a `.mat` file gives, so that [`Dataset::load`](crate::dataset::Dataset::load) merges
//! `.mat` and `.csv` files alike.
//!
//! It owns the text format only: it opens no files
//! ([`Dataset::load`](crate::dataset::Dataset::load) does) and checks only what the
//! text itself can get wrong (layout, column names, field counts, numbers). Shapes
//! across files, NaNs, time order, variances and the like are checked afterwards by
//! the dataset's own validation, with its messages.
//!
//! This file holds the format: the description below and the names it fixes. Reading
//! (the text checks and the assembly into variables) is in the private submodule
//! `read`, writing in `write`.
//!
//! # Format
//!
//! UTF-8 text (a leading byte-order mark is ignored), lines ending in `\n` or
//! `\r\n`. Blank lines are ignored everywhere. Line and column numbers in error
//! messages are 1-based.
//!
//! 1. Line 1 is exactly `# bikeloop dataset v1`.
//! 2. Then metadata lines, each starting with `#`, its words separated by spaces,
//!    in any order, each key at most once (except `landmark` and `scan`):
//!
//!    | line | variable | meaning |
//!    |---|---|---|
//!    | `# landmark <id> <x_m> <y_m>` | `l` (row `id`) | landmark position \[m\]; ids count 1, 2, 3, … in order |
//!    | `# d <m>` | `d` | lidar offset ahead of the centre \[m\] |
//!    | `# v_var <value>` | `v_var` | odometry speed variance \[(m/s)²\] |
//!    | `# om_var <value>` | `om_var` | odometry turn-rate variance \[(rad/s)²\] |
//!    | `# r_var <v1> <v2> …` | `r_var` | range variance \[m²\]: one value per landmark, or one for all |
//!    | `# b_var <v1> <v2> …` | `b_var` | bearing variance \[rad²\]: one value per landmark, or one for all |
//!    | `# x_init <m>`, `# y_init <m>`, `# th_init <rad>` | `x_init`, … | where the recorded filter started (all or none) |
//!    | `# scan <sample> <landmark> <range_m> <bearing_rad>` | `scan` (one row per line, in order) | an observation of a sample whose scan does not fit one column per landmark (`Dataset`'s `scan`); repeated |
//!
//!    A line starting with `##` is a free comment. Trailing commas on a `#` line are
//!    ignored (spreadsheets pad every row to the width of the table).
//! 3. Then one header row of comma-separated column names, in any order, each at
//!    most once: `t`, `v`, `om`, `x_true`, `y_true`, `th_true`, `true_valid`,
//!    `odometry_held` (1 where a run's filter lost that row's odometry), and
//!    `r<j>`, `b<j>` for landmark `j` (1-based, no leading zeros). Range and bearing
//!    columns come in pairs and number 1 … L without gaps; when the file has
//!    `# landmark` lines, L is their count.
//! 4. Then one row per sample: as many comma-separated numbers as the header has
//!    columns. Numbers are what Rust's `f64` parser reads (`-1.5`, `2e-3`, `NaN`,
//!    `inf`); spaces around a field are ignored; there is no quoting. Range 0 means
//!    "not seen"; `true_valid` is 0 or 1. No `#` line may follow the header.
//!
//! Each column becomes an N×1 variable of its name, the `r<j>` (`b<j>`) columns
//! together the N×L matrix `r` (`b`), the landmark lines the L×2 matrix `l`, and each
//! metadata key its variable. Only what the file contains is produced, so a CSV may
//! hold part of a dataset and a `.mat` file the rest (`load a.mat b.csv`).
//!
//! [`write_dataset_csv`] writes the columns in the order `t,v,om`, then
//! `x_true,y_true,th_true,true_valid` when the dataset has truth, `odometry_held` when it
//! has that, then
//! `r1,b1,r2,b2,…`; the metadata in the order of the table above, `r_var` and
//! `b_var` with one value per landmark. Numbers use Rust's shortest round-trip
//! formatting (`{}` on `f64`: never an exponent, `NaN`, `inf`, `-0`), so writing and
//! reading back is bit-exact (NaN payloads aside). A dataset without landmarks
//! (L = 0, which no replay accepts) is written without `r`, `b` or `l`, and reads
//! back without them.
//!
//! ```text
//! # bikeloop dataset v1
//! # landmark 1 -6 -4
//! # landmark 2 8 -3
//! # d 0.1
//! # r_var 0.01 0.09
//! t,v,om,r1,b1,r2,b2
//! 0,1,0.25,7.2,-0.93,0,0
//! 0.1,1.02,0.27,7.1,-0.95,9.8,0.31
//! ```
//!
//! pandas reads it with `pandas.read_csv(path, comment="#")`.

mod read;
mod write;

pub(crate) use read::{looks_like_csv, variables_from_csv_bytes};
pub use read::{read_dataset_csv, variables_from_csv};
pub use write::write_dataset_csv;

/// Line 1 of every file.
const MAGIC: &str = "# bikeloop dataset v1";

/// The words of [`MAGIC`] after `#`, to tell another version from another file.
const MAGIC_WORDS: [&str; 3] = ["bikeloop", "dataset", "v1"];

/// The single-value metadata keys, in the order they are written.
const SCALAR_KEYS: [&str; 6] = ["d", "v_var", "om_var", "x_init", "y_init", "th_init"];

/// The repeated metadata key of the `scan` variable's rows, written after the others.
const SCAN_KEY: &str = "scan";

/// The per-landmark metadata keys, in the order they are written.
const PER_LANDMARK_KEYS: [&str; 2] = ["r_var", "b_var"];

/// The per-sample vector columns, in the order they are written.
const VECTOR_COLUMNS: [&str; 8] = [
    "t",
    "v",
    "om",
    "x_true",
    "y_true",
    "th_true",
    "true_valid",
    "odometry_held",
];
