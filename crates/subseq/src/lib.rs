//! subseq (overview written below)

pub mod bounds;
pub mod dtw;
pub mod search;
pub mod series;

pub use search::{search, window_lengths, Exclude, Found, Hit, Query, SearchParams, Stats};
pub use series::Series;
