//! Progress of work that can take more than a second, without a terminal
//! dependency in the library.
//!
//! Library functions that report progress take a [`Progress`] (anything
//! that counts steps); the stages tick a [`Bar`]. A bar is drawn on stderr,
//! through indicatif, only when this crate is built with its `cli` feature
//! (the binaries enable it) and stderr is a terminal; otherwise it counts
//! nothing, so a library user compiles no terminal code and sees no output.
//!
//! ```
//! use motion_model::progress::{bar, Progress};
//! fn work(steps: u64, progress: &dyn Progress) {
//!     for _ in 0..steps {
//!         progress.inc(1);
//!     }
//! }
//! let pb = bar(3, "work");
//! work(3, &pb);
//! pb.finish_and_clear();
//! ```

/// Something that counts finished steps of a long task (shared between the
/// threads that do them).
pub trait Progress: Sync {
    /// `n` more steps are done.
    fn inc(&self, n: u64);
}

/// The stages' progress bar (see the module docs for when it is drawn).
pub struct Bar {
    #[cfg(feature = "cli")]
    bar: indicatif::ProgressBar,
}

/// A bar of `len` steps labelled `msg`.
pub fn bar(len: u64, msg: &str) -> Bar {
    #[cfg(feature = "cli")]
    {
        Bar { bar: indicatif_bar(Some(len), msg) }
    }
    #[cfg(not(feature = "cli"))]
    {
        let _ = (len, msg);
        Bar {}
    }
}

/// A count of steps labelled `msg`, for work whose length is not known
/// until it ends (records streamed from a file or a pipe).
pub fn counter(msg: &str) -> Bar {
    #[cfg(feature = "cli")]
    {
        Bar { bar: indicatif_bar(None, msg) }
    }
    #[cfg(not(feature = "cli"))]
    {
        let _ = msg;
        Bar {}
    }
}

impl Bar {
    /// `n` more steps are done.
    pub fn inc(&self, n: u64) {
        #[cfg(feature = "cli")]
        self.bar.inc(n);
        #[cfg(not(feature = "cli"))]
        let _ = n;
    }

    /// Removes the bar from the terminal.
    pub fn finish_and_clear(&self) {
        #[cfg(feature = "cli")]
        self.bar.finish_and_clear();
    }
}

impl Progress for Bar {
    fn inc(&self, n: u64) {
        Bar::inc(self, n);
    }
}

/// Hidden when stderr is not a terminal, so pipes, CI and make logs stay
/// clean.
#[cfg(feature = "cli")]
fn indicatif_bar(len: Option<u64>, msg: &str) -> indicatif::ProgressBar {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    use std::io::IsTerminal;
    let target =
        if std::io::stderr().is_terminal() { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() };
    let pb = ProgressBar::with_draw_target(len, target);
    let template = match len {
        Some(_) => "{msg:>12} [{bar:40}] {pos}/{len} {elapsed_precise} eta {eta}",
        None => "{msg:>12} {pos} {elapsed_precise}",
    };
    pb.set_style(ProgressStyle::with_template(template).expect("static template").progress_chars("=> "));
    pb.set_message(msg.to_string());
    pb
}
