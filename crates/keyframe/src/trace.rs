//! The per-frame trace CSV of `keyframe --trace`: the data of the paper's
//! Fig. 3 (the similarity of every frame to the clusters, ACE, or to the
//! last key-frame, CE, against the threshold in force).
//!
//! Columns `id,level,frame,maxsim|sim,threshold,keyframe,cluster`: the
//! fourth column is named after the method's quantity, empty for frame 0
//! (nothing to compare with); numbers are written with
//! [`motion_model::matrix::fmt_f64`] so the bytes are the same on every run.
//!
//! ```
//! use keyframe::{extract_traced, trace, KeyframeParams, Method};
//! let line = r#"{"id":"a","fps":30.0,"frames":3,
//!   "features":{"L1":[[0.0],[1.0],[2.0]],"L2":[[0.0],[0.0],[0.0]],"L3":[[0.0],[0.0],[0.0]],
//!               "L4":[[0.0],[0.0],[0.0]],"L5":[[0.0],[0.0],[0.0]]}}"#;
//! let m: motion_model::Motion = serde_json::from_str(line).unwrap();
//! let (rec, rows) = extract_traced(&m, &KeyframeParams::default()).unwrap();
//! let csv = trace::write_csv(Vec::new(), Method::Ace, &[(rec, rows)]).unwrap();
//! let text = String::from_utf8(csv).unwrap();
//! assert!(text.starts_with("id,level,frame,maxsim,threshold,keyframe,cluster\na,L1,0,,"));
//! ```

use crate::{Method, TraceRow};
use motion_model::matrix::fmt_f64;
use motion_model::KeyframeRecord;
use std::io::{self, Write};

/// Writes the trace of every `(record, rows)` pair to `w` and returns `w`
/// (so an atomic [`motion_model::io::Output`] can be committed later).
pub fn write_csv<W: Write>(w: W, method: Method, results: &[(KeyframeRecord, Vec<TraceRow>)]) -> io::Result<W> {
    let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(w);
    let value_col = match method {
        Method::Ace => "maxsim",
        Method::Ce => "sim",
        // No per-frame similarity is traced (its rows are empty).
        Method::Uniform => "value",
    };
    w.write_record(["id", "level", "frame", value_col, "threshold", "keyframe", "cluster"])?;
    for (rec, rows) in results {
        for r in rows {
            w.write_record([
                rec.id.as_str(),
                r.sel.name(),
                &r.frame.to_string(),
                &r.value.map(fmt_f64).unwrap_or_default(),
                &fmt_f64(r.threshold),
                if r.keyframe { "1" } else { "0" },
                &r.cluster.to_string(),
            ])?;
        }
    }
    w.into_inner().map_err(|e| io::Error::other(e.to_string()))
}
