//! subseq (overview written below)

pub mod bounds;
pub mod dtw;
pub mod find;
pub mod search;
pub mod series;
pub mod sketch;
pub mod takes;

pub use find::{find, find_sketch, library_series, merge, FindOptions, Segment};
pub use sketch::{read_sketch, Sketch};
pub use search::{search, window_lengths, Exclude, Found, Hit, Query, SearchParams, Stats};
pub use series::Series;
