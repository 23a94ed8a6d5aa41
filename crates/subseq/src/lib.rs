//! # subseq — a motion inside long takes, and queries by a few key poses
//!
//! `retrieve` ranks whole clips; a capture session is long takes, and a
//! 2-second kick inside a 10-minute take is lost in a whole-take distance.
//! This crate finds **segments**: every window of every take is compared
//! with the query, the best non-overlapping ones per take are kept, and the
//! best over the library are returned (`retrieve find`). The paper (Liu et
//! al. 2003) stops at whole clips; the search follows the UCR Suite
//! (Rakthanmanon et al., KDD 2012).
//!
//! ## The distance
//!
//! * **Frames**: the default pipeline's — every family `motions.jsonl`
//!   holds (or those of `--families`), both sides at the frames of `keyframe
//!   --method uniform --rate 10` ([`find::DEFAULT_RATE`]; `None` = the
//!   query's own rate), level weights 1,1,1,1,1 ([`find::DEFAULT_WEIGHTS`],
//!   `elastic --weights 1,1,1,1,1`) folded in as `elastic` does (Eq. 7
//!   becomes a Euclidean distance, [`Series`]). Which columns, and how, is
//!   read from the records' `feature_spec` ([`columns`]): the `trajectory`
//!   family, the root's path since a motion's first frame, starts again at
//!   every window (translated to 0 and turned by the heading change), as
//!   the query's starts at its first frame.
//! * **Windows and speed**: a query of m frames is resampled (linearly) to
//!   each length of [`window_lengths`]: m·S^(k/n), k = −n…n, S = `speed`
//!   (default 1.25), so a segment may be up to S times slower or faster than
//!   the query; adjacent lengths differ by at most 1 + band. Within a window
//!   the match is **DTW with a Sakoe–Chiba band** of `band` × length
//!   (default 0.1) on squared frame distances (elastic's DTW, dtaidistance's
//!   `dtw_ndim`, inside a band). A window's distance is `√(cost / length)`,
//!   the RMS frame distance, so lengths compare. Both ends are open on the
//!   library side: a window may start at any frame.
//! * **Segments**: per take, windows in order of distance (then start and
//!   length), each kept unless it **shares a frame** with one kept before
//!   (greedy suppression, [`search::suppress_overlaps`]), up to `per_take`;
//!   then the best `top` over all takes. Ties break by take, start, length.
//! * **Diffusion** (the default for clip queries, [`refine::diffuse`]):
//!   the best [`refine::DIFFUSE`] segments over the library are re-ranked
//!   by diffusion on a graph of their elastic matches to each other, as
//!   whole-clip retrieval re-ranks its head; then the best `top` of them
//!   are returned. It lifted segment mAP on every library measured
//!   (`docs/find.md`); `Refine::NONE` (`--diffuse 0`) is the search alone.
//!   Optionally ([`refine`], off by default: measured, not an improvement
//!   on every library) segments grow over neighbouring windows that match
//!   as well, and are ranked by elastic's whole-clip match on their frames.
//!
//! ## Speed: the cascade
//!
//! Each window meets, in order, LB_Kim (first and last frames), LB_Keogh of
//! the window against the query's envelope ([`bounds`]), and a DTW that
//! abandons a row as soon as the row's least cost plus a lower bound of the
//! rows left (LB_Keogh's per-frame terms) passes the threshold ([`dtw`]).
//! [`Stats`] counts where each window stopped. (LB_Keogh the other way, the
//! query against the window's envelope, was measured and dropped:
//! [`cascade`].)
//!
//! **Why this returns exactly the exhaustive scan's segments.** The
//! threshold τ is the K-th smallest exact distance of a set of *witness*
//! windows that are at least the longest window apart within a take (at
//! most `per_take` of them per take). A kept segment can overlap at most one
//! witness, and every witness is either kept or suppressed by a kept segment
//! no farther; so at least K kept segments lie at or below τ, and a window
//! above τ can neither be among the best K nor suppress one of them. Every
//! bound sums terms that are no larger than the cells they bound in the
//! same f32 rounding, and is compared with a relative slack of 1e-9. Tests:
//! the bounds below the DTW on random and real windows, the cascade equal to
//! `exhaustive` (and to merged shards) bit for bit.
//!
//! Before the scan, a second witness set of its own seeds τ (the lesser
//! of the two is a bound): the take's windows of the query's length every
//! 4th start, the best of them far enough apart kept best first, the best
//! 2K of those moved to their best start and length nearby. Else the first
//! tasks ran unbounded until K witnesses were known, and τ closed only as
//! the scan went (with the diffusion's K = 100 most windows then ran the
//! full DTW: `docs/find.md`).
//!
//! Work is split into tasks of ≥ 1024 window starts per take, run in
//! parallel in batches of 1, 1, 2, 4, … 32; witnesses are shared between
//! batches only, so every count and every result is the same for any number
//! of threads. `retrieve find --shard I/N` searches a contiguous block of
//! takes; `retrieve find-merge` joins the shards' lists (each shard
//! searched with the diffusion off: it re-ranks the whole library's head).
//!
//! The inner loops (cell cost, box distance) sum 8 lanes of f32
//! ([`lanes`]: one AVX register when the CPU has AVX, checked at run time,
//! else two SSE registers on x86_64; the same bits as plain Rust), four
//! cells or frames at a time so that their chains of additions overlap
//! ([`bounds::lanes_sums`]); the query's envelopes are built by halving
//! their radius. A 3-second query through an hour of 120 fps capture takes
//! 0.5–0.8 CPU-seconds at 10 fps with the diffusion's 100 segments
//! (0.12–0.3 without) on one core of an AMD EPYC (docs/find.md, with the
//! prune rates of every stage).
//!
//! ## Key poses
//!
//! See [`sketch`]: a sketch's poses become a tiny clip that `mocap-parse`
//! turns into the library's feature families; they are found in order,
//! frames between them skipped (as §4.3's elastic match skips frames), with
//! rough timing, on the **pose columns** only ([`columns::Purpose::Poses`]).
//!
//! ## Defaults, chosen by measurement
//!
//! Speed range 1.25 and band 0.1 were the best of speed 1.25 / 1.5 / 2 and
//! band 0.1 / 0.2 / 0.3 / 0.5 / 1 by segment mAP summed over the
//! synthetic, hdm05-train and bandai-namco-1 takes (each other setting
//! within +0.006 on one set and lower on another; `docs/find.md`). The
//! cascade is exact, so its thresholds change speed, never results.
//!
//! Measurements (`scripts/find-eval.sh`) are in `docs/find.md`.
//!
//! ```
//! use subseq::{search, Query, SearchParams, Series};
//! // A take of 1-D frames and a query equal to frames 4..8 of it.
//! let take = Series::from_rows(&(0..20).map(|i| [((i * 7) % 5) as f64]).collect::<Vec<_>>());
//! let q = Series::from_rows(&(4..8).map(|i| [((i * 7) % 5) as f64]).collect::<Vec<_>>());
//! let p = SearchParams { top: 2, speed: 1.0, ..SearchParams::default() };
//! let found = search(&Query::new(&q, p.speed, p.band), &[take], &[0], &p, None);
//! assert_eq!((found.hits[0].start, found.hits[0].len, found.hits[0].distance), (4, 4, 0.0));
//! ```

pub mod bounds;
pub mod cascade;
pub mod columns;
pub mod dtw;
pub mod find;
pub mod lanes;
pub mod refine;
pub mod search;
pub mod series;
pub mod sketch;
pub mod takes;

pub use cascade::{window_bounds, WindowBounds};
pub use columns::{Layout, Purpose};
pub use find::{find, find_sketch, merge, FindOptions, Library, Segment};
pub use refine::Refine;
pub use search::{search, window_lengths, Exclude, Found, Hit, Query, SearchParams, Stats};
pub use series::Series;
pub use sketch::{read_sketch, Sketch};
